/*
 * test_nav.c — the navigation core against analytic truth.
 *
 * The sensor increments are generated here from closed-form integrals of the
 * true angular rate and specific force (earth rate, normal gravity, a
 * turntable turning at a constant rate), with this file's own geometry code;
 * nothing of the core is used to make them.
 *
 *   stationary, 24 h at 100 Hz, perfect sensors: |dP| < 1 m, |dV| < 1 mm/s
 *   turntable at 6 deg/s for 1 h:                |dP| < 1.5 mm (analytic bound of the residual)
 *   accelerometer bias: Schuler period 84.4 min and amplitude bias/omega_s, 2 %
 *   classic coning: attitude drift equals the algorithm's analytic residual
 *   bad samples: NaN or infinite counts never enter the state
 */
#include "test_support.h"

#include <string.h>

#include "rins/rins_nav.h"
#include "rins/rins_sil.h"

/* ------------------------------------------------- independent truth model */

#define OMEGA_IE 7.292115e-5
#define WGS84_A 6378137.0
#define WGS84_F (1.0 / 298.257223563)

typedef struct {
    double m[3][3];
} m3_t;

static double somigliana(double lat)
{
    /* gamma = (a gamma_e cos^2 L + b gamma_p sin^2 L) / sqrt(a^2 cos^2 L + b^2 sin^2 L),
     * the textbook form (not the k-form the core uses). */
    const double a = WGS84_A;
    const double b = WGS84_A * (1.0 - WGS84_F);
    const double ge = 9.7803253359;
    const double gp = 9.8321849378;
    const double c2 = cos(lat) * cos(lat);
    const double s2 = sin(lat) * sin(lat);
    return (a * ge * c2 + b * gp * s2) / sqrt(a * a * c2 + b * b * s2);
}

/* C_b_n with b = RFU, n = ENU, from aerospace roll/pitch/yaw: the columns are
 * the body's right, forward and up axes written in ENU, from the standard NED
 * direction cosine matrix (Titterton & Weston, Eq. 3.47). */
static m3_t truth_c_b_n(double roll, double pitch, double yaw)
{
    const double cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch);
    const double cy = cos(yaw), sy = sin(yaw);
    /* NED components of the body forward (x), right (y), down (z) axes */
    const double fwd[3] = {cp * cy, cp * sy, -sp};
    const double right[3] = {-cr * sy + sr * sp * cy, cr * cy + sr * sp * sy, sr * cp};
    const double down[3] = {sr * sy + cr * sp * cy, -sr * cy + cr * sp * sy, cr * cp};
    m3_t c;
    int i;
    /* NED (n, e, d) -> ENU (e, n, -d) */
    const double *cols[3] = {right, fwd, down};
    for (i = 0; i < 3; ++i) {
        const double sgn = (i == 2) ? -1.0 : 1.0;
        c.m[0][i] = sgn * cols[i][1];
        c.m[1][i] = sgn * cols[i][0];
        c.m[2][i] = -sgn * cols[i][2];
    }
    return c;
}

static void mt_mul_v(const m3_t *c, const double v[3], double out[3])
{
    /* out = C^T v */
    int i;
    for (i = 0; i < 3; ++i) {
        out[i] = c->m[0][i] * v[0] + c->m[1][i] * v[1] + c->m[2][i] * v[2];
    }
}

/* Time integral over [t0, t0 + T] of C_b_s(theta) applied to a constant b-frame
 * vector, theta = theta0 + rate t: C_b_s = [[c, s, 0], [-s, c, 0], [0, 0, 1]]
 * (s is b turned by +theta about z).  Integral of cos/sin over the step is
 * T sinc(rate T / 2) at the mid-angle (stable for small steps). */
static void integrate_b_to_s(double theta_start, double rate, double t, const double v_b[3],
                             double out[3])
{
    const double half = 0.5 * rate * t;
    const double sinc = (fabs(half) < 1e-8) ? 1.0 - half * half / 6.0 : sin(half) / half;
    const double mid = theta_start + half;
    const double ic = t * sinc * cos(mid);
    const double is = t * sinc * sin(mid);
    out[0] = ic * v_b[0] + is * v_b[1];
    out[1] = -is * v_b[0] + ic * v_b[1];
    out[2] = t * v_b[2];
}

typedef struct {
    double lat;
    m3_t c_b_n;
    double rate;           /* turntable rate, rad/s */
    double theta0;         /* encoder angle at t = 0 */
    double step;
    double accel_bias_axis1; /* added to accelerometer axis 1's measurement, m/s^2 */
    double omega_ie_b[3];
    double f_b[3];
} stationary_truth_t;

static void truth_init(stationary_truth_t *tr, double lat, double roll, double pitch, double yaw,
                       double rate, double step)
{
    const double omega_n[3] = {0.0, OMEGA_IE * cos(lat), OMEGA_IE * sin(lat)};
    const double f_n[3] = {0.0, 0.0, somigliana(lat)}; /* specific force at rest = -g */
    tr->lat = lat;
    tr->c_b_n = truth_c_b_n(roll, pitch, yaw);
    tr->rate = rate;
    tr->theta0 = 0.0;
    tr->step = step;
    tr->accel_bias_axis1 = 0.0;
    mt_mul_v(&tr->c_b_n, omega_n, tr->omega_ie_b);
    mt_mul_v(&tr->c_b_n, f_n, tr->f_b);
}

/* Orthogonal triad of Table 1 row 7 in s = RFU: axes forward, up, left. */
static void measure_orthogonal(const double x[3], double lsb, double counts[3])
{
    counts[0] = x[1] / lsb;
    counts[1] = x[2] / lsb;
    counts[2] = -x[0] / lsb;
}

static void truth_sample(const stationary_truth_t *tr, uint64_t k, rins_imu_sample_t *sample)
{
    const double t_start = (double)k * tr->step;
    const double theta_start = tr->theta0 + tr->rate * t_start;
    double dtheta[3];
    double dv[3];
    integrate_b_to_s(theta_start, tr->rate, tr->step, tr->omega_ie_b, dtheta);
    dtheta[2] += tr->rate * tr->step;
    integrate_b_to_s(theta_start, tr->rate, tr->step, tr->f_b, dv);
    measure_orthogonal(dtheta, 1e-10, sample->gyro_counts);
    measure_orthogonal(dv, 1e-9, sample->accel_counts);
    sample->accel_counts[0] += tr->accel_bias_axis1 * tr->step / 1e-9;
    sample->encoder_angle_rad = fmod(tr->theta0 + tr->rate * (t_start + tr->step), 2.0 * TEST_PI);
}

static void nav_config(rins_nav_config_t *cfg, double lat, double roll, double pitch, double yaw)
{
    rins_nav_config_default(cfg);
    cfg->latitude_rad = lat;
    cfg->longitude_rad = 110.0 * TEST_DEG;
    cfg->roll_rad = roll;
    cfg->pitch_rad = pitch;
    cfg->yaw_rad = yaw;
}

typedef struct {
    double max_position_m;
    double max_speed_mps;
    double final_north_m;
    double final_east_m;
} errors_t;

static void position_error(const rins_solution_t *s, double lat0, double lon0, double *north, double *east)
{
    const double r = 6371000.0; /* metres per radian, enough for an error bound */
    *north = (s->latitude_rad - lat0) * r;
    *east = (s->longitude_rad - lon0) * r * cos(lat0);
}

/* Runs n steps in chunks through the batch entry and tracks the errors at 1 Hz. */
static errors_t run_stationary(const stationary_truth_t *tr, rins_nav_t *nav, uint64_t n_steps)
{
    enum { CHUNK = 10000 };
    static double gyro[3 * CHUNK];
    static double accel[3 * CHUNK];
    static double encoder[CHUNK];
    static rins_solution_t out[CHUNK];
    errors_t e = {0.0, 0.0, 0.0, 0.0};
    uint64_t k = 0;
    const size_t every = (size_t)(1.0 / tr->step + 0.5);
    while (k < n_steps) {
        const size_t n = (n_steps - k < CHUNK) ? (size_t)(n_steps - k) : CHUNK;
        size_t i;
        rins_sil_tally_t tally;
        for (i = 0; i < n; ++i) {
            rins_imu_sample_t s;
            truth_sample(tr, k + i, &s);
            memcpy(&gyro[3 * i], s.gyro_counts, sizeof s.gyro_counts);
            memcpy(&accel[3 * i], s.accel_counts, sizeof s.accel_counts);
            encoder[i] = s.encoder_angle_rad;
        }
        assert_int_equal(rins_sil_run(nav, gyro, accel, encoder, n, every, out, CHUNK, &tally), RINS_OK);
        for (i = 0; i < tally.outputs; ++i) {
            double north;
            double east;
            const double *v = out[i].velocity_enu_mps;
            position_error(&out[i], tr->lat, 110.0 * TEST_DEG, &north, &east);
            e.max_position_m = fmax(e.max_position_m, sqrt(north * north + east * east));
            e.max_speed_mps = fmax(e.max_speed_mps, sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
            e.final_north_m = north;
            e.final_east_m = east;
        }
        k += n;
    }
    return e;
}

static double quat_angle_to_dcm(const double q[4], const m3_t *c_truth)
{
    /* Angle of C(q)^T C_truth, from its trace. */
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double c[3][3] = {
        {w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)},
        {2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)},
        {2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z}};
    double trace = 0.0;
    int i;
    int j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            trace += c[j][i] * c_truth->m[j][i];
        }
    }
    return acos(fmin(1.0, 0.5 * (trace - 1.0)));
}

/* ------------------------------------------------------------------ tests */

static void test_stationary_24h_perfect_sensors(void **state)
{
    const double lat = 30.0 * TEST_DEG;
    stationary_truth_t tr;
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    rins_solution_t sol;
    errors_t e;
    (void)state;
    truth_init(&tr, lat, 5.0 * TEST_DEG, 0.0, 5.0 * TEST_DEG, 0.0, 0.01);
    nav_config(&cfg, lat, 5.0 * TEST_DEG, 0.0, 5.0 * TEST_DEG);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    e = run_stationary(&tr, &nav, 8640000u);
    print_message("stationary 24 h: max position error %.3e m, max speed %.3e m/s\n", e.max_position_m,
                  e.max_speed_mps);
    assert_at_most(e.max_position_m, 1.0);
    assert_at_most(e.max_speed_mps, 1e-3);
    rins_nav_get_solution(&nav, &sol);
    assert_near(sol.time_s, 86400.0, 1e-6);
    assert_at_most(quat_angle_to_dcm(sol.q_b_n, &tr.c_b_n), 1e-6);
    assert_near(sol.roll_rad, 5.0 * TEST_DEG, 1e-6);
    assert_near(sol.yaw_rad, 5.0 * TEST_DEG, 1e-6);
}

static void test_rotating_6_deg_per_s_1h(void **state)
{
    const double lat = 30.0 * TEST_DEG;
    const double rate = 6.0 * TEST_DEG;
    stationary_truth_t tr;
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    rins_solution_t sol;
    errors_t e;
    m3_t c_s_n;
    double theta;
    int i;
    int j;
    (void)state;
    truth_init(&tr, lat, 5.0 * TEST_DEG, 0.0, 5.0 * TEST_DEG, rate, 0.01);
    nav_config(&cfg, lat, 5.0 * TEST_DEG, 0.0, 5.0 * TEST_DEG);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    e = run_stationary(&tr, &nav, 360000u);
    /* The bound is an analytic estimate of what the algorithm leaves, not the
     * measured value.  With the second-order rotation term dtheta x (dtheta
     * x dv) / 6 the velocity increment is exact to O(theta^3) for this
     * motion (theta = rate T per step, h = g sin(roll) the specific force
     * across the table axis, omega_s the Schuler rate):
     *   - start-up: the core seeds the "previous" increments of the first
     *     step for a table at rest, so that step's sculling misses
     *     theta x dv / 12 (a velocity step dv0 = theta h T / 12) and its
     *     coning misses theta x omega_ie T / 12 (a tilt psi0 <= theta
     *     omega_ie T / 12); their Schuler responses are at most dv0 / omega_s
     *     and 2 R psi0;
     *   - steady: the sculling's theta^2/24 (theta x dv) excess, a constant
     *     acceleration theta^3 h / 24 in n, at most twice that / omega_s^2.
     * Together 1.5 mm here (0.6 + 0.8 + 0.05); without the second-order
     * term the residual was a constant theta^2 h / 6 = 0.016 mGal, 0.2 m. */
    {
        const double g = somigliana(lat);
        const double omega_s2 = g / WGS84_A;
        const double step_angle = rate * 0.01;
        const double h = g * sin(5.0 * TEST_DEG);
        const double dv0 = step_angle * h * 0.01 / 12.0;
        const double psi0 = step_angle * OMEGA_IE * 0.01 / 12.0;
        const double bound = dv0 / sqrt(omega_s2) + 2.0 * WGS84_A * psi0 +
                             2.0 * step_angle * step_angle * step_angle * h / 24.0 / omega_s2;
        print_message("rotating 1 h: max position error %.3e m (analytic bound %.3e m), max speed %.3e m/s\n",
                      e.max_position_m, bound, e.max_speed_mps);
        assert_at_most(e.max_position_m, bound);
    }
    rins_nav_get_solution(&nav, &sol);
    /* Vehicle attitude through the encoder (modulation compensation) is the
     * truth; the IMU attitude is the truth turned by the encoder angle. */
    assert_at_most(quat_angle_to_dcm(sol.q_b_n, &tr.c_b_n), 1e-6);
    theta = rate * 3600.0;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            /* C_s_n = C_b_n C_s_b, C_s_b = [[c, -s, 0], [s, c, 0], [0, 0, 1]] */
            const double csb[3][3] = {{cos(theta), -sin(theta), 0.0}, {sin(theta), cos(theta), 0.0}, {0.0, 0.0, 1.0}};
            c_s_n.m[i][j] = tr.c_b_n.m[i][0] * csb[0][j] + tr.c_b_n.m[i][1] * csb[1][j] + tr.c_b_n.m[i][2] * csb[2][j];
        }
    }
    assert_at_most(quat_angle_to_dcm(sol.q_s_n, &c_s_n), 1e-6);
    assert_near(sol.encoder_angle_rad, fmod(theta, 2.0 * TEST_PI), 1e-9);
}

static void test_schuler_oscillation_from_accelerometer_bias(void **state)
{
    /* At the equator there is no Foucault term (omega_ie has no vertical
     * component), so the north channel with a north bias b is the textbook
     * undamped oscillator: dV_N = (b / omega_s) sin(omega_s t),
     * omega_s = sqrt(g / R_M).  The vehicle faces north, level, at rest. */
    const double bias = 1e-4; /* 10 mGal on accelerometer axis 1 = forward = north */
    const double g = somigliana(0.0);
    const double r_m = WGS84_A * (1.0 - WGS84_F * (2.0 - WGS84_F));
    const double omega_s = sqrt(g / r_m);
    const double expected_period_s = 2.0 * TEST_PI / omega_s;
    stationary_truth_t tr;
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    double prev_v = 0.0;
    double max_v = 0.0;
    double crossings[2] = {0.0, 0.0};
    int n_cross = 0;
    uint64_t k;
    (void)state;
    truth_init(&tr, 0.0, 0.0, 0.0, 0.0, 0.0, 0.01);
    tr.accel_bias_axis1 = bias;
    nav_config(&cfg, 0.0, 0.0, 0.0, 0.0);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    for (k = 0; k < 580000u && n_cross < 2; ++k) {
        rins_imu_sample_t s;
        truth_sample(&tr, k, &s);
        rins_nav_step(&nav, &s);
        if (k % 10u == 9u) {
            const double v = nav.velocity_n.y;
            max_v = fmax(max_v, fabs(v));
            if (k > 1000u && ((prev_v > 0.0 && v <= 0.0) || (prev_v < 0.0 && v >= 0.0))) {
                /* linear interpolation of the zero crossing */
                const double t = (double)(k + 1u) * 0.01 - 0.1 * v / (v - prev_v);
                crossings[n_cross++] = t;
            }
            prev_v = v;
        }
    }
    assert_int_equal(n_cross, 2);
    {
        const double period = crossings[1]; /* zeros at T/2 and T */
        print_message("Schuler: period %.2f min (analytic %.2f), amplitude %.5f m/s (analytic %.5f)\n",
                      period / 60.0, expected_period_s / 60.0, max_v, bias / omega_s);
        assert_near(period / 60.0, 84.4, 0.02 * 84.4);
        assert_near(period, expected_period_s, 0.02 * expected_period_s);
        assert_near(crossings[0], 0.5 * expected_period_s, 0.02 * 0.5 * expected_period_s);
        assert_near(max_v, bias / omega_s, 0.02 * bias / omega_s);
    }
}

static void test_coning_drift_matches_algorithm_residual(void **state)
{
    /* Classic coning: attitude q(t) = [cos(a/2), sin(a/2) cos(W t), sin(a/2) sin(W t), 0],
     * body rate omega = (-W sin a sin W t, W sin a cos W t, -W (1 - cos a)).
     * The one-plus-previous-sample algorithm leaves, per step of lambda = W T,
     * the residual r = sin^2 a [(lambda - sin lambda)/2 - (2 sin lambda - sin 2 lambda)/12]
     * about the cone axis (exact coning term minus the algorithm's estimate);
     * the uncompensated residual would be sin^2 a (lambda - sin lambda)/2. */
    const double a = 1.0 * TEST_DEG;
    const double w = 2.0 * TEST_PI * 5.0; /* 5 Hz cone */
    const double t = 0.01;
    const double lambda = w * t;
    const double r = sin(a) * sin(a) * ((lambda - sin(lambda)) / 2.0 - (2.0 * sin(lambda) - sin(2.0 * lambda)) / 12.0);
    const double r_uncompensated = sin(a) * sin(a) * (lambda - sin(lambda)) / 2.0;
    const int n = 10000; /* 100 s */
    rins_quat_t q = rins_quat(cos(0.5 * a), sin(0.5 * a), 0.0, 0.0);
    rins_vec3_t prev;
    rins_vec3_t err;
    rins_quat_t q_true;
    int k;
    (void)state;
    /* the "previous" increment of the first step, from the same formulas */
    prev = rins_vec3(sin(a) * (cos(0.0) - cos(-lambda)), sin(a) * (sin(0.0) - sin(-lambda)), -w * (1.0 - cos(a)) * t);
    for (k = 1; k <= n; ++k) {
        const double t0 = (double)(k - 1) * t;
        const double t1 = (double)k * t;
        const rins_vec3_t dtheta = rins_vec3(sin(a) * (cos(w * t1) - cos(w * t0)), sin(a) * (sin(w * t1) - sin(w * t0)),
                                             -w * (1.0 - cos(a)) * t);
        q = rins_nav_attitude_update(q, prev, dtheta, rins_vec3(0.0, 0.0, 0.0));
        prev = dtheta;
    }
    q_true = rins_quat(cos(0.5 * a), sin(0.5 * a) * cos(w * n * t), sin(0.5 * a) * sin(w * n * t), 0.0);
    /* error rotation in the reference frame: q_alg (x) conj(q_true) */
    err = rins_rotation_vector_from_quat(rins_quat_mul(q, rins_quat_conjugate(q_true)));
    print_message("coning: drift %.4e rad over %d steps; theory %.4e; uncompensated %.4e\n", err.z, n, -r * n,
                  -r_uncompensated * n);
    assert_near(err.z, -r * n, 0.05 * r * n);
    assert_at_most(fabs(err.z), 1.05 * r * n);
    assert_at_most(fabs(err.x) + fabs(err.y), 0.05 * r * n + 1e-12);
}

static void test_bad_samples_never_enter_the_state(void **state)
{
    const double lat = 30.0 * TEST_DEG;
    stationary_truth_t tr;
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    static rins_nav_t reference;
    rins_solution_t sol;
    rins_solution_t ref;
    uint64_t k;
    (void)state;
    truth_init(&tr, lat, 5.0 * TEST_DEG, 0.0, 5.0 * TEST_DEG, 0.0, 0.01);
    nav_config(&cfg, lat, 5.0 * TEST_DEG, 0.0, 5.0 * TEST_DEG);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    assert_int_equal(rins_nav_init(&reference, &cfg), RINS_OK);
    for (k = 0; k < 60000u; ++k) {
        rins_imu_sample_t s;
        int rc;
        truth_sample(&tr, k, &s);
        rins_nav_step(&reference, &s);
        if (k % 1000u == 500u) {
            s.gyro_counts[k % 3u] = (k % 2000u == 500u) ? (double)NAN : (double)INFINITY;
        } else if (k % 1000u == 700u) {
            s.accel_counts[1] = 1e12; /* cannot come from an int32 word */
        }
        rc = rins_nav_step(&nav, &s);
        if (k % 1000u == 500u) {
            assert_int_equal(rc, RINS_ERR_SAMPLE_NOT_FINITE);
        } else if (k % 1000u == 700u) {
            assert_int_equal(rc, RINS_ERR_SAMPLE_OUT_OF_RANGE);
        } else {
            assert_int_equal(rc, RINS_OK);
        }
    }
    rins_nav_get_solution(&nav, &sol);
    rins_nav_get_solution(&reference, &ref);
    assert_int_equal(sol.samples_rejected, 120u);
    assert_true(isfinite(sol.latitude_rad) && isfinite(sol.velocity_enu_mps[0]) && isfinite(sol.q_s_n[0]));
    /* At rest, holding the previous increment is almost the truth. */
    assert_near(sol.latitude_rad, ref.latitude_rad, 1e-9);
    assert_near(sol.velocity_enu_mps[1], ref.velocity_enu_mps[1], 1e-6);
    {
        rins_imu_sample_t s;
        truth_sample(&tr, k, &s);
        s.encoder_angle_rad = (double)NAN;
        assert_int_equal(rins_nav_step(&nav, &s), RINS_ERR_ENCODER_NOT_FINITE);
        rins_nav_get_solution(&nav, &sol);
        assert_true((sol.health & RINS_HEALTH_ENCODER_INVALID) != 0u);
        assert_int_equal(sol.encoder_rejected, 1u);
    }
}

static void test_encoder_delay_is_brought_to_the_sample_time(void **state)
{
    /* An encoder latched 4 ms before the IMU sample time, turning 6 deg/s: the
     * core must report the angle at the sample time. */
    const double rate = 6.0 * TEST_DEG;
    const double step = 0.01;
    const double delay = 0.004;
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    rins_solution_t sol;
    uint64_t k;
    stationary_truth_t tr;
    (void)state;
    truth_init(&tr, 30.0 * TEST_DEG, 0.0, 0.0, 0.0, rate, step);
    nav_config(&cfg, 30.0 * TEST_DEG, 0.0, 0.0, 0.0);
    cfg.encoder_delay_s = delay;
    cfg.encoder_angle_rad = -rate * delay;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    for (k = 0; k < 1000u; ++k) {
        rins_imu_sample_t s;
        truth_sample(&tr, k, &s);
        s.encoder_angle_rad = rate * ((double)(k + 1u) * step - delay);
        rins_nav_step(&nav, &s);
    }
    rins_nav_get_solution(&nav, &sol);
    assert_near(sol.encoder_angle_rad, rate * 1000.0 * step, 1e-12);
    cfg.encoder_delay_s = step; /* must be strictly inside (-step, step) */
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_ERR_ENCODER_DELAY);
}

static void test_encoder_beyond_a_turn_is_rejected_promptly(void **state)
{
    /* 1e17 rad is no encoder reading; wrapping it by turns would take 1.6e16
     * rounds: it must be rejected at once (extrapolated, flagged, counted),
     * and so must +-inf; the next good reading is used again. */
    const double rate = 6.0 * TEST_DEG;
    stationary_truth_t tr;
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    rins_solution_t sol;
    static const double bad[4] = {1e17, -1e300, (double)INFINITY, -(double)INFINITY};
    static const int expected[4] = {RINS_ERR_ENCODER_OUT_OF_RANGE, RINS_ERR_ENCODER_OUT_OF_RANGE,
                                    RINS_ERR_ENCODER_NOT_FINITE, RINS_ERR_ENCODER_NOT_FINITE};
    uint64_t k;
    int i;
    (void)state;
    truth_init(&tr, 30.0 * TEST_DEG, 0.0, 0.0, 0.0, rate, 0.01);
    nav_config(&cfg, 30.0 * TEST_DEG, 0.0, 0.0, 0.0);
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    for (k = 0; k < 100u; ++k) {
        rins_imu_sample_t s;
        truth_sample(&tr, k, &s);
        assert_int_equal(rins_nav_step(&nav, &s), RINS_OK);
    }
    for (i = 0; i < 4; ++i, ++k) {
        rins_imu_sample_t s;
        truth_sample(&tr, k, &s);
        s.encoder_angle_rad = bad[i];
        assert_int_equal(rins_nav_step(&nav, &s), expected[i]);
        rins_nav_get_solution(&nav, &sol);
        assert_true((sol.health & RINS_HEALTH_ENCODER_INVALID) != 0u);
        assert_int_equal(sol.encoder_rejected, (uint64_t)i + 1u);
        /* extrapolated at the table's rate: the true angle */
        assert_near(sol.encoder_angle_rad, rate * (double)(k + 1u) * 0.01, 1e-9);
    }
    {
        rins_imu_sample_t s;
        truth_sample(&tr, k, &s);
        assert_int_equal(rins_nav_step(&nav, &s), RINS_OK);
        rins_nav_get_solution(&nav, &sol);
        assert_true((sol.health & RINS_HEALTH_ENCODER_INVALID) == 0u);
        assert_near(sol.encoder_angle_rad, s.encoder_angle_rad, 1e-12);
    }
}

static void test_eastward_run_crosses_the_date_line(void **state)
{
    /* Level, facing north, 1000 m/s due east along the equator (a great
     * circle, so latitude stays 0): with the n-frame turning at
     * omega_in = (0, omega_ie + v / a, 0) and constant specific force
     * f = (0, 0, gamma_0 - v (2 omega_ie + v / a)) (Coriolis and centripetal
     * terms of v' = f + g - (2 omega_ie + omega_en) x v = 0), the increments
     * are constant.  The longitude, from 179.9 deg, grows by v t / a and must
     * stay in (-pi, pi] in the state every step, crossing 180 deg. */
    const double v = 1000.0;
    const double step = 0.01;
    const double w = OMEGA_IE + v / WGS84_A;
    const double f_up = somigliana(0.0) - v * (2.0 * OMEGA_IE + v / WGS84_A);
    const double lon0 = 179.9 * TEST_DEG;
    const uint64_t n = 2000u; /* 20 s: 0.18 deg of longitude */
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    rins_solution_t sol;
    rins_imu_sample_t s;
    double expected;
    uint64_t k;
    int crossed = 0;
    (void)state;
    nav_config(&cfg, 0.0, 0.0, 0.0, 0.0);
    cfg.longitude_rad = lon0;
    cfg.velocity_enu_mps[0] = v;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_OK);
    {
        const double omega_b[3] = {0.0, w * step, 0.0}; /* RFU = ENU here */
        const double f_b[3] = {0.0, 0.0, f_up * step};
        measure_orthogonal(omega_b, 1e-10, s.gyro_counts);
        measure_orthogonal(f_b, 1e-9, s.accel_counts);
        s.encoder_angle_rad = 0.0;
    }
    for (k = 0; k < n; ++k) {
        assert_int_equal(rins_nav_step(&nav, &s), RINS_OK);
        assert_true(nav.longitude_rad > -TEST_PI && nav.longitude_rad <= TEST_PI);
        crossed |= nav.longitude_rad < 0.0;
    }
    assert_true(crossed);
    rins_nav_get_solution(&nav, &sol);
    expected = lon0 + v * (double)n * step / WGS84_A - 2.0 * TEST_PI;
    print_message("eastward: longitude %.9f deg (expected %.9f), latitude %.3e rad, east speed %.6f m/s\n",
                  sol.longitude_rad / TEST_DEG, expected / TEST_DEG, sol.latitude_rad, sol.velocity_enu_mps[0]);
    /* 1e-9 rad is 6 mm: far above round-off, far below any mechanisation fault */
    assert_near(sol.longitude_rad, expected, 1e-9);
    assert_near(nav.longitude_rad, sol.longitude_rad, 0.0);
    assert_near(sol.latitude_rad, 0.0, 1e-9);
    assert_near(sol.velocity_enu_mps[0], v, 1e-5);
}

static void test_config_errors(void **state)
{
    rins_nav_config_t cfg;
    static rins_nav_t nav;
    (void)state;
    rins_nav_config_default(&cfg);
    cfg.latitude_rad = 1.6;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_ERR_LATITUDE);
    assert_string_equal(rins_status_field(RINS_ERR_LATITUDE), "latitude_rad");
    rins_nav_config_default(&cfg);
    cfg.step_s = 0.0;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_ERR_STEP);
    rins_nav_config_default(&cfg);
    cfg.velocity_enu_mps[2] = (double)NAN;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_ERR_VELOCITY);
    assert_int_equal(nav.config_error_index, 2);
    rins_nav_config_default(&cfg);
    cfg.accel.beta_rad[0] = 100.0;
    assert_int_equal(rins_nav_init(&nav, &cfg), RINS_ERR_ACCEL_BETA);
    assert_int_equal(nav.config_error_index, 0);
    assert_int_equal(rins_nav_step(&nav, NULL), RINS_ERR_NULL_ARGUMENT);
    {
        rins_imu_sample_t s;
        memset(&s, 0, sizeof s);
        assert_int_equal(rins_nav_step(&nav, &s), RINS_ERR_NOT_INITIALISED);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_errors),
        cmocka_unit_test(test_coning_drift_matches_algorithm_residual),
        cmocka_unit_test(test_encoder_delay_is_brought_to_the_sample_time),
        cmocka_unit_test(test_bad_samples_never_enter_the_state),
        cmocka_unit_test(test_encoder_beyond_a_turn_is_rejected_promptly),
        cmocka_unit_test(test_eastward_run_crosses_the_date_line),
        cmocka_unit_test(test_schuler_oscillation_from_accelerometer_bias),
        cmocka_unit_test(test_rotating_6_deg_per_s_1h),
        cmocka_unit_test(test_stationary_24h_perfect_sensors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
