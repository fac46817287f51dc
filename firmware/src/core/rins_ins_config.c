/*
 * rins_ins_config.c — the INS configuration: its defaults (the paper's
 * sensors) and the alignment plan's accepted ranges (rins_limits.h), checked
 * by rins_ins_init and rins_ins_set_fine_criteria too (see rins_ins.h).
 */
#include "rins/rins_ins.h"

#include <stddef.h>

#include "rins_limits.h"

/* ------------------------------------------------------------ configuration */

static void sensor_spec(rins_sensor_spec_t *spec, double random_walk, double bias_sigma)
{
    int i;
    for (i = 0; i < 3; ++i) {
        spec->random_walk[i] = random_walk;
        spec->bias_sigma[i] = bias_sigma;
        spec->bias_instability[i] = 0.0;
    }
}

void rins_ins_config_default(rins_ins_config_t *config)
{
    rins_alignment_plan_t *p;
    if (config == NULL) {
        return;
    }
    rins_nav_config_default(&config->nav);
    config->startup = RINS_STARTUP_GIVEN_ATTITUDE;
    p = &config->alignment;
    p->coarse_time_s = 120.0;
    p->fine_time_s = 600.0;
    p->fine_min_time_s = 60.0;
    p->heading_sigma_threshold_rad = 0.0;
    p->tilt_sigma_threshold_rad = 0.0;
    p->after = RINS_AFTER_ALIGN_FREE_INERTIAL;
    p->filter_period_s = 1.0;
    p->measurement_period_s = 1.0;
    p->measurements = RINS_ALIGN_MEASURE_VELOCITY;
    p->velocity_sigma_mps = 1.0e-3;
    p->displacement_sigma_m = 1.0;
    p->initial_tilt_sigma_rad = 0.2 * RINS_LIMIT_DEG;
    p->initial_heading_sigma_rad = 2.0 * RINS_LIMIT_DEG;
    /* The paper's sensors: white noise 0.001 deg/h and 1 mGal at 100 Hz
     * (random walks sigma * sqrt(0.01 s)), drift 0.01 deg/h, bias 2 mGal. */
    sensor_spec(&p->gyro, 0.001 * RINS_LIMIT_DEG / 3600.0 * 0.1, 0.01 * RINS_LIMIT_DEG / 3600.0);
    sensor_spec(&p->accel, 1.0e-5 * 0.1, 2.0e-5);
    p->correlation_time_s = 3600.0;
}

static int in_range(double value, double lo, double hi)
{
    return value >= lo && value <= hi; /* false for NaN */
}

static int in_range_open_lo(double value, double lo, double hi)
{
    return value > lo && value <= hi;
}

/* period = k unit for a whole k >= 1 (to a relative tolerance). */
static int whole_multiple(double period, double unit)
{
    const double k = period / unit;
    const double whole = floor(k + 0.5);
    return whole >= 1.0 && fabs(k - whole) <= RINS_LIMIT_WHOLE_STEPS_TOLERANCE * whole;
}

static int validate_spec(const rins_sensor_spec_t *s, double noise_hi, double bias_hi, int code_noise,
                         int code_bias, int code_instability, int *bad_index)
{
    int i;
    for (i = 0; i < 3; ++i) {
        *bad_index = i;
        if (!in_range_open_lo(s->random_walk[i], 0.0, noise_hi)) {
            return code_noise;
        }
        if (!in_range_open_lo(s->bias_sigma[i], 0.0, bias_hi)) {
            return code_bias;
        }
        if (!in_range(s->bias_instability[i], 0.0, bias_hi)) {
            return code_instability;
        }
    }
    *bad_index = -1;
    return RINS_OK;
}

static int validate_plan(const rins_alignment_plan_t *p, double step_s, int *bad_index)
{
    int rc;
    *bad_index = -1;
    if (!in_range(p->coarse_time_s, RINS_LIMIT_COARSE_TIME_MIN_S, RINS_LIMIT_COARSE_TIME_MAX_S)) {
        return RINS_ERR_ALIGN_COARSE_TIME;
    }
    if (!in_range(p->fine_time_s, 0.0, RINS_LIMIT_FINE_TIME_MAX_S)) {
        return RINS_ERR_ALIGN_FINE_TIME;
    }
    if (!in_range(p->fine_min_time_s, 0.0, p->fine_time_s)) {
        return RINS_ERR_ALIGN_FINE_MIN_TIME;
    }
    if (!in_range(p->heading_sigma_threshold_rad, 0.0, RINS_LIMIT_TILT_MAX_RAD)) {
        return RINS_ERR_ALIGN_HEADING_THRESHOLD;
    }
    if (!in_range(p->tilt_sigma_threshold_rad, 0.0, RINS_LIMIT_TILT_MAX_RAD)) {
        return RINS_ERR_ALIGN_TILT_THRESHOLD;
    }
    if (p->after != RINS_AFTER_ALIGN_FREE_INERTIAL && p->after != RINS_AFTER_ALIGN_DAMPED) {
        return RINS_ERR_ALIGN_AFTER;
    }
    if (!in_range(p->filter_period_s, step_s, RINS_LIMIT_FILTER_PERIOD_MAX_S) ||
        !whole_multiple(p->filter_period_s, step_s)) {
        return RINS_ERR_ALIGN_FILTER_PERIOD;
    }
    if (!in_range(p->measurement_period_s, p->filter_period_s, RINS_LIMIT_MEASUREMENT_PERIOD_MAX_S) ||
        !whole_multiple(p->measurement_period_s, p->filter_period_s)) {
        return RINS_ERR_ALIGN_MEASUREMENT_PERIOD;
    }
    if (p->measurements < 1u || p->measurements > 3u) {
        return RINS_ERR_ALIGN_MEASUREMENTS;
    }
    if (!in_range_open_lo(p->velocity_sigma_mps, 0.0, RINS_LIMIT_BASE_VELOCITY_SIGMA_M_S)) {
        return RINS_ERR_ALIGN_VELOCITY_SIGMA;
    }
    if (!in_range_open_lo(p->displacement_sigma_m, 0.0, RINS_LIMIT_BASE_DISPLACEMENT_SIGMA_M)) {
        return RINS_ERR_ALIGN_DISPLACEMENT_SIGMA;
    }
    if (!in_range_open_lo(p->initial_tilt_sigma_rad, 0.0, RINS_LIMIT_TILT_MAX_RAD)) {
        return RINS_ERR_ALIGN_TILT_SIGMA;
    }
    if (!in_range_open_lo(p->initial_heading_sigma_rad, 0.0, RINS_LIMIT_TILT_MAX_RAD)) {
        return RINS_ERR_ALIGN_HEADING_SIGMA;
    }
    rc = validate_spec(&p->gyro, RINS_LIMIT_GYRO_NOISE_RAD_SQRT_S, RINS_LIMIT_GYRO_BIAS, RINS_ERR_ALIGN_GYRO_NOISE,
                       RINS_ERR_ALIGN_GYRO_BIAS_SIGMA, RINS_ERR_ALIGN_GYRO_BIAS_INSTABILITY, bad_index);
    if (rc == RINS_OK) {
        rc = validate_spec(&p->accel, RINS_LIMIT_ACCEL_NOISE_M_S_SQRT_S, RINS_LIMIT_ACCEL_BIAS,
                           RINS_ERR_ALIGN_ACCEL_NOISE, RINS_ERR_ALIGN_ACCEL_BIAS_SIGMA,
                           RINS_ERR_ALIGN_ACCEL_BIAS_INSTABILITY, bad_index);
    }
    if (rc != RINS_OK) {
        return rc;
    }
    if (!in_range(p->correlation_time_s, RINS_LIMIT_CORRELATION_TIME_MIN_S, RINS_LIMIT_CORRELATION_TIME_MAX_S)) {
        return RINS_ERR_ALIGN_CORRELATION_TIME;
    }
    return RINS_OK;
}

int rins_ins_check_plan(const rins_alignment_plan_t *plan, double step_s, int *bad_index)
{
    int index = -1;
    int rc;
    if (plan == NULL) {
        return RINS_ERR_NULL_ARGUMENT;
    }
    rc = validate_plan(plan, step_s, &index);
    if (bad_index != NULL) {
        *bad_index = index;
    }
    return rc;
}
