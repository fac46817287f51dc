/*
 * test_align.c — self-alignment: coarse alignment, the Kalman filter and the
 * start-up state machine, against independent truths.
 *
 *   vector pairs: a known rotation is recovered (Horn / Davenport)
 *   apparent gravity: the closed form equals a numerical integration
 *   coarse alignment: 2 min, table turning, perfect sensors, 8 headings: < 1 arcsec
 *   covariance: equals the analytic covariance of random walks and a
 *     turning bias (polynomial dynamics: exact), Kalman update = textbook
 *   covariance symmetric and positive definite through 24 h (own Cholesky)
 *   state machine: phases, times, thresholds, damped mode; GIVEN = rins_nav
 *   configuration errors name the field and the axis
 *
 * The increments come from this file's own kinematics (Simpson sub-steps of
 * the body rate and specific force of a base at rest on the turning earth),
 * nothing of the core.
 */
#include "test_support.h"

#include <string.h>

#include "rins/rins_coarse.h"
#include "rins/rins_ins.h"
#include "rins/rins_kf.h"
#include "rins/rins_nav.h"

#define OMEGA_IE 7.292115e-5
#define ARCSEC (TEST_DEG / 3600.0)

/* ------------------------------------------------------- own small algebra */

typedef struct {
    double m[3][3];
} m3_t;

/* Active rotation by angle about a unit axis (Rodrigues). */
static m3_t rotation(const double axis[3], double angle)
{
    const double c = cos(angle);
    const double s = sin(angle);
    const double x = axis[0], y = axis[1], z = axis[2];
    m3_t r = {{{c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s},
               {y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s},
               {z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)}}};
    return r;
}

static m3_t m3_mul(const m3_t *a, const m3_t *b)
{
    m3_t r;
    int i, j, k;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            r.m[i][j] = 0.0;
            for (k = 0; k < 3; ++k) {
                r.m[i][j] += a->m[i][k] * b->m[k][j];
            }
        }
    }
    return r;
}

static void m3_apply(const m3_t *a, const double v[3], double out[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = a->m[i][0] * v[0] + a->m[i][1] * v[1] + a->m[i][2] * v[2];
    }
}

static void m3_apply_transposed(const m3_t *a, const double v[3], double out[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = a->m[0][i] * v[0] + a->m[1][i] * v[1] + a->m[2][i] * v[2];
    }
}

/* Rotation angle between a quaternion's DCM and a matrix. */
static double angle_between(const rins_quat_t *q, const m3_t *c)
{
    const double w = q->w, x = q->x, y = q->y, z = q->z;
    const double cq[3][3] = {{w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)},
                             {2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)},
                             {2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z}};
    double d[3] = {0.0, 0.0, 0.0};
    int i;
    /* vee of C_q^T C - its transpose: 2 sin(angle) times the axis */
    for (i = 0; i < 3; ++i) {
        const int j = (i + 1) % 3, k = (i + 2) % 3;
        int l;
        double a = 0.0, b = 0.0;
        for (l = 0; l < 3; ++l) {
            a += cq[l][k] * c->m[l][j];
            b += cq[l][j] * c->m[l][k];
        }
        d[i] = 0.5 * (a - b);
    }
    return asin(fmin(1.0, sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])));
}

/* --------------------------------------------------- a base on the turning earth */

typedef struct {
    double lat;
    double gravity;
    m3_t c_b_n;      /* vehicle attitude (any rotation) */
    double rate;     /* table rate about the IMU's z */
    double step;
} base_t;

/* C_s_n(t) = C_b_n Rz(rate t): s is b turned by the table angle about z. */
static m3_t c_s_n_at(const base_t *b, double t)
{
    const double z[3] = {0.0, 0.0, 1.0};
    const m3_t r = rotation(z, b->rate * t);
    return m3_mul(&b->c_b_n, &r);
}

/* omega_is_s and f_s of the base at rest (n is earth-fixed). */
static void sensed(const base_t *b, double t, double omega_s[3], double f_s[3])
{
    const double omega_n[3] = {0.0, OMEGA_IE * cos(b->lat), OMEGA_IE * sin(b->lat)};
    const double f_n[3] = {0.0, 0.0, b->gravity};
    const m3_t c = c_s_n_at(b, t);
    m3_apply_transposed(&c, omega_n, omega_s);
    omega_s[2] += b->rate;
    m3_apply_transposed(&c, f_n, f_s);
}

/* Increments over step k by Simpson's rule on 8 sub-intervals. */
static void increments(const base_t *b, uint64_t k, rins_vec3_t *dtheta, rins_vec3_t *dv)
{
    const int sub = 8;
    double th[3] = {0.0, 0.0, 0.0};
    double ve[3] = {0.0, 0.0, 0.0};
    int i, j;
    for (i = 0; i <= sub; ++i) {
        const double w = (i == 0 || i == sub) ? 1.0 : ((i % 2) ? 4.0 : 2.0);
        double om[3], f[3];
        sensed(b, ((double)k + (double)i / sub) * b->step, om, f);
        for (j = 0; j < 3; ++j) {
            th[j] += w * om[j];
            ve[j] += w * f[j];
        }
    }
    *dtheta = rins_vec3(th[0], th[1], th[2]);
    *dtheta = rins_vec3_scale(*dtheta, b->step / (3.0 * sub));
    *dv = rins_vec3_scale(rins_vec3(ve[0], ve[1], ve[2]), b->step / (3.0 * sub));
}

/* ------------------------------------------------------------------ tests */

static void test_vector_pairs_recover_a_known_rotation(void **state)
{
    const double axes[4][3] = {{0.0, 0.0, 1.0}, {0.6, -0.8, 0.0}, {0.48, 0.6, 0.64}, {1.0, 0.0, 0.0}};
    const double angles[4] = {0.3, 2.5, -1.2, 3.14159};
    const double src[5][3] = {{1.0, 0.2, 0.1}, {0.0, 3.0, -1.0}, {-2.0, 0.5, 0.7}, {0.3, -0.3, 2.0}, {1.0, 1.0, 1.0}};
    int a;
    (void)state;
    for (a = 0; a < 4; ++a) {
        const m3_t r = rotation(axes[a], angles[a]);
        rins_mat3_t b;
        rins_quat_t q;
        double gap;
        int i, j, k;
        memset(&b, 0, sizeof b);
        for (k = 0; k < 5; ++k) {
            double tgt[3];
            m3_apply(&r, src[k], tgt);
            for (i = 0; i < 3; ++i) {
                for (j = 0; j < 3; ++j) {
                    b.m[i][j] += tgt[i] * src[k][j];
                }
            }
        }
        assert_int_equal(rins_attitude_from_vector_pairs(&b, &q, &gap), 0);
        assert_at_most(angle_between(&q, &r), 1e-12);
        assert_true(gap > 0.01);
    }
    {
        rins_mat3_t zero;
        rins_quat_t q;
        memset(&zero, 0, sizeof zero);
        assert_int_equal(rins_attitude_from_vector_pairs(&zero, &q, NULL), -1);
        zero.m[1][2] = (double)NAN;
        assert_int_equal(rins_attitude_from_vector_pairs(&zero, &q, NULL), -1);
    }
}

static void test_apparent_gravity_closed_form_equals_integration(void **state)
{
    /* Integrate up(t) in n0, turned about the earth's axis by omega t,
     * with Simpson's rule, and compare with the closed form. */
    const double lat = 30.0 * TEST_DEG;
    const double g = 9.79;
    const double w_axis[3] = {0.0, cos(lat), sin(lat)};
    const double up[3] = {0.0, 0.0, 1.0};
    const double times[4] = {1.0, 120.0, 600.0, 86400.0};
    int n;
    (void)state;
    for (n = 0; n < 4; ++n) {
        const int steps = 20000;
        const double h = times[n] / steps;
        double acc[3] = {0.0, 0.0, 0.0};
        rins_vec3_t r;
        int i, j;
        for (i = 0; i <= steps; ++i) {
            const double w = (i == 0 || i == steps) ? 1.0 : ((i % 2) ? 4.0 : 2.0);
            const m3_t c = rotation(w_axis, OMEGA_IE * h * i);
            double u[3];
            m3_apply(&c, up, u);
            for (j = 0; j < 3; ++j) {
                acc[j] += w * g * u[j] * h / 3.0;
            }
        }
        r = rins_coarse_reference_velocity(lat, g, times[n]);
        assert_near(r.x, acc[0], 1e-11 * g * times[n]);
        assert_near(r.y, acc[1], 1e-11 * g * times[n]);
        assert_near(r.z, acc[2], 1e-11 * g * times[n]);
    }
}

static void test_coarse_alignment_from_any_heading_with_the_table_turning(void **state)
{
    /* 2 min at 100 Hz, perfect sensors, tilted 2/-3 deg, 8 headings */
    const double x_axis[3] = {1.0, 0.0, 0.0};
    const double y_axis[3] = {0.0, 1.0, 0.0};
    const double z_axis[3] = {0.0, 0.0, 1.0};
    int h;
    (void)state;
    for (h = 0; h < 8; ++h) {
        base_t b;
        rins_coarse_t coarse;
        rins_quat_t q;
        m3_t truth;
        const m3_t yaw = rotation(z_axis, -45.0 * TEST_DEG * h);
        const m3_t pitch = rotation(x_axis, 2.0 * TEST_DEG);
        const m3_t roll = rotation(y_axis, -3.0 * TEST_DEG);
        const m3_t yp = m3_mul(&yaw, &pitch);
        uint64_t k;
        b.lat = 30.0 * TEST_DEG;
        b.gravity = 9.7932;
        b.c_b_n = m3_mul(&yp, &roll);
        b.rate = 6.0 * TEST_DEG;
        b.step = 0.01;
        rins_coarse_init(&coarse, b.step, b.lat, 0.0, 100u, 120u);
        for (k = 0; k < 12000u; ++k) {
            rins_vec3_t dtheta, dv;
            increments(&b, k, &dtheta, &dv);
            rins_coarse_step(&coarse, dtheta, dv);
        }
        assert_int_equal(rins_coarse_solve(&coarse, &q), 0);
        truth = c_s_n_at(&b, 120.0);
        print_message("coarse, heading %3d deg: attitude error %.3g arcsec\n", 45 * h,
                      angle_between(&q, &truth) / ARCSEC);
        assert_at_most(angle_between(&q, &truth), 1.0 * ARCSEC);
    }
    {
        rins_coarse_t c;
        rins_quat_t q;
        rins_coarse_init(&c, 0.01, 0.5, 0.0, 100u, 0u);
        assert_int_equal(rins_coarse_solve(&c, &q), -1); /* no epochs yet */
    }
}

/* ------------------------------------------------------------ the filter */

/* An earth with no rotation and flat radii: the filter's model reduces to
 * the chains whose covariance is known in closed form. */
static rins_earth_t still_earth(double g)
{
    rins_earth_t e;
    memset(&e, 0, sizeof e);
    e.cos_latitude = 1.0;
    e.radius_meridian_m = 1e300;
    e.radius_prime_vertical_m = 1e300;
    e.radius_meridian_plus_height_m = 1e300;
    e.radius_prime_vertical_plus_height_m = 1e300;
    e.gravity_n = rins_vec3(0.0, 0.0, -g);
    return e;
}

static rins_mat3_t diag3(double a, double b, double c)
{
    rins_mat3_t m;
    memset(&m, 0, sizeof m);
    m.m[0][0] = a;
    m.m[1][1] = b;
    m.m[2][2] = c;
    return m;
}

static void model_and_prior(rins_kf_model_t *model, rins_kf_prior_t *prior, double arw, double vrw, double sigma_eps,
                            double sigma_nabla, double sigma_phi)
{
    int i;
    memset(model, 0, sizeof *model);
    model->gyro_noise_density_s = diag3(arw * arw, arw * arw, arw * arw);
    model->accel_noise_density_s = diag3(vrw * vrw, vrw * vrw, vrw * vrw);
    model->gyro_bias_walk_density_s = diag3(0.0, 0.0, 0.0);
    model->accel_bias_walk_density_s = diag3(0.0, 0.0, 0.0);
    for (i = 0; i < 3; ++i) {
        prior->attitude_sigma_rad[i] = sigma_phi;
        prior->velocity_sigma_mps[i] = 0.0;
        prior->position_sigma_m[i] = 0.0;
    }
    prior->gyro_bias_covariance_s = diag3(sigma_eps * sigma_eps, sigma_eps * sigma_eps, sigma_eps * sigma_eps);
    prior->accel_bias_covariance_s = diag3(sigma_nabla * sigma_nabla, sigma_nabla * sigma_nabla, sigma_nabla * sigma_nabla);
}

static void test_covariance_equals_the_analytic_random_walks(void **state)
{
    /* Level, not turning, f = (0, 0, g), no earth rate:
     *   phi_E = phi_0 - eps_x t - W_g,   dv_N = g int phi_E + nabla_y t + W_a,   dp_N = int dv_N
     * whose covariances are polynomials in t; the filter's Phi and Q_d must
     * give them exactly (to round-off) after any number of intervals. */
    const double g = 9.8, arw = 1e-6, vrw = 2e-5, se = 1e-7, sn = 3e-5, sp = 1e-3;
    const double t = 600.0;
    static rins_kf_t kf;
    rins_kf_model_t model;
    rins_kf_prior_t prior;
    const rins_mat3_t identity = rins_mat3_identity();
    const rins_earth_t earth = still_earth(g);
    int k, j;
    (void)state;
    model_and_prior(&model, &prior, arw, vrw, se, sn, sp);
    rins_kf_init(&kf, &model, &prior, &identity);
    for (k = 0; k < 600; ++k) {
        for (j = 0; j < 10; ++j) {
            (void)rins_kf_accumulate(&kf, &identity, rins_vec3(0.0, 0.0, g * 0.1), 0.1);
        }
        rins_kf_predict(&kf, &earth);
    }
    {
        const double p_phi = sp * sp + se * se * t * t + arw * arw * t;
        const double p_v = g * g * sp * sp * t * t + g * g * se * se * t * t * t * t / 4.0 + g * g * arw * arw * t * t * t / 3.0 +
                           sn * sn * t * t + vrw * vrw * t;
        const double p_phi_v = g * sp * sp * t + g * se * se * t * t * t / 2.0 + g * arw * arw * t * t / 2.0;
        const double p_p = g * g * sp * sp * t * t * t * t / 4.0 + g * g * se * se * pow(t, 6.0) / 36.0 +
                           g * g * arw * arw * pow(t, 5.0) / 20.0 + sn * sn * t * t * t * t / 4.0 + vrw * vrw * t * t * t / 3.0;
        const int e = RINS_KF_ATTITUDE, vn = RINS_KF_VELOCITY + 1, pn = RINS_KF_POSITION + 1;
        assert_near(kf.p[e][e], p_phi, 1e-9 * p_phi);
        assert_near(kf.p[vn][vn], p_v, 1e-9 * p_v);
        assert_near(kf.p[e][vn], p_phi_v, 1e-9 * p_phi_v);
        assert_near(kf.p[pn][pn], p_p, 1e-6 * p_p);
        assert_near(kf.p[e][RINS_KF_GYRO_BIAS], -se * se * t, 1e-9 * se * se * t);
    }
}

static void test_covariance_follows_a_bias_turning_with_the_table(void **state)
{
    /* A bias in s, the table turning: phi(t) = -int_0^t Rz(w tau) dtau eps, so
     * P_EE = sigma^2 |int|^2 = sigma^2 2 (1 - cos w t) / w^2 (horizontal: modulated),
     * P_UU = sigma^2 t^2 (the axis bias: not). */
    const double w = 6.0 * TEST_DEG, se = 1e-7, step = 0.01;
    static rins_kf_t kf;
    rins_kf_model_t model;
    rins_kf_prior_t prior;
    const rins_earth_t earth = still_earth(9.8);
    const rins_mat3_t identity = rins_mat3_identity();
    const double z[3] = {0.0, 0.0, 1.0};
    uint64_t k;
    (void)state;
    model_and_prior(&model, &prior, 1e-30, 1e-30, se, 1e-30, 0.0);
    rins_kf_init(&kf, &model, &prior, &identity);
    for (k = 1; k <= 10000u; ++k) { /* 100 s, 1 s intervals */
        const m3_t c = rotation(z, w * step * (double)k);
        rins_mat3_t cm;
        memcpy(cm.m, c.m, sizeof cm.m);
        (void)rins_kf_accumulate(&kf, &cm, rins_vec3(0.0, 0.0, 0.0), step);
        if (k % 100u == 0u) {
            rins_kf_predict(&kf, &earth);
        }
    }
    {
        const double t = 100.0;
        const double p_h = se * se * 2.0 * (1.0 - cos(w * t)) / (w * w);
        assert_near(kf.p[0][0], p_h, 1e-6 * p_h);
        assert_near(kf.p[1][1], p_h, 1e-6 * p_h);
        assert_near(kf.p[2][2], se * se * t * t, 1e-9 * se * se * t * t);
    }
}

static void fill_random_spd(double p[RINS_KF_STATES][RINS_KF_STATES], unsigned seed)
{
    /* P = L L^T + I with a deterministic pseudo-random L */
    double l[RINS_KF_STATES][RINS_KF_STATES];
    unsigned s = seed;
    int i, j, k;
    for (i = 0; i < RINS_KF_STATES; ++i) {
        for (j = 0; j < RINS_KF_STATES; ++j) {
            s = s * 1103515245u + 12345u;
            l[i][j] = (j <= i) ? ((double)(s >> 8) / 16777216.0 - 0.5) : 0.0;
        }
    }
    for (i = 0; i < RINS_KF_STATES; ++i) {
        for (j = 0; j < RINS_KF_STATES; ++j) {
            p[i][j] = (i == j) ? 1.0 : 0.0;
            for (k = 0; k < RINS_KF_STATES; ++k) {
                p[i][j] += l[i][k] * l[j][k];
            }
        }
    }
}

static void test_update_is_the_textbook_kalman_update(void **state)
{
    static rins_kf_t kf;
    double p0[RINS_KF_STATES][RINS_KF_STATES];
    const int idx = 7;
    const double r = 0.3, z = 1.25;
    int i, j;
    (void)state;
    memset(&kf, 0, sizeof kf);
    fill_random_spd(kf.p, 7u);
    memcpy(p0, kf.p, sizeof p0);
    for (i = 0; i < RINS_KF_STATES; ++i) {
        kf.x[i] = 0.01 * i;
    }
    assert_int_equal(rins_kf_update(&kf, idx, z, r), 0);
    for (i = 0; i < RINS_KF_STATES; ++i) {
        const double s = p0[idx][idx] + r;
        assert_near(kf.x[i], 0.01 * i + p0[i][idx] / s * (z - 0.01 * idx), 1e-14);
        for (j = 0; j < RINS_KF_STATES; ++j) {
            assert_near(kf.p[i][j], p0[i][j] - p0[i][idx] * p0[idx][j] / s, 1e-13);
            assert_true(kf.p[i][j] == kf.p[j][i]);
        }
    }
    assert_int_equal(rins_kf_update(&kf, idx, z, 0.0), -1);
    assert_int_equal(rins_kf_update(&kf, idx, (double)NAN, 1.0), -1);
    assert_int_equal(rins_kf_update(&kf, RINS_KF_STATES, z, 1.0), -1);
    assert_int_equal((int)kf.updates_rejected, 3);
}

/* Cholesky of a copy: 1 if positive definite (every pivot > 0). */
static int positive_definite(const rins_kf_t *kf, double *min_pivot)
{
    double a[RINS_KF_STATES][RINS_KF_STATES];
    int i, j, k;
    memcpy(a, kf->p, sizeof a);
    *min_pivot = (double)INFINITY;
    for (j = 0; j < RINS_KF_STATES; ++j) {
        double d = a[j][j];
        for (k = 0; k < j; ++k) {
            d -= a[j][k] * a[j][k];
        }
        /* relative to the diagonal: the states' units differ by 1e12 */
        *min_pivot = fmin(*min_pivot, d / kf->p[j][j]);
        if (!(d > 0.0)) {
            print_message("not positive definite at pivot %d: %.3g (diagonal %.3g)\n", j, d, kf->p[j][j]);
            return 0;
        }
        a[j][j] = sqrt(d);
        for (i = j + 1; i < RINS_KF_STATES; ++i) {
            double v = a[i][j];
            for (k = 0; k < j; ++k) {
                v -= a[i][k] * a[j][k];
            }
            a[i][j] = v / a[j][j];
        }
    }
    return 1;
}

static void test_covariance_stays_symmetric_positive_definite_for_24_hours(void **state)
{
    /* The filter as the INS runs it, with the table turning at 6 deg/s, the
     * paper's sensors, zero-velocity and zero-displacement updates every
     * second, for 24 h (IMU steps at 10 Hz: only the covariance is run). */
    const double lat = 30.0 * TEST_DEG;
    const double step = 0.1;
    const double arw = 4.85e-10, vrw = 1e-6;
    static rins_kf_t kf;
    rins_kf_model_t model;
    rins_kf_prior_t prior;
    rins_earth_t earth;
    base_t b;
    const double x_axis[3] = {1.0, 0.0, 0.0};
    uint64_t k;
    double worst = (double)INFINITY;
    int hours = 0;
    (void)state;
    b.lat = lat;
    b.gravity = 9.7932;
    b.c_b_n = rotation(x_axis, 5.0 * TEST_DEG);
    b.rate = 6.0 * TEST_DEG;
    b.step = step;
    model_and_prior(&model, &prior, arw, vrw, 4.85e-8, 2e-5, 1e-3);
    prior.attitude_sigma_rad[2] = 0.03;
    model.gyro_bias_walk_density_s = diag3(1e-22, 1e-22, 1e-22);
    model.accel_bias_walk_density_s = diag3(1e-16, 1e-16, 1e-16);
    {
        const m3_t c0 = c_s_n_at(&b, 0.0);
        rins_mat3_t cm;
        int i;
        for (i = 0; i < 3; ++i) {
            prior.velocity_sigma_mps[i] = 1e-3;
            prior.position_sigma_m[i] = 1.0;
        }
        memcpy(cm.m, c0.m, sizeof cm.m);
        rins_kf_init(&kf, &model, &prior, &cm);
    }
    rins_earth_update(&earth, lat, 0.0, rins_vec3(0.0, 0.0, 0.0));
    for (k = 1; k <= 864000u; ++k) {
        const m3_t c = c_s_n_at(&b, step * (double)k);
        double f_s[3], om[3];
        rins_mat3_t cm;
        memcpy(cm.m, c.m, sizeof cm.m);
        sensed(&b, step * ((double)k - 0.5), om, f_s);
        (void)rins_kf_accumulate(&kf, &cm, rins_vec3(f_s[0] * step, f_s[1] * step, f_s[2] * step), step);
        if (k % 10u == 0u) {
            int i;
            rins_kf_predict(&kf, &earth);
            for (i = 0; i < 3; ++i) {
                assert_int_equal(rins_kf_update(&kf, RINS_KF_VELOCITY + i, 0.0, 1e-12), 0);
                assert_int_equal(rins_kf_update(&kf, RINS_KF_POSITION + i, 0.0, 1.0), 0);
            }
            rins_kf_reset_errors(&kf, &cm);
        }
        if (k % 36000u == 0u) {
            double pivot;
            int i, j;
            for (i = 0; i < RINS_KF_STATES; ++i) {
                for (j = 0; j < RINS_KF_STATES; ++j) {
                    assert_true(kf.p[i][j] == kf.p[j][i]);
                }
            }
            assert_true(positive_definite(&kf, &pivot));
            worst = fmin(worst, pivot);
            ++hours;
        }
    }
    print_message("24 h of covariance: symmetric and positive definite at every hour, smallest relative pivot %.3g; "
                  "heading sigma %.3g arcsec\n",
                  worst, rins_kf_sigma(&kf, RINS_KF_ATTITUDE + 2) / ARCSEC);
    assert_int_equal(hours, 24);
}

/* ------------------------------------------------------- the state machine */

static void ins_config(rins_ins_config_t *cfg)
{
    rins_ins_config_default(cfg);
    cfg->startup = RINS_STARTUP_SELF_ALIGN;
    cfg->nav.roll_rad = 0.0;
    cfg->nav.yaw_rad = 0.0;
    cfg->alignment.coarse_time_s = 20.0;
    cfg->alignment.fine_time_s = 30.0;
    cfg->alignment.fine_min_time_s = 10.0;
}

/* Orthogonal default triad (forward, up, left) of a base with this file's kinematics. */
static void sample_of(const base_t *b, uint64_t k, const rins_nav_config_t *cfg, rins_imu_sample_t *s)
{
    rins_vec3_t dtheta, dv;
    increments(b, k, &dtheta, &dv);
    s->gyro_counts[0] = floor(dtheta.y / cfg->gyro.lsb[0] + 0.5);
    s->gyro_counts[1] = floor(dtheta.z / cfg->gyro.lsb[1] + 0.5);
    s->gyro_counts[2] = floor(-dtheta.x / cfg->gyro.lsb[2] + 0.5);
    s->accel_counts[0] = floor(dv.y / cfg->accel.lsb[0] + 0.5);
    s->accel_counts[1] = floor(dv.z / cfg->accel.lsb[1] + 0.5);
    s->accel_counts[2] = floor(-dv.x / cfg->accel.lsb[2] + 0.5);
    s->encoder_angle_rad = fmod(b->rate * b->step * (double)(k + 1u), 2.0 * TEST_PI);
}

static base_t level_base(void)
{
    base_t b;
    const double z_axis[3] = {0.0, 0.0, 1.0};
    b.lat = 30.0 * TEST_DEG;
    b.gravity = rins_earth_normal_gravity(b.lat, 0.0);
    b.c_b_n = rotation(z_axis, -70.0 * TEST_DEG); /* heading 70 deg */
    b.rate = 6.0 * TEST_DEG;
    b.step = 0.01;
    return b;
}

static void run_ins(rins_ins_t *ins, const rins_ins_config_t *cfg, const base_t *b, uint64_t from, uint64_t to)
{
    uint64_t k;
    for (k = from; k < to; ++k) {
        rins_imu_sample_t s;
        sample_of(b, k, &cfg->nav, &s);
        assert_int_equal(rins_ins_step(ins, &s), RINS_OK);
    }
}

static void test_phases_follow_the_plan(void **state)
{
    static rins_ins_t ins;
    rins_ins_config_t cfg;
    rins_ins_status_t st;
    const base_t b = level_base();
    (void)state;
    ins_config(&cfg);
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_OK);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_COARSE);
    assert_true(isnan(st.heading_sigma_rad) && isnan(st.time_to_nav_s));
    run_ins(&ins, &cfg, &b, 0u, 1999u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_COARSE);
    run_ins(&ins, &cfg, &b, 1999u, 2000u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_FINE);
    assert_true(st.flags & RINS_ALIGN_FLAG_FILTER_RUNNING);
    assert_near(st.heading_sigma_rad, cfg.alignment.initial_heading_sigma_rad, 1e-15);
    run_ins(&ins, &cfg, &b, 2000u, 4999u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_FINE);
    assert_near(st.phase_time_s, 29.99, 1e-9);
    run_ins(&ins, &cfg, &b, 4999u, 5000u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_NAV);
    assert_near(st.time_to_nav_s, 50.0, 1e-9);
    assert_false(st.flags & RINS_ALIGN_FLAG_FILTER_RUNNING); /* free inertial */
    assert_int_equal((int)st.filter_updates, 30 * 3);
    run_ins(&ins, &cfg, &b, 5000u, 5500u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal((int)st.filter_updates, 30 * 3); /* the filter stopped */
    {
        /* the attitude found, against this file's truth */
        rins_solution_t sol;
        rins_quat_t q;
        const m3_t truth = c_s_n_at(&b, 55.0);
        rins_ins_get_solution(&ins, &sol);
        q = rins_quat(sol.q_s_n[0], sol.q_s_n[1], sol.q_s_n[2], sol.q_s_n[3]);
        print_message("after 20 s coarse + 30 s fine (perfect sensors): attitude error %.3g arcsec, heading sigma %.3g arcsec\n",
                      angle_between(&q, &truth) / ARCSEC, st.heading_sigma_rad / ARCSEC);
        assert_at_most(angle_between(&q, &truth), 3.0 * st.heading_sigma_rad);
    }
}

static void test_thresholds_end_fine_early_and_damped_mode_keeps_the_filter(void **state)
{
    static rins_ins_t ins;
    rins_ins_config_t cfg;
    rins_ins_status_t st;
    const base_t b = level_base();
    (void)state;
    ins_config(&cfg);
    cfg.alignment.heading_sigma_threshold_rad = 0.4; /* met at once */
    cfg.alignment.after = RINS_AFTER_ALIGN_DAMPED;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_OK);
    run_ins(&ins, &cfg, &b, 0u, 3000u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_NAV);
    assert_near(st.time_to_nav_s, 30.0, 1e-9); /* coarse 20 s + fine_min 10 s */
    assert_true(st.flags & RINS_ALIGN_FLAG_THRESHOLDS_MET);
    assert_true(st.flags & RINS_ALIGN_FLAG_FILTER_RUNNING);
    run_ins(&ins, &cfg, &b, 3000u, 4000u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal((int)st.filter_updates, 20 * 3); /* still updating in NAV */

    ins_config(&cfg);
    cfg.alignment.heading_sigma_threshold_rad = 1e-12; /* never met */
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_OK);
    run_ins(&ins, &cfg, &b, 0u, 5000u);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_NAV);
    assert_true(st.flags & RINS_ALIGN_FLAG_FINE_TIMEOUT);
    assert_false(st.flags & RINS_ALIGN_FLAG_THRESHOLDS_MET);
}

static void test_given_attitude_is_the_navigation_core(void **state)
{
    static rins_ins_t ins;
    static rins_nav_t nav;
    rins_ins_config_t cfg;
    rins_solution_t a, c;
    rins_ins_status_t st;
    base_t b = level_base();
    uint64_t k;
    (void)state;
    rins_ins_config_default(&cfg);
    cfg.nav.roll_rad = 0.0;
    cfg.nav.yaw_rad = 70.0 * TEST_DEG;
    assert_int_equal(cfg.startup, RINS_STARTUP_GIVEN_ATTITUDE);
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_OK);
    assert_int_equal(rins_nav_init(&nav, &cfg.nav), RINS_OK);
    for (k = 0; k < 500u; ++k) {
        rins_imu_sample_t s;
        sample_of(&b, k, &cfg.nav, &s);
        assert_int_equal(rins_ins_step(&ins, &s), rins_nav_step(&nav, &s));
    }
    rins_ins_get_solution(&ins, &a);
    rins_nav_get_solution(&nav, &c);
    assert_memory_equal(&a, &c, sizeof a);
    rins_ins_get_status(&ins, &st);
    assert_int_equal(st.phase, RINS_PHASE_NAV);
    assert_near(st.time_to_nav_s, 0.0, 0.0);
    assert_true(isnan(st.heading_sigma_rad));
}

static void test_configuration_errors_name_the_field(void **state)
{
    static rins_ins_t ins;
    rins_ins_config_t cfg;
    (void)state;
    ins_config(&cfg);
    cfg.startup = (rins_startup_mode_t)7;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_STARTUP_MODE);
    ins_config(&cfg);
    cfg.alignment.coarse_time_s = 5.0;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_COARSE_TIME);
    assert_string_equal(rins_status_field(RINS_ERR_ALIGN_COARSE_TIME), "alignment.coarse_time_s");
    ins_config(&cfg);
    cfg.alignment.fine_min_time_s = 31.0;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_FINE_MIN_TIME);
    ins_config(&cfg);
    cfg.alignment.filter_period_s = 0.015; /* not a whole number of 10 ms steps */
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_FILTER_PERIOD);
    ins_config(&cfg);
    cfg.alignment.measurement_period_s = 1.5;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_MEASUREMENT_PERIOD);
    ins_config(&cfg);
    cfg.alignment.measurements = 0u;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_MEASUREMENTS);
    ins_config(&cfg);
    cfg.alignment.gyro.random_walk[1] = 0.0;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_GYRO_NOISE);
    assert_int_equal(rins_ins_config_error_index(&ins), 1);
    ins_config(&cfg);
    cfg.alignment.accel.bias_sigma[2] = (double)NAN;
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_ALIGN_ACCEL_BIAS_SIGMA);
    assert_int_equal(rins_ins_config_error_index(&ins), 2);
    ins_config(&cfg);
    cfg.nav.latitude_rad = 2.0; /* the navigation fields come first */
    assert_int_equal(rins_ins_init(&ins, &cfg), RINS_ERR_LATITUDE);
    {
        rins_imu_sample_t s;
        memset(&s, 0, sizeof s);
        assert_int_equal(rins_ins_step(&ins, &s), RINS_ERR_NOT_INITIALISED);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vector_pairs_recover_a_known_rotation),
        cmocka_unit_test(test_apparent_gravity_closed_form_equals_integration),
        cmocka_unit_test(test_coarse_alignment_from_any_heading_with_the_table_turning),
        cmocka_unit_test(test_covariance_equals_the_analytic_random_walks),
        cmocka_unit_test(test_covariance_follows_a_bias_turning_with_the_table),
        cmocka_unit_test(test_update_is_the_textbook_kalman_update),
        cmocka_unit_test(test_covariance_stays_symmetric_positive_definite_for_24_hours),
        cmocka_unit_test(test_phases_follow_the_plan),
        cmocka_unit_test(test_thresholds_end_fine_early_and_damped_mode_keeps_the_filter),
        cmocka_unit_test(test_given_attitude_is_the_navigation_core),
        cmocka_unit_test(test_configuration_errors_name_the_field),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
