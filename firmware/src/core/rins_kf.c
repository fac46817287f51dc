/*
 * rins_kf.c — error-state Kalman filter of the fine alignment (see rins_kf.h).
 */
#include "rins/rins_kf.h"

#include <stddef.h>

#define N RINS_KF_STATES

typedef double kf_matrix_t[N][N];

/* ------------------------------------------------------------ 3x3 blocks */

static rins_mat3_t mat3_zero(void)
{
    rins_mat3_t z = {{{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}}};
    return z;
}

static rins_mat3_t mat3_skew(rins_vec3_t v)
{
    rins_mat3_t s = {{{0.0, -v.z, v.y}, {v.z, 0.0, -v.x}, {-v.y, v.x, 0.0}}};
    return s;
}

static rins_mat3_t mat3_scale(const rins_mat3_t *a, double k)
{
    rins_mat3_t r;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = k * a->m[i][j];
        }
    }
    return r;
}

/* a + k b */
static rins_mat3_t mat3_add_scaled(const rins_mat3_t *a, const rins_mat3_t *b, double k)
{
    rins_mat3_t r;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = a->m[i][j] + k * b->m[i][j];
        }
    }
    return r;
}

/* C S C^T */
static rins_mat3_t mat3_congruence(const rins_mat3_t *c, const rins_mat3_t *s)
{
    const rins_mat3_t cs = rins_mat3_mul(c, s);
    const rins_mat3_t ct = rins_mat3_transpose(c);
    return rins_mat3_mul(&cs, &ct);
}

static void put_block(kf_matrix_t m, int row, int col, const rins_mat3_t *b)
{
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            m[row + i][col + j] = b->m[i][j];
        }
    }
}

/* ------------------------------------------------------------------- API */

void rins_kf_init(rins_kf_t *kf, const rins_kf_model_t *model, const rins_kf_prior_t *prior,
                  const rins_mat3_t *c_s_n)
{
    int i;
    int j;
    kf->model = *model;
    for (i = 0; i < N; ++i) {
        kf->x[i] = 0.0;
        for (j = 0; j < N; ++j) {
            kf->p[i][j] = 0.0;
        }
    }
    for (i = 0; i < 3; ++i) {
        kf->p[RINS_KF_ATTITUDE + i][RINS_KF_ATTITUDE + i] = prior->attitude_sigma_rad[i] * prior->attitude_sigma_rad[i];
        kf->p[RINS_KF_VELOCITY + i][RINS_KF_VELOCITY + i] = prior->velocity_sigma_mps[i] * prior->velocity_sigma_mps[i];
        kf->p[RINS_KF_POSITION + i][RINS_KF_POSITION + i] = prior->position_sigma_m[i] * prior->position_sigma_m[i];
    }
    put_block(kf->p, RINS_KF_GYRO_BIAS, RINS_KF_GYRO_BIAS, &prior->gyro_bias_covariance_s);
    put_block(kf->p, RINS_KF_ACCEL_BIAS, RINS_KF_ACCEL_BIAS, &prior->accel_bias_covariance_s);
    kf->predictions = 0u;
    kf->updates = 0u;
    kf->updates_rejected = 0u;
    rins_kf_reset_errors(kf, c_s_n);
    kf->interval_s = 0.0;
    kf->c_integral = mat3_zero();
    kf->c_double_integral = mat3_zero();
    kf->specific_force_integral_n = rins_vec3(0.0, 0.0, 0.0);
}

rins_vec3_t rins_kf_accumulate(rins_kf_t *kf, const rins_mat3_t *c_s_n, rins_vec3_t dv_s, double step_s)
{
    rins_mat3_t c_mid;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            const double a_old = kf->c_integral.m[i][j];
            c_mid.m[i][j] = 0.5 * (kf->c_last.m[i][j] + c_s_n->m[i][j]);
            kf->c_integral.m[i][j] = a_old + c_mid.m[i][j] * step_s;
            /* A is linear over the step: its integral is the trapezoid. */
            kf->c_double_integral.m[i][j] += 0.5 * step_s * (a_old + kf->c_integral.m[i][j]);
        }
    }
    kf->c_last = *c_s_n;
    kf->interval_s += step_s;
    {
        const rins_vec3_t dv_n = rins_mat3_mul_vec(&c_mid, dv_s);
        kf->specific_force_integral_n = rins_vec3_add(kf->specific_force_integral_n, dv_n);
        return dv_n;
    }
}

/* Transition matrix of the interval, block by block (see rins_kf.h). */
static void transition_matrix(const rins_kf_t *kf, const rins_earth_t *earth, kf_matrix_t phi)
{
    const double d = kf->interval_s;
    const rins_mat3_t *a = &kf->c_integral;
    const rins_mat3_t *b = &kf->c_double_integral;
    const rins_vec3_t f_int = kf->specific_force_integral_n;
    const rins_vec3_t f_mean = rins_vec3_scale(f_int, 1.0 / d);
    const rins_mat3_t w_in = mat3_skew(earth->omega_in_n);
    const rins_mat3_t w_in2 = rins_mat3_mul(&w_in, &w_in);
    const rins_mat3_t f_int_x = mat3_skew(f_int);
    const rins_mat3_t f_mean_x = mat3_skew(f_mean);
    const double r_m = earth->radius_meridian_plus_height_m;
    const double r_n = earth->radius_prime_vertical_plus_height_m;
    const double omega = RINS_WGS84_OMEGA_IE_RAD_S;
    rins_mat3_t w_c = mat3_skew(rins_vec3_add(rins_vec3_scale(earth->omega_ie_n, 2.0), earth->omega_en_n));
    rins_mat3_t blk;
    int i;
    int j;

    for (i = 0; i < N; ++i) {
        for (j = 0; j < N; ++j) {
            phi[i][j] = (i == j) ? 1.0 : 0.0;
        }
    }
    if (!kf->model.vertical_coriolis) {
        /* HOLD: the mechanisation's Coriolis term uses v_up = 0 */
        w_c.m[0][2] = 0.0;
        w_c.m[1][2] = 0.0;
    }
    /* attitude rows */
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            phi[i][j] += -w_in.m[i][j] * d + 0.5 * w_in2.m[i][j] * d * d;
        }
    }
    phi[RINS_KF_ATTITUDE + 0][RINS_KF_VELOCITY + 1] = -d / r_m;
    phi[RINS_KF_ATTITUDE + 1][RINS_KF_VELOCITY + 0] = d / r_n;
    phi[RINS_KF_ATTITUDE + 2][RINS_KF_VELOCITY + 0] = d * earth->tan_latitude / r_n;
    /* latitude error dL = dp_N / R_M changes the earth rate by (0, -w sin L, w cos L) dL */
    phi[RINS_KF_ATTITUDE + 1][RINS_KF_POSITION + 1] = -d * omega * earth->sin_latitude / r_m;
    phi[RINS_KF_ATTITUDE + 2][RINS_KF_POSITION + 1] = d * omega * earth->cos_latitude / r_m;
    /* phi(d) = -int (I - [w x](d - t)) C eps dt = (-A + [w x] B) eps */
    blk = rins_mat3_mul(&w_in, b);
    blk = mat3_add_scaled(&blk, a, -1.0);
    put_block(phi, RINS_KF_ATTITUDE, RINS_KF_GYRO_BIAS, &blk);

    /* velocity rows: int [f x] (I - [w x] t) dt ~ [F x] - [f x][w x] d^2/2 */
    blk = rins_mat3_mul(&f_mean_x, &w_in);
    blk = mat3_add_scaled(&f_int_x, &blk, -0.5 * d * d);
    put_block(phi, RINS_KF_VELOCITY, RINS_KF_ATTITUDE, &blk);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            phi[RINS_KF_VELOCITY + i][RINS_KF_VELOCITY + j] -= w_c.m[i][j] * d;
        }
    }
    blk = rins_mat3_mul(&f_mean_x, b);
    blk = mat3_scale(&blk, -1.0);
    put_block(phi, RINS_KF_VELOCITY, RINS_KF_GYRO_BIAS, &blk);
    put_block(phi, RINS_KF_VELOCITY, RINS_KF_ACCEL_BIAS, a);

    /* position rows */
    blk = mat3_scale(&f_int_x, 0.5 * d);
    put_block(phi, RINS_KF_POSITION, RINS_KF_ATTITUDE, &blk);
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            phi[RINS_KF_POSITION + i][RINS_KF_VELOCITY + j] = ((i == j) ? d : 0.0) - 0.5 * d * d * w_c.m[i][j];
        }
    }
    blk = rins_mat3_mul(&f_mean_x, b);
    blk = mat3_scale(&blk, -d / 3.0);
    put_block(phi, RINS_KF_POSITION, RINS_KF_GYRO_BIAS, &blk);
    put_block(phi, RINS_KF_POSITION, RINS_KF_ACCEL_BIAS, b);

    if (kf->model.vertical_free) {
        /* normal gravity falls off as g (1 - 2 h / R): dv_U' = (2 g / R) dp_U */
        const double k = 2.0 * -earth->gravity_n.z / sqrt(r_m * r_n);
        phi[RINS_KF_VELOCITY + 2][RINS_KF_POSITION + 2] = k * d;
        phi[RINS_KF_POSITION + 2][RINS_KF_POSITION + 2] = 1.0 + 0.5 * k * d * d;
    }
}

/* Continuous noise density Q_c (block diagonal), in n for the navigation
 * errors (the attitude at the interval's end maps the s-frame densities). */
static void noise_density(const rins_kf_t *kf, rins_mat3_t blocks[4])
{
    blocks[0] = mat3_congruence(&kf->c_last, &kf->model.gyro_noise_density_s);
    blocks[1] = mat3_congruence(&kf->c_last, &kf->model.accel_noise_density_s);
    blocks[2] = kf->model.gyro_bias_walk_density_s;
    blocks[3] = kf->model.accel_bias_walk_density_s;
}

/* The state layout of rins_kf.h is five blocks of three; the noise drives
 * blocks 0, 1, 3, 4 (attitude, velocity, the two biases), not the position. */
static int noise_block(int state)
{
    static const int block_of[5] = {0, 1, -1, 2, 3};
    return block_of[state / 3];
}

/* A matrix by rows of its non-zero entries: Phi is sparse (about 100 of
 * 225), and the covariance products only need those. */
typedef struct {
    int count[N];
    int col[N][N];
    double value[N][N];
} sparse_rows_t;

static void sparse_from(const kf_matrix_t m, double diagonal_offset, double scale, sparse_rows_t *rows)
{
    int i;
    int k;
    for (i = 0; i < N; ++i) {
        int n = 0;
        for (k = 0; k < N; ++k) {
            const double v = (m[i][k] - ((i == k) ? diagonal_offset : 0.0)) * scale;
            if (v != 0.0) {
                rows->col[i][n] = k;
                rows->value[i][n] = v;
                ++n;
            }
        }
        rows->count[i] = n;
    }
}

void rins_kf_predict(rins_kf_t *kf, const rins_earth_t *earth)
{
    kf_matrix_t phi;
    kf_matrix_t tmp;
    sparse_rows_t rows;
    rins_mat3_t q_blocks[4];
    double x_new[N];
    const double d = kf->interval_s;
    int i;
    int j;
    int n;

    if (!(d > 0.0)) {
        return;
    }
    transition_matrix(kf, earth, phi);
    sparse_from((const double (*)[N])phi, 0.0, 1.0, &rows);

    /* x <- Phi x;  tmp = Phi P */
    for (i = 0; i < N; ++i) {
        double xi = 0.0;
        for (j = 0; j < N; ++j) {
            tmp[i][j] = 0.0;
        }
        for (n = 0; n < rows.count[i]; ++n) {
            const int k = rows.col[i][n];
            const double f = rows.value[i][n];
            xi += f * kf->x[k];
            for (j = 0; j < N; ++j) {
                tmp[i][j] += f * kf->p[k][j];
            }
        }
        x_new[i] = xi;
    }
    /* P = tmp Phi^T (upper triangle; the result is symmetric) */
    for (i = 0; i < N; ++i) {
        kf->x[i] = x_new[i];
        for (j = i; j < N; ++j) {
            double v = 0.0;
            for (n = 0; n < rows.count[j]; ++n) {
                v += tmp[i][rows.col[j][n]] * rows.value[j][n];
            }
            kf->p[i][j] = v;
        }
    }

    /* Q_d = Q_c d + (F Q_c + Q_c F^T) d^2/2 + F Q_c F^T d^3/3 with F = (Phi - I)/d
     * the interval's mean system matrix.  tmp <- G = F Q_c (Q_c block diagonal). */
    sparse_from((const double (*)[N])phi, 1.0, 1.0 / d, &rows);
    noise_density(kf, q_blocks);
    for (i = 0; i < N; ++i) {
        for (j = 0; j < N; ++j) {
            tmp[i][j] = 0.0;
        }
        for (n = 0; n < rows.count[i]; ++n) {
            const int k = rows.col[i][n];
            const int blk = noise_block(k);
            if (blk >= 0) {
                const int c0 = 3 * (k / 3);
                const int r = k - c0;
                for (j = 0; j < 3; ++j) {
                    tmp[i][c0 + j] += rows.value[i][n] * q_blocks[blk].m[r][j];
                }
            }
        }
    }
    for (i = 0; i < N; ++i) {
        const int bi = noise_block(i);
        for (j = i; j < N; ++j) {
            double fqf = 0.0;
            double q = 0.0;
            for (n = 0; n < rows.count[j]; ++n) {
                fqf += tmp[i][rows.col[j][n]] * rows.value[j][n];
            }
            if (bi >= 0 && i / 3 == j / 3) {
                q = q_blocks[bi].m[i % 3][j % 3];
            }
            /* upper triangle, then mirrored: P stays symmetric to the bit */
            kf->p[i][j] += q * d + (tmp[i][j] + tmp[j][i]) * 0.5 * d * d + fqf * d * d * d / 3.0;
            kf->p[j][i] = kf->p[i][j];
        }
    }
    ++kf->predictions;
    kf->interval_s = 0.0;
    kf->c_integral = mat3_zero();
    kf->c_double_integral = mat3_zero();
    kf->specific_force_integral_n = rins_vec3(0.0, 0.0, 0.0);
}

int rins_kf_update(rins_kf_t *kf, int index, double z, double r)
{
    double p_col[N];
    double gain[N];
    double s;
    double innovation;
    int i;
    int j;

    if (index < 0 || index >= N || !(r > 0.0) || !isfinite(z)) {
        ++kf->updates_rejected;
        return -1;
    }
    s = kf->p[index][index] + r;
    if (!(s > 0.0) || !isfinite(s)) {
        ++kf->updates_rejected;
        return -1;
    }
    for (i = 0; i < N; ++i) {
        p_col[i] = kf->p[i][index];
        gain[i] = p_col[i] / s;
    }
    innovation = z - kf->x[index];
    for (i = 0; i < N; ++i) {
        kf->x[i] += gain[i] * innovation;
    }
    /* Joseph: (I - K h^T) P (I - K h^T)^T + K r K^T
     *       = P - K (P h)^T - (P h) K^T + K (h^T P h + r) K^T, with P h = p_col. */
    for (i = 0; i < N; ++i) {
        for (j = i; j < N; ++j) {
            const double v = kf->p[i][j] - gain[i] * p_col[j] - p_col[i] * gain[j] + s * gain[i] * gain[j];
            kf->p[i][j] = v;
            kf->p[j][i] = v;
        }
    }
    ++kf->updates;
    return 0;
}

void rins_kf_reset_errors(rins_kf_t *kf, const rins_mat3_t *c_s_n)
{
    int i;
    for (i = 0; i < N; ++i) {
        kf->x[i] = 0.0;
    }
    kf->c_last = *c_s_n;
}

double rins_kf_sigma(const rins_kf_t *kf, int index)
{
    return (index >= 0 && index < N) ? sqrt(kf->p[index][index]) : (double)NAN;
}
