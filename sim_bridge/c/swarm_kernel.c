/* The simulator's per-physics-step effect models for the whole swarm, compiled (sim_bridge/kernel.py).
 *
 * The same arithmetic as the numpy path of sim_bridge/swarm_sim.py (the reference, and the
 * fallback without a compiler), in the same order where the order is ours, so that the two agree
 * to rounding: rotor speeds by the closed-form first-order lag, thrust kf w^2 (1 + ground-effect
 * gain) and yaw torque km w^2 per rotor at the arm positions, rotor and frame drag against the
 * wind, downwash over all pairs (both presets of sim_bridge/downwash.py), force and torque rotated
 * to the world frame; at the end of a control period the true state (body rates) and the onboard
 * estimate (true state plus the noise numpy drew) in one table.
 *
 * SI units; world frame z-up; quaternions (x, y, z, w); every array row-major, drones first.
 * No allocation: every array belongs to the Python wrapper, which sets the pointers once.
 */
#include <math.h>
#include <stddef.h>

enum { DOWNWASH_OFF = 0, DOWNWASH_REALISTIC = 1, DOWNWASH_PAPER = 2 };
enum { STATE_COLS = 13, VEC3_FIELDS = 7 };

typedef struct {
    int n;                       /* drones */
    int n_sub;                   /* physics steps per control period */
    int ground_effect;           /* 1: ground effect on */
    int drag;                    /* 1: rotor drag or frame drag on */
    int downwash;                /* DOWNWASH_* */
    int downwash_by_pair;        /* realistic preset: 1 sums unordered pairs (the numpy path's few-drone form) */
    double ge_h_min_m;           /* rotor height floor of the ground-effect gain (m) */
    double frame_drag_n_per_mps; /* frame drag, 0 without wind */
    double wind_mps[3];          /* world */
    double dw[6];                /* realistic: amplitude_n, rise_m, decay_m, width_0_m, width_slope;
                                    paper: coeff_1, coeff_2_per_m, coeff_3_m, beta_min_m, dz_min_m, max_lateral_m */
    const double *thrust_geometry; /* (n, 4, 4): [F_z, tau_x, tau_y, tau_z] per newton of each rotor */
    const double *yaw_row;         /* (n, 4): tau_z per (rad/s)^2 of each rotor (km times the yaw sign) */
    const double *ge_coeff;        /* (n): C (r_prop / 4)^2 (m^2) */
    const double *rotor_pos_t;     /* (n, 3, 4): rotor positions (m, body), one column per rotor */
    const double *drag_coeff;      /* (3): -c_xy, -c_xy, -c_z (0 with rotor drag off) */
    const double *lag_decay;       /* (n_sub, n): exp(-k dt / tau), k = 1..n_sub */
    const double *gain_ij;         /* (n, n): realistic s_ij, receiver i under source j */
    const double *prop_radius_m;   /* (n): paper preset, the source's propeller radius */
    const double *kf;              /* (n): thrust constant of the period (N / (rad/s)^2) */
    const double *u_cmd;           /* (n, 4): commanded squared rotor speeds of the period ((rad/s)^2) */
    double *w0;                    /* (n, 4): rotor speeds now (rad/s); the period's start, then its end */
    double *mix;                   /* (n, 4, 4): thrust_geometry * kf */
    double *ge_upright;            /* (n): ge_coeff, 0 for a drone not upright */
    double *w_sub;                 /* (n_sub, n, 4): rotor speeds after each physics step */
    double *state;                 /* (n, 13): position, quaternion, velocity, angular velocity (world) */
    double *force_torque;          /* (n, 6): world force (N) and torque (N m) of the current step */
    double *fz_sum;                /* (n): downwash f_z summed over the period's steps (N) */
    double *table;                 /* (7, n, 3) truth p, v, omega_body, estimate p, v, omega_body, f_a,
                                      then (3, n, 4) truth q, estimate q, rotor speeds w */
} simk_context;

/* Bullet's btMatrix3x3::setRotation (what pybullet.getMatrixFromQuaternion returns), row-major. */
static void rotation_matrix(const double *q, double *r)
{
    double d = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    double s = 2.0 / d;
    double xs = q[0] * s, ys = q[1] * s, zs = q[2] * s;
    double wx = q[3] * xs, wy = q[3] * ys, wz = q[3] * zs;
    double xx = q[0] * xs, xy = q[0] * ys, xz = q[0] * zs;
    double yy = q[1] * ys, yz = q[1] * zs, zz = q[2] * zs;
    r[0] = 1.0 - (yy + zz); r[1] = xy - wz;         r[2] = xz + wy;
    r[3] = xy + wz;         r[4] = 1.0 - (xx + zz); r[5] = yz - wx;
    r[6] = xz - wy;         r[7] = yz + wx;         r[8] = 1.0 - (xx + yy);
}

/* dq * q (Hamilton product, x y z w) as the numpy path forms it, L(dq) q with L's entries +-dq
 * (sim_bridge/noise.py), summed in the same order. */
static void rotate_left(const double *dq, const double *q, double *out)
{
    double x = dq[0], y = dq[1], z = dq[2], w = dq[3];
    out[0] = w * q[0] + -z * q[1] + y * q[2] + x * q[3];
    out[1] = z * q[0] + w * q[1] + -x * q[2] + y * q[3];
    out[2] = -y * q[0] + x * q[1] + w * q[2] + z * q[3];
    out[3] = -x * q[0] + -y * q[1] + -z * q[2] + w * q[3];
}

/* realistic preset (sim_bridge/downwash.py realistic_force_from_sq) for dz >= 0 */
static double realistic_force(const double *p, double dz, double dxy_sq, double gain)
{
    double dzp = dz > 0.0 ? dz : 0.0;
    double width = p[3] + p[4] * dzp;
    double envelope = exp(-dzp / p[2] - 0.5 * dxy_sq / (width * width));
    return (p[0] * gain) * expm1(-dzp / p[1]) * envelope;
}

/* paper preset (sim_bridge/downwash.py paper_force_z_n) */
static double paper_force(const double *p, double dz, double dxy, double prop_radius)
{
    if (!(dz > 0.0 && dxy < p[5]))
        return 0.0;
    double dz_alpha = dz > p[4] ? dz : p[4];
    double ratio = prop_radius / (4.0 * dz_alpha);
    double alpha = p[0] * (ratio * ratio);
    double beta = fabs(p[1] * dz + p[2]);
    if (beta < p[3])
        beta = p[3];
    double x = dxy / beta;
    return -alpha * exp(-0.5 * (x * x));
}

static void downwash(const simk_context *c, double *fz)
{
    int n = c->n;
    const double *s = c->state;
    for (int i = 0; i < n; i++)
        fz[i] = 0.0;
    if (c->downwash == DOWNWASH_REALISTIC && c->downwash_by_pair) {
        for (int i = 0; i < n; i++) {
            for (int j = i + 1; j < n; j++) {
                double dx = s[j * STATE_COLS] - s[i * STATE_COLS];
                double dy = s[j * STATE_COLS + 1] - s[i * STATE_COLS + 1];
                double dz = s[j * STATE_COLS + 2] - s[i * STATE_COLS + 2];
                if (dz == 0.0)
                    continue;
                double dxy_sq = dx * dx + dy * dy;
                if (dz > 0.0)
                    fz[i] += realistic_force(c->dw, dz, dxy_sq, c->gain_ij[i * n + j]);
                else
                    fz[j] += realistic_force(c->dw, -dz, dxy_sq, c->gain_ij[j * n + i]);
            }
        }
        return;
    }
    for (int i = 0; i < n; i++) {
        double sum = 0.0;
        for (int j = 0; j < n; j++) {
            double dx = s[j * STATE_COLS] - s[i * STATE_COLS];
            double dy = s[j * STATE_COLS + 1] - s[i * STATE_COLS + 1];
            double dz = s[j * STATE_COLS + 2] - s[i * STATE_COLS + 2];
            double dxy_sq = dx * dx + dy * dy;
            if (c->downwash == DOWNWASH_PAPER)
                sum += paper_force(c->dw, dz, sqrt(dxy_sq), c->prop_radius_m[j]);
            else
                sum += realistic_force(c->dw, dz, dxy_sq, c->gain_ij[i * n + j]);
        }
        fz[i] = sum;
    }
}

/* Per control period: the mixer with this period's kf, the ground-effect upright gate and the
 * rotor speeds of every physics step, w_k = w_cmd + (w_0 - w_cmd) exp(-k dt / tau), w_cmd = sqrt(u_cmd);
 * w0 becomes the speeds at the end of the period. */
void simk_begin_period(simk_context *c)
{
    int n = c->n;
    for (int i = 0; i < n; i++) {
        for (int e = 0; e < 16; e++)
            c->mix[i * 16 + e] = c->thrust_geometry[i * 16 + e] * c->kf[i];
        double r[9];
        rotation_matrix(c->state + i * STATE_COLS + 3, r);
        c->ge_upright[i] = r[8] > 0.0 ? c->ge_coeff[i] : 0.0;
        c->fz_sum[i] = 0.0;
    }
    for (int k = 0; k < c->n_sub; k++) {
        for (int i = 0; i < n; i++) {
            double decay = c->lag_decay[k * n + i];
            for (int m = 0; m < 4; m++) {
                double cmd = sqrt(c->u_cmd[i * 4 + m]);
                c->w_sub[(k * n + i) * 4 + m] = cmd + (c->w0[i * 4 + m] - cmd) * decay;
            }
        }
    }
    for (int e = 0; e < n * 4; e++)
        c->w0[e] = c->w_sub[(c->n_sub - 1) * n * 4 + e];
}

/* Physics step k of the period (0-based): world force and torque per drone into force_torque. */
void simk_forces(simk_context *c, int k)
{
    int n = c->n;
    double fz[n];
    if (c->downwash != DOWNWASH_OFF)
        downwash(c, fz);
    for (int i = 0; i < n; i++) {
        const double *s = c->state + i * STATE_COLS;
        const double *w = c->w_sub + (k * n + i) * 4;
        const double *mix = c->mix + i * 16;
        double r[9];
        rotation_matrix(s + 3, r);
        double thrust_in[4];
        for (int m = 0; m < 4; m++) {
            double w2 = w[m] * w[m];
            thrust_in[m] = w2;
            if (c->ground_effect) {
                const double *rp = c->rotor_pos_t + i * 12;
                double h = s[2] + (r[6] * rp[m] + r[7] * rp[4 + m] + r[8] * rp[8 + m]);
                if (h < c->ge_h_min_m)
                    h = c->ge_h_min_m;
                thrust_in[m] = w2 * (1.0 + c->ge_upright[i] / (h * h));
            }
        }
        double wrench[4];
        for (int row = 0; row < 4; row++) {
            double acc = 0.0;
            for (int m = 0; m < 4; m++)
                acc += mix[row * 4 + m] * thrust_in[m];
            wrench[row] = acc;
        }
        for (int m = 0; m < 4; m++)
            wrench[3] += c->yaw_row[i * 4 + m] * (w[m] * w[m]);
        double body[3] = {0.0, 0.0, 0.0};
        if (c->drag) {
            double air[3] = {s[7] - c->wind_mps[0], s[8] - c->wind_mps[1], s[9] - c->wind_mps[2]};
            double w_sum = w[0] + w[1] + w[2] + w[3];
            for (int a = 0; a < 3; a++) {
                double air_body = air[0] * r[a] + air[1] * r[3 + a] + air[2] * r[6 + a];
                body[a] = (w_sum * c->drag_coeff[a] - c->frame_drag_n_per_mps) * air_body;
            }
        }
        body[2] += wrench[0];
        double *ft = c->force_torque + i * 6;
        for (int a = 0; a < 3; a++) {
            ft[a] = r[a * 3] * body[0] + r[a * 3 + 1] * body[1] + r[a * 3 + 2] * body[2];
            ft[3 + a] = r[a * 3] * wrench[1] + r[a * 3 + 1] * wrench[2] + r[a * 3 + 2] * wrench[3];
        }
        if (c->downwash != DOWNWASH_OFF) {
            ft[2] += fz[i];
            c->fz_sum[i] += fz[i];
        }
    }
}

/* Truth, estimate, the period's mean downwash and the rotor speeds now into table (one block per
 * field, so that the caller gets each field's array from one copy); 0, or -1 if the state is not finite.
 * noise: (n, 12) standard normal draws [p 0-2, rotvec 3-5, v 6-8, omega 9-11] or NULL (no
 * estimate noise: the estimate repeats the truth); dq: (n, 4) attitude-noise quaternions dq
 * (the estimate is dq q) or NULL; std: position, velocity, rate standard deviations. */
int simk_end_period(simk_context *c, const double *noise, const double *dq, const double *std)
{
    int n = c->n;
    double finite = 0.0;
    double *v3 = c->table, *v4 = c->table + VEC3_FIELDS * n * 3;
    for (int i = 0; i < n; i++) {
        const double *s = c->state + i * STATE_COLS;
        double *p = v3 + i * 3, *v = p + n * 3, *w = v + n * 3, *ep = w + n * 3, *ev = ep + n * 3, *ew = ev + n * 3,
               *f = ew + n * 3;
        double *q = v4 + i * 4, *eq = q + n * 4, *rotor = eq + n * 4;
        double r[9];
        for (int e = 0; e < STATE_COLS; e++)
            finite += s[e];
        rotation_matrix(s + 3, r);
        const double *z = noise ? noise + i * 12 : NULL;
        for (int a = 0; a < 3; a++) {
            p[a] = s[a];
            v[a] = s[7 + a];
            /* omega_body = R^T omega_world */
            w[a] = s[10] * r[a] + s[11] * r[3 + a] + s[12] * r[6 + a];
            ep[a] = z ? p[a] + std[0] * z[a] : p[a];
            ev[a] = z ? v[a] + std[1] * z[6 + a] : v[a];
            ew[a] = z ? w[a] + std[2] * z[9 + a] : w[a];
        }
        for (int a = 0; a < 4; a++) {
            q[a] = s[3 + a];
            rotor[a] = c->w0[i * 4 + a];
        }
        if (dq)
            rotate_left(dq + i * 4, q, eq);
        else
            for (int a = 0; a < 4; a++)
                eq[a] = q[a];
        f[0] = 0.0;
        f[1] = 0.0;
        f[2] = c->fz_sum[i] / c->n_sub;
    }
    return isfinite(finite) ? 0 : -1;
}

/* Mocap measurement of the current true pose into out: positions (n, 3), quaternions (n, 4), kept (n, 1/0).
 * noise: (n, 7) standard normal draws [p 0-2, rotvec 3-5, dropout 6]; dq: (n, 4) quaternions dq
 * (the measurement is dq q) or NULL; a sample is kept when its dropout draw is >= drop_threshold (sim_bridge/mocap.py). */
void simk_mocap(const simk_context *c, const double *noise, const double *dq, double position_std_m,
                double drop_threshold, double *out)
{
    for (int i = 0; i < c->n; i++) {
        const double *s = c->state + i * STATE_COLS;
        const double *z = noise + i * 7;
        double *o = out + i * 3, *oq = out + c->n * 3 + i * 4;
        for (int a = 0; a < 3; a++)
            o[a] = position_std_m > 0.0 ? s[a] + position_std_m * z[a] : s[a];
        if (dq)
            rotate_left(dq + i * 4, s + 3, oq);
        else
            for (int a = 0; a < 4; a++)
                oq[a] = s[3 + a];
        out[c->n * 7 + i] = z[6] >= drop_threshold ? 1.0 : 0.0;
    }
}
