/*
 * rins_status.c — names and accepted ranges of the configuration fields.
 * The numbers behind the words are in rins_limits.h.
 */
#include "rins/rins_status.h"

#include <stddef.h>

#include "rins/rins_compensation.h"

/* The numbers in the words come from the constants themselves. */
#define RINS_WORDS(x) #x
#define RINS_NUMBER_WORDS(x) RINS_WORDS(x)
#define CONDITION_WORDS "condition number kappa_2 <= " RINS_NUMBER_WORDS(RINS_INSTALLATION_CONDITION_LIMIT)
#define FORM_WORDS "0 (angles: alpha/beta + scale factor + misalignment) or 1 (full measurement matrix)"
#define MATRIX_ENTRY_LIMIT_WORDS RINS_NUMBER_WORDS(RINS_CALIBRATION_MATRIX_ENTRY_LIMIT)
#define MATRIX_RANGE_WORDS "[-" MATRIX_ENTRY_LIMIT_WORDS ", " MATRIX_ENTRY_LIMIT_WORDS "]"
#define MATRIX_WORDS "finite entries in " MATRIX_RANGE_WORDS ", row = sensor axis, column = s axis"
#define MATRIX_CONDITION_WORDS CONDITION_WORDS " (a calibrated matrix must be well conditioned)"

typedef struct {
    int status;
    const char *field;
    const char *range;
} status_text_t;

static const status_text_t status_texts[] = {
    {RINS_OK, "ok", ""},
    {RINS_ERR_NULL_ARGUMENT, "argument", "a non-NULL pointer"},
    {RINS_ERR_STEP, "step_s", "[1e-4, 1] s"},
    {RINS_ERR_LATITUDE, "latitude_rad", "[-89.9, 89.9] deg, in rad"},
    {RINS_ERR_LONGITUDE, "longitude_rad", "[-360, 360] deg, in rad"},
    {RINS_ERR_HEIGHT, "height_m", "[-12000, 100000] m"},
    {RINS_ERR_VELOCITY, "velocity_enu_mps", "[-2000, 2000] m/s per component"},
    {RINS_ERR_ROLL, "roll_rad", "[-180, 180] deg, in rad"},
    {RINS_ERR_PITCH, "pitch_rad", "[-90, 90] deg, in rad"},
    {RINS_ERR_YAW, "yaw_rad", "[-360, 360] deg, in rad"},
    {RINS_ERR_ENCODER_ANGLE, "encoder_angle_rad", "[-360, 360] deg, in rad"},
    {RINS_ERR_ENCODER_DELAY, "encoder_delay_s", "(-step_s, step_s) s"},
    {RINS_ERR_VERTICAL_MODE, "vertical_mode", "0 (hold) or 1 (free)"},
    {RINS_ERR_GYRO_ALPHA, "gyro.alpha_rad", "[-90, 90] deg, in rad"},
    {RINS_ERR_GYRO_BETA, "gyro.beta_rad", "[-360, 360] deg, in rad"},
    {RINS_ERR_GYRO_MODEL, "gyro.model", "0 (physical) or 1 (paper Eq. 5)"},
    {RINS_ERR_GYRO_LSB, "gyro.lsb", "(0, 1] rad per count"},
    {RINS_ERR_GYRO_SCALE_FACTOR, "gyro.scale_factor_error", "[-0.1, 0.1] (i.e. +-100000 ppm)"},
    {RINS_ERR_GYRO_MISALIGNMENT, "gyro.misalignment_rad", "[-0.1, 0.1] rad off the diagonal, 0 on it"},
    {RINS_ERR_GYRO_BIAS, "gyro.bias", "[-1, 1] rad/s"},
    {RINS_ERR_GYRO_SINGULAR, "gyro.installation",
     CONDITION_WORDS " of the installation matrix (axes not near-coplanar)"},
    {RINS_ERR_GYRO_FORM, "gyro.form", FORM_WORDS},
    {RINS_ERR_GYRO_MATRIX, "gyro.measurement_matrix", MATRIX_WORDS},
    {RINS_ERR_GYRO_MATRIX_CONDITION, "gyro.measurement_matrix", MATRIX_CONDITION_WORDS},
    {RINS_ERR_ACCEL_ALPHA, "accel.alpha_rad", "[-90, 90] deg, in rad"},
    {RINS_ERR_ACCEL_BETA, "accel.beta_rad", "[-360, 360] deg, in rad"},
    {RINS_ERR_ACCEL_MODEL, "accel.model", "0 (physical) or 1 (paper Eq. 5)"},
    {RINS_ERR_ACCEL_LSB, "accel.lsb", "(0, 1] m/s per count"},
    {RINS_ERR_ACCEL_SCALE_FACTOR, "accel.scale_factor_error", "[-0.1, 0.1] (i.e. +-100000 ppm)"},
    {RINS_ERR_ACCEL_MISALIGNMENT, "accel.misalignment_rad", "[-0.1, 0.1] rad off the diagonal, 0 on it"},
    {RINS_ERR_ACCEL_BIAS, "accel.bias", "[-100, 100] m/s^2"},
    {RINS_ERR_ACCEL_SINGULAR, "accel.installation",
     CONDITION_WORDS " of the installation matrix (axes not near-coplanar)"},
    {RINS_ERR_ACCEL_FORM, "accel.form", FORM_WORDS},
    {RINS_ERR_ACCEL_MATRIX, "accel.measurement_matrix", MATRIX_WORDS},
    {RINS_ERR_ACCEL_MATRIX_CONDITION, "accel.measurement_matrix", MATRIX_CONDITION_WORDS},
    {RINS_ERR_SAMPLE_NOT_FINITE, "imu sample: a count is NaN or infinite", ""},
    {RINS_ERR_SAMPLE_OUT_OF_RANGE, "imu sample: a count is beyond +-2^31", ""},
    {RINS_ERR_ENCODER_NOT_FINITE, "encoder angle is NaN or infinite", ""},
    {RINS_ERR_NOT_INITIALISED, "navigation not initialised", ""},
    {RINS_ERR_ENCODER_OUT_OF_RANGE, "encoder angle beyond +-360 deg", ""},
    {RINS_ERR_STATE_INVALID, "navigation state NaN or diverged: last valid state kept", ""},
    {RINS_ERR_ROTATION_SCHEME, "rotation.scheme", "0 (none), 1 (continuous), 2 (reversing), 3 (positions)"},
    {RINS_ERR_ROTATION_RATE, "rotation.rate_rad_s", "(0, 10] rad/s in magnitude"},
    {RINS_ERR_ROTATION_TURNS, "rotation.turns_per_reversal", "[1, 1000]"},
    {RINS_ERR_ROTATION_POSITIONS, "rotation.positions_rad", "1..8 positions in [-360, 360] deg, in rad"},
    {RINS_ERR_ROTATION_DWELL, "rotation.dwell_s", "[0, 86400] s"},
    {RINS_ERR_STARTUP_MODE, "startup", "0 (given attitude) or 1 (self-align)"},
    {RINS_ERR_ALIGN_COARSE_TIME, "alignment.coarse_time_s", "[10, 3600] s"},
    {RINS_ERR_ALIGN_FINE_TIME, "alignment.fine_time_s", "[0, 86400] s"},
    {RINS_ERR_ALIGN_FINE_MIN_TIME, "alignment.fine_min_time_s", "[0, fine_time_s] s"},
    {RINS_ERR_ALIGN_HEADING_THRESHOLD, "alignment.heading_sigma_threshold_rad", "[0, 0.5] rad (0: time only)"},
    {RINS_ERR_ALIGN_TILT_THRESHOLD, "alignment.tilt_sigma_threshold_rad", "[0, 0.5] rad (0: time only)"},
    {RINS_ERR_ALIGN_AFTER, "alignment.after", "0 (free inertial) or 1 (damped)"},
    {RINS_ERR_ALIGN_FILTER_PERIOD, "alignment.filter_period_s", "[step_s, 10] s, a whole number of steps"},
    {RINS_ERR_ALIGN_MEASUREMENT_PERIOD, "alignment.measurement_period_s",
     "[filter_period_s, 600] s, a whole number of filter periods"},
    {RINS_ERR_ALIGN_MEASUREMENTS, "alignment.measurements", "1 (zero velocity), 2 (zero displacement) or 3 (both)"},
    {RINS_ERR_ALIGN_VELOCITY_SIGMA, "alignment.velocity_sigma_mps", "(0, 100] m/s"},
    {RINS_ERR_ALIGN_DISPLACEMENT_SIGMA, "alignment.displacement_sigma_m", "(0, 1000] m"},
    {RINS_ERR_ALIGN_TILT_SIGMA, "alignment.initial_tilt_sigma_rad", "(0, 0.5] rad"},
    {RINS_ERR_ALIGN_HEADING_SIGMA, "alignment.initial_heading_sigma_rad", "(0, 0.5] rad"},
    {RINS_ERR_ALIGN_GYRO_NOISE, "alignment.gyro.random_walk_rad_sqrt_s", "(0, 0.01] rad/sqrt(s) per axis"},
    {RINS_ERR_ALIGN_ACCEL_NOISE, "alignment.accel.random_walk_m_s_sqrt_s", "(0, 1] m/s/sqrt(s) per axis"},
    {RINS_ERR_ALIGN_GYRO_BIAS_SIGMA, "alignment.gyro.bias_sigma_rad_s", "(0, 1] rad/s per axis"},
    {RINS_ERR_ALIGN_ACCEL_BIAS_SIGMA, "alignment.accel.bias_sigma_m_s2", "(0, 100] m/s^2 per axis"},
    {RINS_ERR_ALIGN_GYRO_BIAS_INSTABILITY, "alignment.gyro.bias_instability_rad_s", "[0, 1] rad/s per axis"},
    {RINS_ERR_ALIGN_ACCEL_BIAS_INSTABILITY, "alignment.accel.bias_instability_m_s2", "[0, 100] m/s^2 per axis"},
    {RINS_ERR_ALIGN_CORRELATION_TIME, "alignment.correlation_time_s", "[1, 1e7] s"},
};

static const status_text_t *find(int status)
{
    size_t i;
    for (i = 0; i < sizeof status_texts / sizeof status_texts[0]; ++i) {
        if (status_texts[i].status == status) {
            return &status_texts[i];
        }
    }
    return NULL;
}

const char *rins_status_field(int status)
{
    const status_text_t *t = find(status);
    return (t != NULL) ? t->field : "unknown status";
}

const char *rins_status_range(int status)
{
    const status_text_t *t = find(status);
    return (t != NULL) ? t->range : "";
}
