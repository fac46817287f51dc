/*
 * rins_nav.c — initialisation, the fixed step and the solution (see rins_nav.h).
 */
#include "rins/rins_nav.h"

#include <stddef.h>

#include "rins_limits.h"

/* Steps after which sin and cos of the latitude are computed afresh
 * (latitude_sincos). */
#define LATITUDE_SINCOS_ANCHOR_STEPS 256u

/* ------------------------------------------------------------ configuration */

static void triad_config_orthogonal(rins_triad_config_t *triad, double lsb)
{
    /* Table 1 row 7: alpha = (0, 90, 0) deg, beta = (0, 0, 90) deg: axes along
     * forward, up and left, the paper's orthogonal triad. */
    int i;
    int j;
    triad->alpha_rad[0] = 0.0;
    triad->alpha_rad[1] = RINS_LIMIT_HALF_PI;
    triad->alpha_rad[2] = 0.0;
    triad->beta_rad[0] = 0.0;
    triad->beta_rad[1] = 0.0;
    triad->beta_rad[2] = RINS_LIMIT_HALF_PI;
    triad->model = RINS_INSTALLATION_PHYSICAL;
    triad->form = RINS_CALIBRATION_ANGLES;
    for (i = 0; i < 3; ++i) {
        triad->lsb[i] = lsb;
        triad->scale_factor_error[i] = 0.0;
        triad->bias[i] = 0.0;
        for (j = 0; j < 3; ++j) {
            triad->misalignment_rad[i][j] = 0.0;
            triad->measurement_matrix[i][j] = 0.0;
        }
    }
}

void rins_nav_config_default(rins_nav_config_t *config)
{
    if (config == NULL) {
        return;
    }
    config->step_s = 0.01;
    triad_config_orthogonal(&config->gyro, 1.0e-10);
    triad_config_orthogonal(&config->accel, 1.0e-9);
    config->latitude_rad = 30.0 * RINS_LIMIT_DEG;
    config->longitude_rad = 110.0 * RINS_LIMIT_DEG;
    config->height_m = 0.0;
    config->velocity_enu_mps[0] = 0.0;
    config->velocity_enu_mps[1] = 0.0;
    config->velocity_enu_mps[2] = 0.0;
    config->roll_rad = 5.0 * RINS_LIMIT_DEG;
    config->pitch_rad = 0.0;
    config->yaw_rad = 5.0 * RINS_LIMIT_DEG;
    config->encoder_angle_rad = 0.0;
    config->encoder_delay_s = 0.0;
    config->vertical_mode = RINS_VERTICAL_HOLD;
}

static int in_range(double value, double lo, double hi)
{
    return value >= lo && value <= hi; /* false for NaN */
}

static int validate_config(const rins_nav_config_t *c, int *bad_index)
{
    int i;
    *bad_index = -1;
    if (!in_range(c->step_s, RINS_LIMIT_STEP_MIN_S, RINS_LIMIT_STEP_MAX_S)) {
        return RINS_ERR_STEP;
    }
    if (!in_range(c->latitude_rad, -RINS_LIMIT_LATITUDE_RAD, RINS_LIMIT_LATITUDE_RAD)) {
        return RINS_ERR_LATITUDE;
    }
    if (!in_range(c->longitude_rad, -RINS_LIMIT_LONGITUDE_RAD, RINS_LIMIT_LONGITUDE_RAD)) {
        return RINS_ERR_LONGITUDE;
    }
    if (!in_range(c->height_m, RINS_LIMIT_HEIGHT_MIN_M, RINS_LIMIT_HEIGHT_MAX_M)) {
        return RINS_ERR_HEIGHT;
    }
    for (i = 0; i < 3; ++i) {
        if (!in_range(c->velocity_enu_mps[i], -RINS_LIMIT_SPEED_M_S, RINS_LIMIT_SPEED_M_S)) {
            *bad_index = i;
            return RINS_ERR_VELOCITY;
        }
    }
    if (!in_range(c->roll_rad, -RINS_PI, RINS_PI)) {
        return RINS_ERR_ROLL;
    }
    if (!in_range(c->pitch_rad, -RINS_LIMIT_HALF_PI, RINS_LIMIT_HALF_PI)) {
        return RINS_ERR_PITCH;
    }
    if (!in_range(c->yaw_rad, -RINS_LIMIT_TWO_PI, RINS_LIMIT_TWO_PI)) {
        return RINS_ERR_YAW;
    }
    if (!in_range(c->encoder_angle_rad, -RINS_LIMIT_ENCODER_ANGLE_RAD, RINS_LIMIT_ENCODER_ANGLE_RAD)) {
        return RINS_ERR_ENCODER_ANGLE;
    }
    if (!(fabs(c->encoder_delay_s) < c->step_s)) {
        return RINS_ERR_ENCODER_DELAY;
    }
    if (c->vertical_mode != RINS_VERTICAL_HOLD && c->vertical_mode != RINS_VERTICAL_FREE) {
        return RINS_ERR_VERTICAL_MODE;
    }
    return RINS_OK;
}

static double wrap_two_pi(double angle)
{
    double w;
    if (angle >= 0.0 && angle < RINS_LIMIT_TWO_PI) {
        return angle; /* the usual case: an encoder reading */
    }
    w = rins_wrap_pi(angle);
    return (w < 0.0) ? w + RINS_LIMIT_TWO_PI : w;
}

/* C_s_b for encoder angle theta: s is b turned by +theta about the yaw axis z. */
static rins_quat_t quat_s_b(double encoder_angle_rad)
{
    double s;
    double c;
    rins_sincos(0.5 * encoder_angle_rad, &s, &c);
    return rins_quat(c, 0.0, 0.0, s);
}

int rins_nav_init(rins_nav_t *nav, const rins_nav_config_t *config)
{
    int rc;
    int index = -1;
    rins_mat3_t c_b_n;
    rins_quat_t q_b_n;
    rins_earth_t earth;
    rins_vec3_t omega_ie_s;
    rins_vec3_t f_s;

    if (nav == NULL || config == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    nav->initialised = 0;
    rc = validate_config(config, &index);
    if (rc == RINS_OK) {
        rc = rins_triad_init(&nav->gyro, &config->gyro, config->step_s, RINS_TRIAD_GYRO, &index);
    }
    if (rc == RINS_OK) {
        rc = rins_triad_init(&nav->accel, &config->accel, config->step_s, RINS_TRIAD_ACCEL, &index);
    }
    nav->config_error_index = index;
    if (rc != RINS_OK) {
        return rc;
    }

    nav->step_s = config->step_s;
    nav->encoder_delay_fraction = config->encoder_delay_s / config->step_s;
    nav->vertical_mode = config->vertical_mode;
    nav->reference_height_m = config->height_m;

    /* Initial IMU attitude from the vehicle attitude and the encoder angle:
     * C_s_n = C_b_n C_s_b (the inverse of the modulation compensation). */
    c_b_n = rins_dcm_enu_from_euler(config->roll_rad, config->pitch_rad, config->yaw_rad);
    q_b_n = rins_quat_from_dcm(&c_b_n);
    nav->q_s_n = rins_quat_normalize(rins_quat_mul(q_b_n, quat_s_b(config->encoder_angle_rad)));

    nav->velocity_n = rins_vec3(config->velocity_enu_mps[0], config->velocity_enu_mps[1],
                                config->velocity_enu_mps[2]);
    if (nav->vertical_mode == RINS_VERTICAL_HOLD) {
        nav->velocity_n.z = 0.0;
    }
    nav->velocity_n_previous = nav->velocity_n;
    nav->latitude_rad = config->latitude_rad;
    nav->longitude_rad = rins_wrap_pi(config->longitude_rad);
    nav->height_m = config->height_m;
    nav->latitude_step_previous_rad = 0.0;
    nav->height_step_previous_m = 0.0;
    nav->latitude_mid_rad = nav->latitude_rad;
    nav->sin_latitude_mid = 0.0;
    nav->cos_latitude_mid = 1.0;
    nav->latitude_mid_steps = LATITUDE_SINCOS_ANCHOR_STEPS; /* the first step computes them afresh */

    /* The "previous" increments of the first step are those of a vehicle at
     * rest in the initial attitude, the best guess without a previous sample;
     * they also serve as the hold value should the first sample be rejected. */
    rins_earth_update(&earth, nav->latitude_rad, nav->height_m, nav->velocity_n);
    omega_ie_s = rins_quat_rotate(rins_quat_conjugate(nav->q_s_n), earth.omega_in_n);
    f_s = rins_quat_rotate(rins_quat_conjugate(nav->q_s_n), rins_vec3_scale(earth.gravity_n, -1.0));
    nav->dtheta_previous_s = rins_vec3_scale(omega_ie_s, nav->step_s);
    nav->dv_previous_s = rins_vec3_scale(f_s, nav->step_s);

    nav->encoder_angle_rad = config->encoder_angle_rad;
    nav->encoder_raw_previous_rad = config->encoder_angle_rad;
    nav->encoder_rate_step_rad = 0.0;

    nav->health = (nav->vertical_mode == RINS_VERTICAL_FREE) ? RINS_HEALTH_VERTICAL_FREE : 0u;
    nav->steps = 0u;
    nav->samples_rejected = 0u;
    nav->encoder_rejected = 0u;
    nav->states_rejected = 0u;
    nav->initialised = 1;
    return RINS_OK;
}

/* ----------------------------------------------------------- mechanisation */

/* sin and cos of the mid-interval latitude.  It moves by d ~ 1e-7 rad a
 * step, so they are carried by the angle-sum formulas with sin d and cos d
 * as series (exact to 1e-21 for |d| <= 1e-3), which costs a tenth of a
 * rins_sincos; the rounding this accumulates (a few ulp a step) is cleared
 * by computing them afresh every LATITUDE_SINCOS_ANCHOR_STEPS steps and
 * whenever the latitude jumps by more than 1e-3 rad. */
static void latitude_sincos(rins_nav_t *nav, double latitude_mid_rad, double *s, double *c)
{
    const double d = latitude_mid_rad - nav->latitude_mid_rad;
    if (nav->latitude_mid_steps >= LATITUDE_SINCOS_ANCHOR_STEPS || !(fabs(d) <= 1.0e-3)) {
        rins_sincos(latitude_mid_rad, s, c);
        nav->latitude_mid_steps = 0u;
    } else {
        const double d2 = d * d;
        const double cos_d = 1.0 - 0.5 * d2 * (1.0 - d2 * (1.0 / 12.0));
        const double sin_d = d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0)));
        *s = nav->sin_latitude_mid * cos_d + nav->cos_latitude_mid * sin_d;
        *c = nav->cos_latitude_mid * cos_d - nav->sin_latitude_mid * sin_d;
        ++nav->latitude_mid_steps;
    }
    nav->latitude_mid_rad = latitude_mid_rad;
    nav->sin_latitude_mid = *s;
    nav->cos_latitude_mid = *c;
}

/* q / |q| for |q| = 1 + O(1e-15), the drift of one step: the first-order
 * Newton step for 1/sqrt(n2) at 1 is (3 - n2) / 2, exact to O((n2 - 1)^2)
 * (below 1e-30), without a square root or division; the scalar part is
 * kept non-negative as rins_quat_normalize does. */
static rins_quat_t quat_renormalize(rins_quat_t q)
{
    const double n2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
    const double s = (q.w < 0.0 ? -1.0 : 1.0) * (1.5 - 0.5 * n2);
    return rins_quat(s * q.w, s * q.x, s * q.y, s * q.z);
}

static inline rins_quat_t attitude_update(rins_quat_t q_s_n, rins_vec3_t dtheta_previous, rins_vec3_t dtheta,
                                          rins_vec3_t zeta)
{
    /* Rotation vector of the s-frame over the step with the coning term of the
     * one-plus-previous-sample algorithm (Savage, Strapdown Analytics, 7.1.1.1):
     * phi = dtheta_k + (1/12) dtheta_{k-1} x dtheta_k. */
    const rins_vec3_t coning = rins_vec3_scale(rins_vec3_cross(dtheta_previous, dtheta), 1.0 / 12.0);
    const rins_vec3_t phi = rins_vec3_add(dtheta, coning);
    const rins_quat_t q_body = rins_quat_from_rotation_vector(phi);
    const rins_quat_t q_nav = rins_quat_from_rotation_vector(rins_vec3_scale(zeta, -1.0));
    return quat_renormalize(rins_quat_mul(q_nav, rins_quat_mul(q_s_n, q_body)));
}

rins_quat_t rins_nav_attitude_update(rins_quat_t q_s_n, rins_vec3_t dtheta_previous,
                                     rins_vec3_t dtheta, rins_vec3_t zeta)
{
    return attitude_update(q_s_n, dtheta_previous, dtheta, zeta);
}

/* Specific-force velocity increment in s(k-1) from the step's increments
 * (docs/firmware.md, "Velocity increment"): with r = dtheta x dv,
 *   dv + r / 2 + dtheta x r / 6                       rotation, to second order
 *      + (dtheta_{k-1} x dv + dv_{k-1} x dtheta) / 12   sculling. */
static rins_vec3_t specific_force_increment(rins_vec3_t dtheta, rins_vec3_t dv, rins_vec3_t dtheta_previous,
                                            rins_vec3_t dv_previous)
{
    const rins_vec3_t r = rins_vec3_cross(dtheta, dv);
    const rins_vec3_t rotation = rins_vec3_add(rins_vec3_scale(r, 0.5),
                                               rins_vec3_scale(rins_vec3_cross(dtheta, r), 1.0 / 6.0));
    const rins_vec3_t sculling = rins_vec3_scale(
        rins_vec3_add(rins_vec3_cross(dtheta_previous, dv), rins_vec3_cross(dv_previous, dtheta)), 1.0 / 12.0);
    return rins_vec3_add(dv, rins_vec3_add(rotation, sculling));
}

/* A state a step may leave behind: finite, with the latitude inside the ENU
 * mechanisation's domain and speed and height within RINS_LIMIT_STATE_*
 * (far beyond any configured value: only a diverged solution gets there).
 * Comparisons only (each is false for NaN), so it costs a few ns a step. */
static int state_valid(rins_quat_t q, rins_vec3_t v, double latitude_rad, double longitude_rad, double height_m)
{
    /* The components of a unit quaternion and a wrapped longitude are small;
     * their sum is NaN or infinite as soon as one of them is. */
    const double bounded_sum = q.w + q.x + q.y + q.z + longitude_rad;
    return fabs(bounded_sum) <= 16.0 && fabs(v.x) <= RINS_LIMIT_STATE_SPEED_M_S &&
           fabs(v.y) <= RINS_LIMIT_STATE_SPEED_M_S && fabs(v.z) <= RINS_LIMIT_STATE_SPEED_M_S &&
           fabs(latitude_rad) <= RINS_LIMIT_STATE_LATITUDE_RAD && height_m >= RINS_LIMIT_STATE_HEIGHT_MIN_M &&
           height_m <= RINS_LIMIT_STATE_HEIGHT_MAX_M;
}

/* mechanise has one caller, the step, but GCC's stack-frame heuristic
 * (large-stack-frame-growth) would keep it out of line: a call and its
 * spills every step, 4 % of the step's instructions.  So it is forced in. */
#if defined(__GNUC__)
#define RINS_NAV_HOT_INLINE static inline __attribute__((always_inline))
#else
#define RINS_NAV_HOT_INLINE static inline
#endif

/* Propagates the state over one step, unless its result would not be a
 * valid state (state_valid): then the state is left as it was and
 * RINS_HEALTH_STATE_INVALID set (cleared by a step that is committed). */
RINS_NAV_HOT_INLINE void mechanise(rins_nav_t *nav, rins_vec3_t dtheta, rins_vec3_t dv)
{
    const double t = nav->step_s;
    rins_earth_t earth;
    rins_vec3_t v_mid;
    rins_vec3_t zeta;
    rins_vec3_t dv_sf_n;
    rins_vec3_t coriolis_rate;
    rins_vec3_t v_new;
    rins_vec3_t v_avg;
    double dlat;
    double dh;
    double longitude_new;
    double height_new;
    rins_quat_t q_new;

    /* Earth quantities at mid-interval, extrapolated from the last two steps. */
    v_mid = rins_vec3_add(nav->velocity_n,
                          rins_vec3_scale(rins_vec3_sub(nav->velocity_n, nav->velocity_n_previous), 0.5));
    {
        double sin_lat;
        double cos_lat;
        latitude_sincos(nav, nav->latitude_rad + 0.5 * nav->latitude_step_previous_rad, &sin_lat, &cos_lat);
        rins_earth_update_sincos(&earth, sin_lat, cos_lat, nav->height_m + 0.5 * nav->height_step_previous_m, v_mid);
    }
    zeta = rins_vec3_scale(earth.omega_in_n, t);

    /* To n, with the n-frame's own rotation over the step: [I - 1/2 zeta x]. */
    {
        const rins_vec3_t dv_n0 = rins_quat_rotate(
            nav->q_s_n, specific_force_increment(dtheta, dv, nav->dtheta_previous_s, nav->dv_previous_s));
        dv_sf_n = rins_vec3_sub(dv_n0, rins_vec3_scale(rins_vec3_cross(zeta, dv_n0), 0.5));
    }
    /* Gravity and Coriolis: dv_g/cor = (g - (2 omega_ie + omega_en) x v) T. */
    coriolis_rate = rins_vec3_add(rins_vec3_scale(earth.omega_ie_n, 2.0), earth.omega_en_n);
    v_new = rins_vec3_add(
        nav->velocity_n,
        rins_vec3_add(dv_sf_n,
                      rins_vec3_scale(rins_vec3_sub(earth.gravity_n, rins_vec3_cross(coriolis_rate, v_mid)), t)));
    if (nav->vertical_mode == RINS_VERTICAL_HOLD) {
        v_new.z = 0.0;
    }

    /* Position by the trapezoid of the velocity over the step. */
    v_avg = rins_vec3_scale(rins_vec3_add(nav->velocity_n, v_new), 0.5);
    dlat = t * v_avg.y * earth.inv_radius_meridian_plus_height;
    dh = (nav->vertical_mode == RINS_VERTICAL_FREE) ? t * v_avg.z : 0.0;
    /* Longitude kept in (-pi, pi] (O(1) wrap) so that it never grows without bound. */
    longitude_new = rins_wrap_pi(nav->longitude_rad + t * v_avg.x * earth.inv_radius_prime_vertical_plus_height *
                                                          earth.inv_cos_latitude);
    height_new = (nav->vertical_mode == RINS_VERTICAL_HOLD) ? nav->reference_height_m : nav->height_m + dh;
    q_new = attitude_update(nav->q_s_n, nav->dtheta_previous_s, dtheta, zeta);
    if (!state_valid(q_new, v_new, nav->latitude_rad + dlat, longitude_new, height_new)) {
        nav->health |= RINS_HEALTH_STATE_INVALID;
        return;
    }
    nav->health &= ~RINS_HEALTH_STATE_INVALID;
    nav->longitude_rad = longitude_new;
    nav->latitude_rad += dlat;
    nav->height_m = height_new;
    nav->latitude_step_previous_rad = dlat;
    nav->height_step_previous_m = dh;
    nav->velocity_n_previous = nav->velocity_n;
    nav->velocity_n = v_new;
    nav->q_s_n = q_new;
    nav->dtheta_previous_s = dtheta;
    nav->dv_previous_s = dv;
}

/* ---------------------------------------------------------------- the step */

static int sample_status(const rins_imu_sample_t *sample)
{
    /* One comparison per count catches NaN, infinities and the range alike;
     * only a failing sample is looked at twice to tell which. */
    int i;
    int ok = 1;
    for (i = 0; i < 3; ++i) {
        ok &= (fabs(sample->gyro_counts[i]) <= RINS_LIMIT_COUNT) & (fabs(sample->accel_counts[i]) <= RINS_LIMIT_COUNT);
    }
    if (ok) {
        return RINS_OK;
    }
    for (i = 0; i < 3; ++i) {
        if (!isfinite(sample->gyro_counts[i]) || !isfinite(sample->accel_counts[i])) {
            return RINS_ERR_SAMPLE_NOT_FINITE;
        }
    }
    return RINS_ERR_SAMPLE_OUT_OF_RANGE;
}

static int update_encoder(rins_nav_t *nav, double encoder_raw_rad)
{
    if (!(fabs(encoder_raw_rad) <= RINS_LIMIT_ENCODER_ANGLE_RAD)) {
        /* Not a reading (NaN, infinite, or beyond a turn either way).
         * Carry the angle on at the last rate: the turntable cannot stop dead.
         * The raw reference moves on too, so the next good reading's change
         * is one step's, not the sum over the gap. */
        nav->encoder_angle_rad = wrap_two_pi(nav->encoder_angle_rad + nav->encoder_rate_step_rad);
        nav->encoder_raw_previous_rad += nav->encoder_rate_step_rad;
        ++nav->encoder_rejected;
        nav->health |= RINS_HEALTH_ENCODER_INVALID;
        return isfinite(encoder_raw_rad) ? RINS_ERR_ENCODER_OUT_OF_RANGE : RINS_ERR_ENCODER_NOT_FINITE;
    }
    nav->encoder_rate_step_rad = rins_wrap_pi(encoder_raw_rad - nav->encoder_raw_previous_rad);
    nav->encoder_raw_previous_rad = encoder_raw_rad;
    /* Latched encoder_delay_s before the IMU sample time: bring it forward
     * along the last step's change (linear in time). */
    nav->encoder_angle_rad =
        wrap_two_pi(encoder_raw_rad + nav->encoder_rate_step_rad * nav->encoder_delay_fraction);
    nav->health &= ~RINS_HEALTH_ENCODER_INVALID;
    return RINS_OK;
}

int rins_nav_step(rins_nav_t *nav, const rins_imu_sample_t *sample)
{
    int status;
    int encoder_status;
    rins_vec3_t dtheta;
    rins_vec3_t dv;

    if (nav == NULL || sample == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    if (!nav->initialised) {
        return RINS_ERR_NOT_INITIALISED;
    }
    status = sample_status(sample);
    if (status == RINS_OK) {
        dtheta = rins_triad_compensate(&nav->gyro, sample->gyro_counts);
        dv = rins_triad_compensate(&nav->accel, sample->accel_counts);
        nav->health &= ~RINS_HEALTH_IMU_SAMPLE_REJECTED;
    } else {
        dtheta = nav->dtheta_previous_s;
        dv = nav->dv_previous_s;
        ++nav->samples_rejected;
        nav->health |= RINS_HEALTH_IMU_SAMPLE_REJECTED;
    }
    encoder_status = update_encoder(nav, sample->encoder_angle_rad);
    mechanise(nav, dtheta, dv);
    ++nav->steps;
    if ((nav->health & RINS_HEALTH_STATE_INVALID) != 0u) {
        /* Kept the last valid state (the step still counts: the clock runs on). */
        ++nav->states_rejected;
        return RINS_ERR_STATE_INVALID;
    }
    return (status != RINS_OK) ? status : encoder_status;
}

/* ------------------------------------------------------------ the solution */

void rins_nav_get_solution(const rins_nav_t *nav, rins_solution_t *solution)
{
    rins_quat_t q_b_n;
    rins_mat3_t c_b_n;
    const double inv_step = 1.0 / nav->step_s;

    solution->time_s = (double)nav->steps * nav->step_s;
    solution->latitude_rad = nav->latitude_rad;
    solution->longitude_rad = rins_wrap_pi(nav->longitude_rad);
    solution->height_m = nav->height_m;
    solution->velocity_enu_mps[0] = nav->velocity_n.x;
    solution->velocity_enu_mps[1] = nav->velocity_n.y;
    solution->velocity_enu_mps[2] = nav->velocity_n.z;
    solution->q_s_n[0] = nav->q_s_n.w;
    solution->q_s_n[1] = nav->q_s_n.x;
    solution->q_s_n[2] = nav->q_s_n.y;
    solution->q_s_n[3] = nav->q_s_n.z;

    /* Modulation compensation: C_b_n = C_s_n (C_s_b)^T. */
    q_b_n = rins_quat_normalize(rins_quat_mul(nav->q_s_n, rins_quat_conjugate(quat_s_b(nav->encoder_angle_rad))));
    solution->q_b_n[0] = q_b_n.w;
    solution->q_b_n[1] = q_b_n.x;
    solution->q_b_n[2] = q_b_n.y;
    solution->q_b_n[3] = q_b_n.z;
    c_b_n = rins_dcm_from_quat(q_b_n);
    rins_euler_from_dcm_enu(&c_b_n, &solution->roll_rad, &solution->pitch_rad, &solution->yaw_rad);
    solution->encoder_angle_rad = nav->encoder_angle_rad;
    solution->encoder_rate_rad_s = nav->encoder_rate_step_rad * inv_step;

    solution->omega_is_s_rad_s[0] = nav->dtheta_previous_s.x * inv_step;
    solution->omega_is_s_rad_s[1] = nav->dtheta_previous_s.y * inv_step;
    solution->omega_is_s_rad_s[2] = nav->dtheta_previous_s.z * inv_step;
    solution->f_s_m_s2[0] = nav->dv_previous_s.x * inv_step;
    solution->f_s_m_s2[1] = nav->dv_previous_s.y * inv_step;
    solution->f_s_m_s2[2] = nav->dv_previous_s.z * inv_step;
    solution->health = nav->health;
    solution->reserved = 0u;
    solution->steps = nav->steps;
    solution->samples_rejected = nav->samples_rejected;
    solution->encoder_rejected = nav->encoder_rejected;
}

/* ------------------------------------------------------- alignment support */

int rins_nav_set_state(rins_nav_t *nav, rins_quat_t q_s_n, rins_vec3_t velocity_enu_mps, double latitude_rad,
                       double longitude_rad, double height_m)
{
    if (!in_range(latitude_rad, -RINS_LIMIT_LATITUDE_RAD, RINS_LIMIT_LATITUDE_RAD)) {
        return RINS_ERR_LATITUDE;
    }
    if (!in_range(longitude_rad, -RINS_LIMIT_LONGITUDE_RAD, RINS_LIMIT_LONGITUDE_RAD)) {
        return RINS_ERR_LONGITUDE;
    }
    if (!in_range(height_m, RINS_LIMIT_HEIGHT_MIN_M, RINS_LIMIT_HEIGHT_MAX_M)) {
        return RINS_ERR_HEIGHT;
    }
    if (!in_range(velocity_enu_mps.x, -RINS_LIMIT_SPEED_M_S, RINS_LIMIT_SPEED_M_S) ||
        !in_range(velocity_enu_mps.y, -RINS_LIMIT_SPEED_M_S, RINS_LIMIT_SPEED_M_S) ||
        !in_range(velocity_enu_mps.z, -RINS_LIMIT_SPEED_M_S, RINS_LIMIT_SPEED_M_S)) {
        return RINS_ERR_VELOCITY;
    }
    {
        /* A rotation: a finite quaternion of norm well away from 0. */
        const double n2 = q_s_n.w * q_s_n.w + q_s_n.x * q_s_n.x + q_s_n.y * q_s_n.y + q_s_n.z * q_s_n.z;
        if (!(n2 >= 1.0e-6 && n2 <= 1.0e6)) {
            return RINS_ERR_STATE_INVALID;
        }
    }
    nav->q_s_n = rins_quat_normalize(q_s_n);
    nav->velocity_n = velocity_enu_mps;
    nav->latitude_rad = latitude_rad;
    nav->longitude_rad = longitude_rad;
    nav->height_m = height_m;
    if (nav->vertical_mode == RINS_VERTICAL_HOLD) {
        nav->velocity_n.z = 0.0;
        nav->height_m = nav->reference_height_m;
    }
    nav->velocity_n_previous = nav->velocity_n;
    nav->latitude_step_previous_rad = 0.0;
    nav->height_step_previous_m = 0.0;
    return RINS_OK;
}

int rins_nav_correct(rins_nav_t *nav, rins_vec3_t attitude_error_n_rad, rins_vec3_t velocity_error_enu_mps,
                     rins_vec3_t position_error_enu_m)
{
    const double r_m = rins_earth_radius_meridian(nav->latitude_rad) + nav->height_m;
    const double r_n = rins_earth_radius_prime_vertical(nav->latitude_rad) + nav->height_m;
    rins_quat_t q_new;
    rins_vec3_t v_new;
    double latitude_new;
    double longitude_new;
    double height_new;
    if (nav->vertical_mode == RINS_VERTICAL_HOLD) {
        velocity_error_enu_mps.z = 0.0;
        position_error_enu_m.z = 0.0;
    }
    /* C_true = (I + [phi x]) C_est to first order: turn the estimate by +phi. */
    q_new = rins_quat_normalize(rins_quat_mul(rins_quat_from_rotation_vector(attitude_error_n_rad), nav->q_s_n));
    v_new = rins_vec3_sub(nav->velocity_n, velocity_error_enu_mps);
    latitude_new = nav->latitude_rad - position_error_enu_m.y / r_m;
    longitude_new = nav->longitude_rad - position_error_enu_m.x / (r_n * rins_cos(latitude_new));
    height_new = nav->height_m - position_error_enu_m.z;
    /* A correction that would leave no valid state (a NaN estimate, a
     * diverged filter) is not applied. */
    if (!state_valid(q_new, v_new, latitude_new, rins_wrap_pi(longitude_new), height_new)) {
        nav->health |= RINS_HEALTH_STATE_INVALID;
        return RINS_ERR_STATE_INVALID;
    }
    nav->q_s_n = q_new;
    /* The previous velocity moves with the current one, so the mid-interval
     * extrapolation sees no step. */
    nav->velocity_n = v_new;
    nav->velocity_n_previous = rins_vec3_sub(nav->velocity_n_previous, velocity_error_enu_mps);
    nav->latitude_rad = latitude_new;
    nav->longitude_rad = longitude_new;
    nav->height_m = height_new;
    return RINS_OK;
}

void rins_nav_correct_biases(rins_nav_t *nav, rins_vec3_t gyro_bias_s_rad_s, rins_vec3_t accel_bias_s_m_s2)
{
    nav->gyro.bias_increment_s =
        rins_vec3_add(nav->gyro.bias_increment_s, rins_vec3_scale(gyro_bias_s_rad_s, nav->step_s));
    nav->accel.bias_increment_s =
        rins_vec3_add(nav->accel.bias_increment_s, rins_vec3_scale(accel_bias_s_m_s2, nav->step_s));
}

int rins_nav_config_error_index(const rins_nav_t *nav)
{
    return (nav != NULL) ? nav->config_error_index : -1;
}

uint32_t rins_nav_sizeof_config(void)
{
    return (uint32_t)sizeof(rins_nav_config_t);
}

uint32_t rins_nav_sizeof_state(void)
{
    return (uint32_t)sizeof(rins_nav_t);
}

uint32_t rins_nav_sizeof_solution(void)
{
    return (uint32_t)sizeof(rins_solution_t);
}
