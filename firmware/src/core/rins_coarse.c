/*
 * rins_coarse.c — inertial-frame coarse alignment (see rins_coarse.h).
 */
#include "rins/rins_coarse.h"

#include <stddef.h>

#include "rins/rins_earth.h"
#include "rins/rins_nav.h"

void rins_coarse_init(rins_coarse_t *coarse, double step_s, double latitude_rad, double height_m,
                      uint32_t steps_per_epoch, uint32_t window_epochs)
{
    int i;
    int j;
    coarse->step_s = step_s;
    coarse->steps_per_epoch = (steps_per_epoch > 0u) ? steps_per_epoch : 1u;
    coarse->steps = 0u;
    coarse->latitude_rad = latitude_rad;
    coarse->gravity_m_s2 = rins_earth_normal_gravity(latitude_rad, height_m);
    coarse->q_s_s0 = rins_quat(1.0, 0.0, 0.0, 0.0);
    coarse->velocity_s0 = rins_vec3(0.0, 0.0, 0.0);
    coarse->dtheta_previous_s = rins_vec3(0.0, 0.0, 0.0);
    coarse->dv_previous_s = rins_vec3(0.0, 0.0, 0.0);
    coarse->has_previous = 0;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            coarse->sum_r_b.m[i][j] = 0.0;
        }
    }
    coarse->sum_r = rins_vec3(0.0, 0.0, 0.0);
    coarse->sum_b = rins_vec3(0.0, 0.0, 0.0);
    coarse->sum_w = 0.0;
    coarse->window_epochs = window_epochs;
    coarse->pairs = 0u;
}

/* Hann weight of epoch k = 1, 2, ... */
static double window_weight(const rins_coarse_t *coarse, uint32_t k)
{
    double s;
    if (coarse->window_epochs == 0u) {
        return 1.0;
    }
    if (k > coarse->window_epochs) {
        return 0.0;
    }
    s = rins_sin(RINS_PI * (double)k / (double)(coarse->window_epochs + 1u));
    return s * s;
}

/* sin x, 1 - cos x and x - sin x of the earth's turn x = omega t, by their
 * series for small x (where the last two would cancel) and by libm otherwise. */
static void earth_turn_terms(double x, double *sin_x, double *one_minus_cos_x, double *x_minus_sin_x)
{
    if (fabs(x) < 0.1) {
        const double x2 = x * x;
        *sin_x = x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0))));
        *one_minus_cos_x = x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (1.0 - x2 / 90.0))));
        *x_minus_sin_x = x * x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0 * (1.0 - x2 / 110.0))));
    } else {
        *sin_x = rins_sin(x);
        *one_minus_cos_x = 1.0 - rins_cos(x);
        *x_minus_sin_x = x - rins_sin(x);
    }
}

rins_vec3_t rins_coarse_reference_velocity(double latitude_rad, double gravity_m_s2, double t_s)
{
    /* Up (u) seen from n0 turns about the earth's axis w = (0, cos L, sin L)
     * by x = omega t (Rodrigues):  u(t) = u cos x + (w x u) sin x + w (w.u)(1 - cos x),
     * with w x u = (cos L, 0, 0) (east) and w.u = sin L.  Integrated from 0 to t:
     *   r = g/omega [u sin x + (w x u)(1 - cos x) + w sin L (x - sin x)]. */
    const double omega = RINS_WGS84_OMEGA_IE_RAD_S;
    const double c = rins_cos(latitude_rad);
    const double s = rins_sin(latitude_rad);
    const double k = gravity_m_s2 / omega;
    double sin_x;
    double one_minus_cos_x;
    double x_minus_sin_x;
    earth_turn_terms(omega * t_s, &sin_x, &one_minus_cos_x, &x_minus_sin_x);
    return rins_vec3(k * c * one_minus_cos_x, k * c * s * x_minus_sin_x, k * (sin_x + s * s * x_minus_sin_x));
}

void rins_coarse_step(rins_coarse_t *coarse, rins_vec3_t dtheta_s, rins_vec3_t dv_s)
{
    rins_vec3_t dv_sf;
    const rins_vec3_t zero = rins_vec3(0.0, 0.0, 0.0);
    if (!coarse->has_previous) {
        /* no earlier sample: its increments are taken equal to this one's,
         * which makes the coning and sculling terms vanish */
        coarse->dtheta_previous_s = dtheta_s;
        coarse->dv_previous_s = dv_s;
        coarse->has_previous = 1;
    }
    /* Specific-force increment in s(k-1): rotation 1/2 dtheta x dv and
     * sculling 1/12 (dtheta_{k-1} x dv + dv_{k-1} x dtheta), as in the
     * navigation step; then to s0 with the attitude at the step's start. */
    dv_sf = rins_vec3_add(
        dv_s, rins_vec3_add(rins_vec3_scale(rins_vec3_cross(dtheta_s, dv_s), 0.5),
                            rins_vec3_scale(rins_vec3_add(rins_vec3_cross(coarse->dtheta_previous_s, dv_s),
                                                          rins_vec3_cross(coarse->dv_previous_s, dtheta_s)),
                                            1.0 / 12.0)));
    coarse->velocity_s0 = rins_vec3_add(coarse->velocity_s0, rins_quat_rotate(coarse->q_s_s0, dv_sf));
    /* s0 is inertial: no navigation-frame rotation (zeta = 0). */
    coarse->q_s_s0 = rins_nav_attitude_update(coarse->q_s_s0, coarse->dtheta_previous_s, dtheta_s, zero);
    coarse->dtheta_previous_s = dtheta_s;
    coarse->dv_previous_s = dv_s;
    ++coarse->steps;
    if (coarse->steps % coarse->steps_per_epoch == 0u) {
        const double t = (double)coarse->steps * coarse->step_s;
        const rins_vec3_t r = rins_coarse_reference_velocity(coarse->latitude_rad, coarse->gravity_m_s2, t);
        const rins_vec3_t b = coarse->velocity_s0;
        const double w = window_weight(coarse, coarse->pairs + 1u);
        const double rv[3] = {w * r.x, w * r.y, w * r.z};
        const double bv[3] = {b.x, b.y, b.z};
        int i;
        int j;
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                coarse->sum_r_b.m[i][j] += rv[i] * bv[j];
            }
        }
        coarse->sum_r = rins_vec3_add(coarse->sum_r, rins_vec3_scale(r, w));
        coarse->sum_b = rins_vec3_add(coarse->sum_b, rins_vec3_scale(b, w));
        coarse->sum_w += w;
        ++coarse->pairs;
    }
}

/* Eigen-decomposition of a symmetric 4x4 matrix by cyclic Jacobi rotations
 * (A' = P^T A P zeroing one off-diagonal pair at a time): a is overwritten by
 * a diagonal matrix of the eigenvalues, the columns of v are the eigenvectors. */
static void symmetric4_eigen(double a[4][4], double v[4][4])
{
    int sweep;
    int p;
    int q;
    int k;
    for (p = 0; p < 4; ++p) {
        for (q = 0; q < 4; ++q) {
            v[p][q] = (p == q) ? 1.0 : 0.0;
        }
    }
    for (sweep = 0; sweep < 50; ++sweep) {
        double off = 0.0;
        double diag = 0.0;
        for (p = 0; p < 4; ++p) {
            diag += a[p][p] * a[p][p];
            for (q = p + 1; q < 4; ++q) {
                off += a[p][q] * a[p][q];
            }
        }
        if (!(off > 1.0e-36 * diag)) {
            break; /* converged (or not finite: the caller checks) */
        }
        for (p = 0; p < 3; ++p) {
            for (q = p + 1; q < 4; ++q) {
                double theta;
                double t;
                double c;
                double s;
                if (a[p][q] == 0.0) {
                    continue;
                }
                theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                t = 1.0 / (fabs(theta) + sqrt(theta * theta + 1.0));
                if (theta < 0.0) {
                    t = -t;
                }
                c = 1.0 / sqrt(t * t + 1.0);
                s = t * c;
                for (k = 0; k < 4; ++k) {
                    const double akp = a[k][p];
                    const double akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (k = 0; k < 4; ++k) {
                    const double apk = a[p][k];
                    const double aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (k = 0; k < 4; ++k) {
                    const double vkp = v[k][p];
                    const double vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
        }
    }
}

int rins_attitude_from_vector_pairs(const rins_mat3_t *b_matrix, rins_quat_t *q_source_target, double *eigen_gap)
{
    /* Horn (1987), closed-form absolute orientation: with S_ab = sum source_a
     * target_b (= B^T), the unit quaternion of the best rotation is the
     * eigenvector of the largest eigenvalue of N below. */
    const double (*bm)[3] = b_matrix->m;
    const double sxx = bm[0][0], sxy = bm[1][0], sxz = bm[2][0];
    const double syx = bm[0][1], syy = bm[1][1], syz = bm[2][1];
    const double szx = bm[0][2], szy = bm[1][2], szz = bm[2][2];
    double n[4][4];
    double v[4][4];
    double scale = 0.0;
    int i;
    int j;
    int best = 0;
    int second = -1;

    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            scale += fabs(bm[i][j]);
        }
    }
    if (!(scale > 0.0) || !isfinite(scale)) {
        return -1;
    }
    n[0][0] = sxx + syy + szz;
    n[0][1] = syz - szy;
    n[0][2] = szx - sxz;
    n[0][3] = sxy - syx;
    n[1][1] = sxx - syy - szz;
    n[1][2] = sxy + syx;
    n[1][3] = szx + sxz;
    n[2][2] = -sxx + syy - szz;
    n[2][3] = syz + szy;
    n[3][3] = -sxx - syy + szz;
    for (i = 0; i < 4; ++i) {
        for (j = 0; j < i; ++j) {
            n[i][j] = n[j][i];
        }
    }
    symmetric4_eigen(n, v);
    for (i = 1; i < 4; ++i) {
        if (n[i][i] > n[best][best]) {
            best = i;
        }
    }
    for (i = 0; i < 4; ++i) {
        if (i != best && (second < 0 || n[i][i] > n[second][second])) {
            second = i;
        }
    }
    if (eigen_gap != NULL) {
        *eigen_gap = (n[best][best] - n[second][second]) / fabs(n[best][best]);
    }
    *q_source_target = rins_quat_normalize(rins_quat(v[0][best], v[1][best], v[2][best], v[3][best]));
    return isfinite(q_source_target->w) ? 0 : -1;
}

int rins_coarse_solve(const rins_coarse_t *coarse, rins_quat_t *q_s_n)
{
    /* Weighted centred cross-covariance
     *   B = sum w r b^T - (sum w r)(sum w b)^T / sum w:
     * the unknown initial velocity (a constant in both sets) drops out. */
    rins_mat3_t b;
    rins_quat_t q_s0_n0;
    rins_quat_t q_n_n0;
    const double rv[3] = {coarse->sum_r.x, coarse->sum_r.y, coarse->sum_r.z};
    const double bv[3] = {coarse->sum_b.x, coarse->sum_b.y, coarse->sum_b.z};
    double inv_n;
    double t;
    int i;
    int j;
    if (coarse->pairs < 3u || !(coarse->sum_w > 0.0)) {
        return -1;
    }
    inv_n = 1.0 / coarse->sum_w;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            b.m[i][j] = coarse->sum_r_b.m[i][j] - rv[i] * bv[j] * inv_n;
        }
    }
    if (rins_attitude_from_vector_pairs(&b, &q_s0_n0, NULL) != 0) {
        return -1;
    }
    /* C_s_n = C_n0_n C_s0_n0 C_s_s0, C_n_n0 = rotation by the earth rate over t. */
    t = (double)coarse->steps * coarse->step_s;
    q_n_n0 = rins_quat_from_rotation_vector(rins_vec3_scale(rins_earth_rate_n(coarse->latitude_rad), t));
    *q_s_n = rins_quat_normalize(rins_quat_mul(rins_quat_conjugate(q_n_n0), rins_quat_mul(q_s0_n0, coarse->q_s_s0)));
    return 0;
}
