/*
 * LinMPC-LinGP step for one drone: the cached-Riccati ADMM of lingp_mpc_ros/control/admm_backend.py
 * in float32 with static memory only. Generated constants (horizon, model, weights, limits) live
 * in lingp_mpc_config.h and lingp_mpc_model.inc, written by `lingp export c`.
 *
 * Units and frames as in the Python package: SI, world frame z-up, state x = [p (m), rpy (rad),
 * v (m/s), omega (rad/s)] in deviation coordinates around hover (positions absolute), input the
 * squared rotor speeds ((rad/s)^2). Arrays are row-major, time-major.
 *
 * Call order: lingp_mpc_init() once; lingp_mpc_set_reference() and lingp_mpc_set_neighbours()
 * every control step (before lingp_mpc_step()); lingp_mpc_set_lingp() whenever a new LinGP
 * arrives (10 Hz). Not re-entrant: one controller instance per program.
 */
#ifndef LINGP_MPC_H
#define LINGP_MPC_H

#include "lingp_mpc_config.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes of the setters and of lingp_mpc_step(). */
#define LINGP_OK 0
#define LINGP_ERR_NONFINITE (-1)      /* an input contains NaN or inf */
#define LINGP_ERR_TOO_MANY (-2)       /* more neighbours or LinGP terms than LINGP_K_MAX */
#define LINGP_ERR_LINGP_MISMATCH (-3) /* D terms given but not one per neighbour */

typedef struct {
    int iterations;        /* ADMM iterations of this step */
    int converged;         /* 1: primal and dual residuals met the tolerances */
    int fallback;          /* 1: the command is the clamped LQR (unconverged, not accepted) */
    float primal_residual; /* max |constrained output - slack| at the last check */
    float dual_residual;   /* max rho |slack change| at the last check */
} lingp_status_t;

/* Forget the warm start, the previous prediction, the reference, the neighbours and the LinGP. */
void lingp_mpc_init(void);

/* State reference r_0..r_N ((N+1) x 12) and normalized input reference s_0..s_{N-1}
 * (N x 4, u / u_hover - 1; NULL: zero). */
int lingp_mpc_set_reference(const float *x_ref, const float *u_ref_n);

/* LinGP force on this drone, sum_j D_j d_j + c (N, world), d_j = p_neighbour_j - p_self:
 * n_terms matrices D_j (n_terms x 3 x 3, N/m; aligned with the neighbours of
 * lingp_mpc_set_neighbours) and c (3, N). n_terms = 0: the constant c only. */
int lingp_mpc_set_lingp(int n_terms, const float *d_mat, const float *c_n);

/* Predicted positions of n neighbours over the horizon (n x (N+1) x 3, m, world; row 0 = now). */
int lingp_mpc_set_neighbours(int n, const float *positions_m);

/* One control step from the measured state x (12): rotor command u_sq (4, (rad/s)^2) within the
 * rotor limits, and the solver status. */
int lingp_mpc_step(const float *x, float *u_sq, lingp_status_t *status);

/* The last step's linear-model prediction x_0..x_N ((N+1) x 12) and normalized inputs
 * u_0..u_{N-1} (N x 4). */
const float *lingp_mpc_predicted_states(void);
const float *lingp_mpc_predicted_inputs(void);

#ifdef __cplusplus
}
#endif

#endif /* LINGP_MPC_H */
