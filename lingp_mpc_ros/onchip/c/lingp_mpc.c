/*
 * The cached-Riccati ADMM of lingp_mpc_ros/control/admm_backend.py, step for step, in float32.
 *
 * Slack vector (time-major blocks, as in Python): [inputs N x 4 | roll, pitch N x 2 | positions
 * N x 3] for steps 1..N of the states and 0..N-1 of the inputs. Each iteration runs the linear
 * backward pass
 *     p'_k = p_{k+1} + P w_k,   d_k = C1 (B^T p'_k + r_k),   p_k = q_k - K^T r_k + C2 p'_k
 * and the rollout u_k = -K x_k - d_k, x_{k+1} = A x_k + B u_k + w_k, with q_k, r_k from the
 * reference and (slack - dual); P w_k is computed once per step (w does not change within it).
 * The constant matrix-vector products are generated unrolled, zero entries left out.
 */
#include "lingp_mpc.h"

#include <math.h>
#include <string.h>

#define N LINGP_N
#define NX LINGP_NX
#define NU LINGP_NU
#define KMAX LINGP_K_MAX
#define NBOX (NU * N + 2 * N) /* slacks with a box: inputs and roll/pitch */
#define NSLACK (NBOX + 3 * N)

#include "lingp_mpc_model.inc"

/* Feasibility and multiplier-sign tolerance of the half-space projection (m): float32 rounding
 * of positions of order 1 m is ~1e-7, far below the ADMM tolerance. */
#define FEASIBLE_TOL 1e-6f

static float x_ref[(N + 1) * NX];
static float q_ref[(N + 1) * NX]; /* -Q r_k (k < N), -Q_N r_N */
static float r_ref[N * NU];       /* -R s_k */
static float u_ref[N * NU];
static float nb_pos[KMAX * (N + 1) * 3];
static int n_nb;
static float d_mat[KMAX * 9];
static float c_force[3];
static int n_terms;

static float w_aff[N * NX];
static float p_w[N * NX];
static float hs_normal[N * KMAX * 3];
static float hs_offset[N * KMAX];
static unsigned char hs_active[N * KMAX];

static float slack[NSLACK], dual[NSLACK], out[NSLACK], new_slack[NSLACK], sd[NSLACK];
static float xs[(N + 1) * NX], us[N * NU], dff[N * NU];
static float pred_pos[N * 3];
static int have_pred, have_warm;

static int all_finite(const float *v, int n)
{
    for (int i = 0; i < n; ++i) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

static float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

void lingp_mpc_init(void)
{
    memset(x_ref, 0, sizeof x_ref);
    memset(u_ref, 0, sizeof u_ref);
    n_nb = 0;
    n_terms = 0;
    memset(c_force, 0, sizeof c_force);
    have_pred = 0;
    have_warm = 0;
}

int lingp_mpc_set_reference(const float *ref, const float *u_ref_n)
{
    if (!all_finite(ref, (N + 1) * NX) || (u_ref_n && !all_finite(u_ref_n, N * NU))) {
        return LINGP_ERR_NONFINITE;
    }
    memcpy(x_ref, ref, sizeof x_ref);
    if (u_ref_n) {
        memcpy(u_ref, u_ref_n, sizeof u_ref);
    } else {
        memset(u_ref, 0, sizeof u_ref);
    }
    return LINGP_OK;
}

int lingp_mpc_set_lingp(int n, const float *d, const float *c)
{
    if (n < 0 || n > KMAX) {
        return LINGP_ERR_TOO_MANY;
    }
    if ((n && !all_finite(d, 9 * n)) || !all_finite(c, 3)) {
        return LINGP_ERR_NONFINITE;
    }
    if (n) {
        memcpy(d_mat, d, sizeof(float) * 9 * (unsigned)n);
    }
    memcpy(c_force, c, sizeof c_force);
    n_terms = n;
    return LINGP_OK;
}

int lingp_mpc_set_neighbours(int n, const float *positions)
{
    if (n < 0 || n > KMAX) {
        return LINGP_ERR_TOO_MANY;
    }
    if (n && !all_finite(positions, n * (N + 1) * 3)) {
        return LINGP_ERR_NONFINITE;
    }
    if (n) {
        memcpy(nb_pos, positions, sizeof(float) * 3 * (N + 1) * (unsigned)n);
    }
    n_nb = n;
    return LINGP_OK;
}

const float *lingp_mpc_predicted_states(void) { return xs; }
const float *lingp_mpc_predicted_inputs(void) { return us; }

/* w_k = G (sum_j D_j d_jk + c), d_jk = nb_jk - (p_0 + r_k - r_0): the drone moving along its
 * plan from where it is (problem.disturbance_terms). */
static void disturbance(const float *x0)
{
    for (int k = 0; k < N; ++k) {
        float f[3] = {c_force[0], c_force[1], c_force[2]};
        if (n_terms) {
            for (int j = 0; j < n_nb; ++j) {
                const float *nb = nb_pos + (j * (N + 1) + k) * 3;
                float d[3];
                for (int c = 0; c < 3; ++c) {
                    d[c] = nb[c] - (x0[c] + x_ref[k * NX + c] - x_ref[c]);
                }
                const float *dm = d_mat + 9 * j;
                for (int r = 0; r < 3; ++r) {
                    f[r] += dm[3 * r] * d[0] + dm[3 * r + 1] * d[1] + dm[3 * r + 2] * d[2];
                }
            }
        }
        mv_g(f, w_aff + k * NX);
        mv_p(w_aff + k * NX, p_w + k * NX);
    }
}

/* Collision half-spaces n^T p_k >= b for steps 1..N from this drone's predicted positions
 * (problem.halfspaces). */
static int halfspaces(void)
{
    int any = 0;
    for (int k = 0; k < N; ++k) {
        const float *p = have_pred ? pred_pos + 3 * k : x_ref + (k + 1) * NX;
        for (int j = 0; j < n_nb; ++j) {
            const float *nb = nb_pos + (j * (N + 1) + k + 1) * 3;
            float rel[3] = {p[0] - nb[0], p[1] - nb[1], p[2] - nb[2]};
            float dist = sqrtf(rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]);
            int i = k * KMAX + j;
            hs_active[i] = dist < LINGP_ACTIVATION_M;
            if (!hs_active[i]) {
                continue;
            }
            any = 1;
            if (dist < 1e-9f) { /* coincident: separate vertically (the swap's geometry) */
                rel[0] = 0.0f;
                rel[1] = 0.0f;
                rel[2] = 1.0f;
                dist = 1.0f;
            }
            float *n = hs_normal + 3 * i;
            for (int c = 0; c < 3; ++c) {
                n[c] = rel[c] / dist;
            }
            hs_offset[i] = LINGP_MIN_SEP_M + n[0] * nb[0] + n[1] * nb[1] + n[2] * nb[2];
        }
    }
    return any;
}

static float dot3(const float *a, const float *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* Solve the m x m (m <= 3) system g lam = rhs by Gaussian elimination; 0 if |det| <= 1e-9. */
static int solve_small(int m, float g[3][3], float *rhs, float *lam)
{
    float det = 1.0f;
    for (int c = 0; c < m; ++c) {
        int piv = c;
        for (int r = c + 1; r < m; ++r) {
            if (fabsf(g[r][c]) > fabsf(g[piv][c])) {
                piv = r;
            }
        }
        if (piv != c) {
            for (int q = 0; q < m; ++q) {
                float t = g[c][q];
                g[c][q] = g[piv][q];
                g[piv][q] = t;
            }
            float t = rhs[c];
            rhs[c] = rhs[piv];
            rhs[piv] = t;
            det = -det;
        }
        det *= g[c][c];
        if (g[c][c] == 0.0f) {
            return 0;
        }
        for (int r = c + 1; r < m; ++r) {
            float f = g[r][c] / g[c][c];
            for (int q = c; q < m; ++q) {
                g[r][q] -= f * g[c][q];
            }
            rhs[r] -= f * rhs[c];
        }
    }
    if (fabsf(det) <= 1e-9f) { /* unit normals: det in [0, 1], ~0 for dependent ones */
        return 0;
    }
    for (int r = m - 1; r >= 0; --r) {
        float s = rhs[r];
        for (int q = r + 1; q < m; ++q) {
            s -= g[r][q] * lam[q];
        }
        lam[r] = s / g[r][r];
    }
    return 1;
}

static int feasible(const float *h, const float *nrm, const float *off, const unsigned char *act)
{
    for (int j = 0; j < n_nb; ++j) {
        if (act[j] && dot3(nrm + 3 * j, h) < off[j] - FEASIBLE_TOL) {
            return 0;
        }
    }
    return 1;
}

/* Projection of t onto the intersection of one step's active half-spaces
 * (admm_backend.project_on_halfspaces): closed form when one move along the most violated
 * normal is feasible, else the first feasible KKT point over the subsets of at most 3. */
static void project(const float *t, const float *nrm, const float *off, const unsigned char *act, float *h)
{
    int worst = 0;
    float viol_w = 0.0f;
    for (int j = 0; j < n_nb; ++j) {
        float v = act[j] ? off[j] - dot3(nrm + 3 * j, t) : 0.0f;
        if (v > viol_w) {
            viol_w = v;
            worst = j;
        }
    }
    for (int c = 0; c < 3; ++c) {
        h[c] = t[c] + viol_w * nrm[3 * worst + c];
    }
    if (n_nb <= 1 || feasible(h, nrm, off, act)) {
        return;
    }
    int idx[3];
    for (int m = 1; m <= 3 && m <= n_nb; ++m) {
        /* subsets of size m in lexicographic order (itertools.combinations) */
        for (int i = 0; i < m; ++i) {
            idx[i] = i;
        }
        for (;;) {
            int live = 1;
            for (int i = 0; i < m; ++i) {
                live &= act[idx[i]];
            }
            if (live) {
                float g[3][3], rhs[3], lam[3];
                for (int a = 0; a < m; ++a) {
                    for (int b = 0; b < m; ++b) {
                        g[a][b] = dot3(nrm + 3 * idx[a], nrm + 3 * idx[b]);
                    }
                    rhs[a] = off[idx[a]] - dot3(nrm + 3 * idx[a], t);
                }
                if (solve_small(m, g, rhs, lam)) {
                    int ok = 1;
                    float cand[3] = {t[0], t[1], t[2]};
                    for (int a = 0; a < m; ++a) {
                        ok &= lam[a] >= -FEASIBLE_TOL;
                        for (int c = 0; c < 3; ++c) {
                            cand[c] += lam[a] * nrm[3 * idx[a] + c];
                        }
                    }
                    if (ok && feasible(cand, nrm, off, act)) {
                        memcpy(h, cand, sizeof cand);
                        return;
                    }
                }
            }
            int i = m - 1;
            while (i >= 0 && idx[i] == n_nb - m + i) {
                --i;
            }
            if (i < 0) {
                break;
            }
            ++idx[i];
            for (int q = i + 1; q < m; ++q) {
                idx[q] = idx[q - 1] + 1;
            }
        }
    }
    /* empty intersection: keep the move onto the most violated half-space */
}

/* Backward pass and rollout for (slack - dual) = v; constrained outputs into out. */
static void riccati_passes(const float *x0, const float *v)
{
    float p_next[NX], p_aff[NX], q[NX], r[NU], tmp[NX], tmp_u[NU], t12[NX];
    const float *v_u = v, *v_tilt = v + NU * N, *v_pos = v + NBOX;
    /* q_N = -Q_N r_N - rho_x s_N */
    memcpy(q, q_ref + N * NX, sizeof q);
    q[3] -= LINGP_RHO_TILT * v_tilt[2 * (N - 1)];
    q[4] -= LINGP_RHO_TILT * v_tilt[2 * (N - 1) + 1];
    for (int c = 0; c < 3; ++c) {
        q[c] -= LINGP_RHO_POS * v_pos[3 * (N - 1) + c];
    }
    memcpy(p_next, q, sizeof p_next);
    for (int k = N - 1; k >= 0; --k) {
        for (int i = 0; i < NX; ++i) {
            p_aff[i] = p_next[i] + p_w[k * NX + i];
        }
        for (int i = 0; i < NU; ++i) {
            r[i] = r_ref[k * NU + i] - LINGP_RHO_U * v_u[k * NU + i];
        }
        mv_bt(p_aff, tmp_u);
        for (int i = 0; i < NU; ++i) {
            tmp_u[i] += r[i];
        }
        mv_c1(tmp_u, dff + k * NU);
        if (k == 0) {
            break; /* p_0 is not needed */
        }
        memcpy(q, q_ref + k * NX, sizeof q);
        q[3] -= LINGP_RHO_TILT * v_tilt[2 * (k - 1)];
        q[4] -= LINGP_RHO_TILT * v_tilt[2 * (k - 1) + 1];
        for (int c = 0; c < 3; ++c) {
            q[c] -= LINGP_RHO_POS * v_pos[3 * (k - 1) + c];
        }
        mv_kt(r, tmp);
        mv_c2(p_aff, t12);
        for (int i = 0; i < NX; ++i) {
            p_next[i] = q[i] - tmp[i] + t12[i];
        }
    }
    memcpy(xs, x0, sizeof(float) * NX);
    for (int k = 0; k < N; ++k) {
        float *u = us + k * NU;
        const float *x = xs + k * NX;
        float *x1 = xs + (k + 1) * NX;
        mv_k(x, u);
        for (int i = 0; i < NU; ++i) {
            u[i] = -u[i] - dff[k * NU + i];
        }
        mv_a(x, x1);
        mv_b(u, tmp);
        for (int i = 0; i < NX; ++i) {
            x1[i] += tmp[i] + w_aff[k * NX + i];
        }
        memcpy(out + k * NU, u, sizeof(float) * NU);
        out[NU * N + 2 * k] = x1[3];
        out[NU * N + 2 * k + 1] = x1[4];
        memcpy(out + NBOX + 3 * k, x1, sizeof(float) * 3);
    }
}

static float box_lo(int i) { return i < NU * N ? LINGP_U_LO : -LINGP_TILT_MAX; }
static float box_hi(int i) { return i < NU * N ? LINGP_U_HI : LINGP_TILT_MAX; }
static float rho_of(int i) { return i < NU * N ? LINGP_RHO_U : (i < NBOX ? LINGP_RHO_TILT : LINGP_RHO_POS); }

/* Warm start: every block shifted one step, its last row repeated. */
static void shift(float *v)
{
    static const int width[3] = {NU, 2, 3};
    float *blk = v;
    for (int b = 0; b < 3; ++b) {
        memmove(blk, blk + width[b], sizeof(float) * (unsigned)(width[b] * (N - 1)));
        blk += width[b] * N;
    }
}

int lingp_mpc_step(const float *x0, float *u_sq, lingp_status_t *status)
{
    if (!all_finite(x0, NX)) {
        return LINGP_ERR_NONFINITE;
    }
    if (n_terms && n_terms != n_nb) {
        return LINGP_ERR_LINGP_MISMATCH;
    }
    for (int k = 0; k < N; ++k) {
        for (int i = 0; i < NX; ++i) {
            q_ref[k * NX + i] = -lingp_q_diag[i] * x_ref[k * NX + i];
        }
        for (int i = 0; i < NU; ++i) {
            r_ref[k * NU + i] = -lingp_r_diag[i] * u_ref[k * NU + i];
        }
    }
    mv_qn(x_ref + N * NX, q_ref + N * NX);
    for (int i = 0; i < NX; ++i) {
        q_ref[N * NX + i] = -q_ref[N * NX + i];
    }
    disturbance(x0);
    int any_hs = halfspaces();

    if (!have_warm) {
        memset(sd, 0, sizeof sd);
        riccati_passes(x0, sd);
        memcpy(slack, out, sizeof slack);
        for (int i = 0; i < NBOX; ++i) {
            slack[i] = clampf(slack[i], box_lo(i), box_hi(i));
        }
        memset(dual, 0, sizeof dual);
        have_warm = 1;
    } else {
        shift(slack);
        shift(dual);
    }

    float prim = INFINITY, dres = INFINITY;
    int converged = 0, it = 0;
    for (it = 1; it <= LINGP_MAX_ITER; ++it) {
        for (int i = 0; i < NSLACK; ++i) {
            sd[i] = slack[i] - dual[i];
        }
        riccati_passes(x0, sd);
        for (int i = 0; i < NSLACK; ++i) {
            /* target = relaxed + dual; over-relaxation (as in OSQP) mixes the new primal with the old slack */
            sd[i] = LINGP_ALPHA * out[i] + (1.0f - LINGP_ALPHA) * slack[i] + dual[i];
        }
        for (int i = 0; i < NBOX; ++i) {
            new_slack[i] = clampf(sd[i], box_lo(i), box_hi(i));
        }
        for (int k = 0; k < N; ++k) {
            const float *t = sd + NBOX + 3 * k;
            float *h = new_slack + NBOX + 3 * k;
            if (any_hs) {
                project(t, hs_normal + 3 * KMAX * k, hs_offset + KMAX * k, hs_active + KMAX * k, h);
            } else {
                memcpy(h, t, sizeof(float) * 3);
            }
        }
        int check = it % LINGP_CHECK_EVERY == 0;
        float p_max = 0.0f, d_max = 0.0f;
        for (int i = 0; i < NSLACK; ++i) {
            float relaxed = LINGP_ALPHA * out[i] + (1.0f - LINGP_ALPHA) * slack[i];
            dual[i] += relaxed - new_slack[i];
            if (check) {
                float rp = fabsf(out[i] - new_slack[i]);
                float rd = rho_of(i) * fabsf(new_slack[i] - slack[i]);
                p_max = rp > p_max ? rp : p_max;
                d_max = rd > d_max ? rd : d_max;
            }
            slack[i] = new_slack[i];
        }
        if (check) {
            prim = p_max;
            dres = d_max;
            if (prim <= LINGP_EPS_PRIMAL && dres <= LINGP_EPS_DUAL) {
                converged = 1;
                break;
            }
        }
    }
    if (it > LINGP_MAX_ITER) {
        it = LINGP_MAX_ITER;
    }

    /* Prediction of the linear model under the slack inputs (problem.rollout). */
    float tmp[NX];
    memcpy(xs, x0, sizeof(float) * NX);
    for (int k = 0; k < N; ++k) {
        memcpy(us + k * NU, slack + k * NU, sizeof(float) * NU);
        mv_a(xs + k * NX, xs + (k + 1) * NX);
        mv_b(us + k * NU, tmp);
        for (int i = 0; i < NX; ++i) {
            xs[(k + 1) * NX + i] += tmp[i] + w_aff[k * NX + i];
        }
    }
    int accept = converged || (LINGP_ACCEPT_INACCURATE && all_finite(us, N * NU));
    float u0[NU];
    if (accept) {
        for (int i = 0; i < NU; ++i) {
            u0[i] = clampf(us[i], LINGP_U_LO, LINGP_U_HI);
        }
        /* next step's half-spaces use this prediction shifted by one step */
        for (int k = 0; k < N; ++k) {
            int src = k + 2 <= N ? k + 2 : N;
            memcpy(pred_pos + 3 * k, xs + src * NX, sizeof(float) * 3);
        }
        have_pred = 1;
    } else {
        float e[NX];
        for (int i = 0; i < NX; ++i) {
            e[i] = x0[i] - x_ref[i];
        }
        mv_k_lqr(e, u0);
        for (int i = 0; i < NU; ++i) {
            u0[i] = clampf(u_ref[i] - u0[i], LINGP_U_LO, LINGP_U_HI);
        }
        have_pred = 0;
    }
    for (int i = 0; i < NU; ++i) {
        u_sq[i] = LINGP_U_HOVER_SQ * (1.0f + u0[i]);
    }
    if (status) {
        status->iterations = it;
        status->converged = converged;
        status->fallback = !accept;
        status->primal_residual = prim;
        status->dual_residual = dres;
    }
    return LINGP_OK;
}
