/*
 * Hand-off of the ground's 10 Hz LinGP packets to the controller, without locks: the radio task
 * (lingp_link.c) writes a sequence-counted buffer, the stabilizer task (controller_lingp.c)
 * copies it and retries if a write was in progress. No FreeRTOS call on the controller side.
 */
#ifndef LINGP_LINK_H
#define LINGP_LINK_H

#include <stdbool.h>
#include <stdint.h>

/* The neighbour (upper drone) and the LinGP of the force on this drone, world frame.
 * Only the z row of D is sent: the paper learns the z force (x, y negligible). */
typedef struct {
    float neighbour_pos_m[3];
    float neighbour_vel_mps[3];
    float d_z_row_n_per_m[3];  /* row 3 of D (N/m) */
    float c_n[3];              /* c (N) */
    uint32_t received;         /* LINGP_LINK_* bits of the packet kinds received so far */
} lingp_link_msg_t;

#define LINGP_LINK_NEIGHBOUR 1u
#define LINGP_LINK_LINGP 2u

/* Copy the latest consistent message; false until both kinds of packet have arrived. */
bool lingpLinkLatest(lingp_link_msg_t *out);

/* Writer side (radio task): store one packet's fields. */
void lingpLinkStoreNeighbour(const float pos_m[3], const float vel_mps[3]);
void lingpLinkStoreLinGP(const float d_z_row[3], const float c_n[3]);

#endif
