/*
 * The radio side (the FreeRTOS part of the app): receives the ground's packets on the CRTP app
 * channel and hands them to the controller through the sequence-counted buffer of lingp_link.h.
 *
 * Packets (little-endian, <= APPCHANNEL_MTU = 31 bytes), sent by the ground at 10 Hz:
 *   type 1: neighbour  [u8 type][f32 pos_m x3][f32 vel_mps x3]          25 bytes
 *   type 2: LinGP      [u8 type][f32 D z-row x3 (N/m)][f32 c x3 (N)]     25 bytes
 * The ground's linearizer (lingp_mpc_ros roles/linearizer.py) computes D, c around the current
 * relative position, as the /cfN/lingp topic carries them.
 */
#include <string.h>

#include "app.h"
#include "app_channel.h"
#include "FreeRTOS.h"
#include "task.h"

#include "lingp_link.h"

static lingp_link_msg_t buffer;
static volatile uint32_t sequence; /* odd while a write is in progress */

static void begin(void) { ++sequence; __asm volatile("dmb" ::: "memory"); }
static void end(void) { __asm volatile("dmb" ::: "memory"); ++sequence; }

/* One packet: two 3-vectors into their fields of the buffer, inside one write section. */
static void store(float *dst_a, const float a[3], float *dst_b, const float b[3], uint32_t kind)
{
    begin();
    memcpy(dst_a, a, 3 * sizeof(float));
    memcpy(dst_b, b, 3 * sizeof(float));
    buffer.received |= kind;
    end();
}

void lingpLinkStoreNeighbour(const float pos_m[3], const float vel_mps[3])
{
    store(buffer.neighbour_pos_m, pos_m, buffer.neighbour_vel_mps, vel_mps, LINGP_LINK_NEIGHBOUR);
}

void lingpLinkStoreLinGP(const float d_z_row[3], const float c_n[3])
{
    store(buffer.d_z_row_n_per_m, d_z_row, buffer.c_n, c_n, LINGP_LINK_LINGP);
}

bool lingpLinkLatest(lingp_link_msg_t *out)
{
    uint32_t before, after;
    do {
        before = sequence;
        __asm volatile("dmb" ::: "memory");
        memcpy(out, &buffer, sizeof *out);
        __asm volatile("dmb" ::: "memory");
        after = sequence;
    } while ((before & 1u) || before != after);
    return out->received == (LINGP_LINK_NEIGHBOUR | LINGP_LINK_LINGP);
}

void appMain(void)
{
    uint8_t packet[APPCHANNEL_MTU];
    for (;;) {
        size_t len = appchannelReceiveDataPacket(packet, sizeof packet, APPCHANNEL_WAIT_FOREVER);
        float f[6];
        if (len != 1 + sizeof f) {
            continue;
        }
        memcpy(f, packet + 1, sizeof f);
        if (packet[0] == 1) {
            lingpLinkStoreNeighbour(f, f + 3);
        } else if (packet[0] == 2) {
            lingpLinkStoreLinGP(f, f + 3);
        }
    }
}
