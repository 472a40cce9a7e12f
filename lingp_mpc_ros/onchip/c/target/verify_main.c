/* Runs the generated step on the recorded inputs (verify_inputs.h) and prints, per step, the
 * iterations, convergence, SysTick ticks and the rotor commands as float bit patterns (exact),
 * after a calibration line: ticks of a loop of a known instruction count. */
#include <stdint.h>
#include <stdio.h>

#include "lingp_mpc.h"
#include "verify_inputs.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018)
#define SYST_MAX 0xFFFFFFu

extern volatile uint32_t systick_wraps;

/* Ticks since start: wraps * 2^24 + elapsed count, re-read if a wrap happened in between. */
static uint64_t ticks(void)
{
    uint32_t w, v;
    do {
        w = systick_wraps;
        v = SYST_CVR;
    } while (w != systick_wraps);
    return (uint64_t)w * (SYST_MAX + 1u) + (SYST_MAX - v);
}

/* CALIBRATION_LOOPS iterations of (subs, bne): 2 instructions each. */
static void known_loop(void)
{
    uint32_t n = CALIBRATION_LOOPS;
    __asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n));
}

static uint32_t bits(float f)
{
    union {
        float f;
        uint32_t u;
    } b = {f};
    return b.u;
}

int main(void)
{
    SYST_RVR = SYST_MAX;
    SYST_CVR = 0;
    SYST_CSR = 7; /* processor clock, interrupt on wrap, enabled */
    while (SYST_CVR == 0) {
        /* the written 0 is not a count yet: wait for the first reload */
    }
    uint64_t t0 = ticks();
    known_loop();
    uint64_t t1 = ticks();
    printf("C %lu %lu\n", (unsigned long)(2u * CALIBRATION_LOOPS), (unsigned long)(t1 - t0));
    lingp_mpc_init();
    for (int s = 0; s < VERIFY_STEPS; ++s) {
        const verify_step_t *in = &verify_steps[s];
        lingp_status_t st;
        float u[LINGP_NU];
        int rc = lingp_mpc_set_reference(in->x_ref, in->u_ref);
        rc |= lingp_mpc_set_neighbours(in->n_neighbours, in->neighbours);
        rc |= lingp_mpc_set_lingp(in->n_terms, in->d_mat, in->c);
        uint64_t a = ticks();
        rc |= lingp_mpc_step(in->x, u, &st);
        uint64_t b = ticks();
        if (rc) {
            printf("E %d %d\n", s, rc);
            return 1;
        }
        printf("S %d %d %d %lu %08lx %08lx %08lx %08lx\n", s, st.iterations, st.converged, (unsigned long)(b - a),
               (unsigned long)bits(u[0]), (unsigned long)bits(u[1]), (unsigned long)bits(u[2]), (unsigned long)bits(u[3]));
    }
    printf("D\n");
    return 0;
}
