/*
 * Out-of-tree controller of the Crazyflie firmware: the generated LinMPC-LinGP step
 * (`lingp export c --out src/gen`) run at the rate it was generated for (1 / LINGP_CONTROL_PERIOD_S)
 * inside the 1 kHz stabilizer loop, commanding per-motor forces (controlModeForce).
 *
 * Inputs per step: the estimator's state (position m, velocity m/s, attitude deg with the
 * firmware's legacy inverted pitch, gyro deg/s), the commander's setpoint (position, velocity,
 * acceleration: the horizon extrapolates it at constant velocity) and, when the ground sends
 * them (lingp_link.c, 10 Hz), the neighbour's position/velocity (extrapolated the same way) and
 * the LinGP z-row of D and c. Motor order: the rotor order of the package's mixer
 * (lingp_mpc_ros/model/quad_params.py) must equal the firmware's M1..M4; check before flying.
 *
 * No FreeRTOS call here: this file builds against the firmware's headers alone.
 */
#include <math.h>
#include <string.h>

#include "controller.h"
#include "stabilizer_types.h"

#include "lingp_link.h"
#include "lingp_mpc.h"

#define DEG2RAD 0.017453292519943295f

static float x_ref[(LINGP_N + 1) * LINGP_NX];
static float u_ref[LINGP_N * LINGP_NU];
static float nb_path[(LINGP_N + 1) * 3];
static float last_forces[LINGP_NU];
static lingp_status_t last_status;

static float hover_fraction(void) { return 1.0f / (1.0f + LINGP_U_HI); }

void controllerOutOfTreeInit(void)
{
    lingp_mpc_init();
    for (int i = 0; i < LINGP_NU; ++i) {
        last_forces[i] = hover_fraction();
    }
}

bool controllerOutOfTreeTest(void) { return true; }

static void build_reference(const setpoint_t *sp)
{
    memset(x_ref, 0, sizeof x_ref);
    for (int k = 0; k <= LINGP_N; ++k) {
        float t = (float)k * LINGP_CONTROL_PERIOD_S;
        float *r = x_ref + k * LINGP_NX;
        r[0] = sp->position.x + sp->velocity.x * t;
        r[1] = sp->position.y + sp->velocity.y * t;
        r[2] = sp->position.z + sp->velocity.z * t;
        /* hover-linearized flat outputs (control/reference.py): tilt from the acceleration */
        r[3] = -sp->acceleration.y / LINGP_GRAVITY_MPS2;
        r[4] = sp->acceleration.x / LINGP_GRAVITY_MPS2;
        r[6] = sp->velocity.x;
        r[7] = sp->velocity.y;
        r[8] = sp->velocity.z;
    }
    for (int i = 0; i < LINGP_N * LINGP_NU; ++i) {
        u_ref[i] = sp->acceleration.z / LINGP_GRAVITY_MPS2;
    }
}

static void set_neighbour(void)
{
    lingp_link_msg_t msg;
    if (!lingpLinkLatest(&msg)) {
        lingp_mpc_set_neighbours(0, nb_path);
        static const float zero[3] = {0.0f, 0.0f, 0.0f};
        lingp_mpc_set_lingp(0, zero, zero);
        return;
    }
    for (int k = 0; k <= LINGP_N; ++k) {
        float t = (float)k * LINGP_CONTROL_PERIOD_S;
        for (int c = 0; c < 3; ++c) {
            nb_path[3 * k + c] = msg.neighbour_pos_m[c] + msg.neighbour_vel_mps[c] * t;
        }
    }
    float d_mat[9] = {0};
    memcpy(d_mat + 6, msg.d_z_row_n_per_m, sizeof msg.d_z_row_n_per_m);
    lingp_mpc_set_neighbours(1, nb_path);
    lingp_mpc_set_lingp(1, d_mat, msg.c_n);
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep)
{
    control->controlMode = controlModeForce;
    if (RATE_DO_EXECUTE((uint32_t)(1.0f / LINGP_CONTROL_PERIOD_S + 0.5f), stabilizerStep)) {
        const float x[LINGP_NX] = {
            state->position.x, state->position.y, state->position.z,
            state->attitude.roll * DEG2RAD, -state->attitude.pitch * DEG2RAD, state->attitude.yaw * DEG2RAD,
            state->velocity.x, state->velocity.y, state->velocity.z,
            sensors->gyro.x * DEG2RAD, sensors->gyro.y * DEG2RAD, sensors->gyro.z * DEG2RAD,
        };
        float u_sq[LINGP_NU];
        build_reference(setpoint);
        set_neighbour();
        if (lingp_mpc_set_reference(x_ref, u_ref) == LINGP_OK && lingp_mpc_step(x, u_sq, &last_status) == LINGP_OK) {
            /* thrust kf u_sq over the rotor's maximum kf u_sq_max */
            const float u_sq_max = LINGP_U_HOVER_SQ * (1.0f + LINGP_U_HI);
            for (int i = 0; i < LINGP_NU; ++i) {
                last_forces[i] = u_sq[i] / u_sq_max;
            }
        }
    }
    for (int i = 0; i < LINGP_NU; ++i) {
        control->normalizedForces[i] = last_forces[i];
    }
}
