/*
 * rins_status.h — status codes of the navigation core.
 *
 * Every function of the core that can fail returns RINS_OK (0) or a negative
 * code from this list (the libcanard habit: negative is an error, the number
 * says which).  Configuration errors name the offending field, so that the
 * platform layer and the Python binding can tell the user which field is
 * wrong and what range it accepts without duplicating the rules.
 */
#ifndef RINS_STATUS_H
#define RINS_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

/* Codes of a triad's fields are RINS_ERR_<TRIAD>_BASE - offset; the offsets
 * (1..11, never 0, which is RINS_OK) are the same for both triads. */
#define RINS_ERR_TRIAD_ALPHA 1
#define RINS_ERR_TRIAD_BETA 2
#define RINS_ERR_TRIAD_MODEL 3
#define RINS_ERR_TRIAD_LSB 4
#define RINS_ERR_TRIAD_SCALE_FACTOR 5
#define RINS_ERR_TRIAD_MISALIGNMENT 6
#define RINS_ERR_TRIAD_BIAS 7
#define RINS_ERR_TRIAD_SINGULAR 8
#define RINS_ERR_TRIAD_FORM 9
#define RINS_ERR_TRIAD_MATRIX 10
#define RINS_ERR_TRIAD_MATRIX_CONDITION 11

typedef enum {
    RINS_OK = 0,
    RINS_ERR_NULL_ARGUMENT = -1,
    RINS_ERR_STEP = -2,
    RINS_ERR_LATITUDE = -3,
    RINS_ERR_LONGITUDE = -4,
    RINS_ERR_HEIGHT = -5,
    RINS_ERR_VELOCITY = -6,
    RINS_ERR_ROLL = -7,
    RINS_ERR_PITCH = -8,
    RINS_ERR_YAW = -9,
    RINS_ERR_ENCODER_ANGLE = -10,
    RINS_ERR_ENCODER_DELAY = -11,
    RINS_ERR_VERTICAL_MODE = -12,

    RINS_ERR_GYRO_BASE = -20,
    RINS_ERR_GYRO_ALPHA = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_ALPHA,
    RINS_ERR_GYRO_BETA = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_BETA,
    RINS_ERR_GYRO_MODEL = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_MODEL,
    RINS_ERR_GYRO_LSB = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_LSB,
    RINS_ERR_GYRO_SCALE_FACTOR = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_SCALE_FACTOR,
    RINS_ERR_GYRO_MISALIGNMENT = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_MISALIGNMENT,
    RINS_ERR_GYRO_BIAS = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_BIAS,
    RINS_ERR_GYRO_SINGULAR = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_SINGULAR,
    RINS_ERR_GYRO_FORM = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_FORM,
    RINS_ERR_GYRO_MATRIX = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_MATRIX,
    RINS_ERR_GYRO_MATRIX_CONDITION = RINS_ERR_GYRO_BASE - RINS_ERR_TRIAD_MATRIX_CONDITION,

    RINS_ERR_ACCEL_BASE = -40,
    RINS_ERR_ACCEL_ALPHA = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_ALPHA,
    RINS_ERR_ACCEL_BETA = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_BETA,
    RINS_ERR_ACCEL_MODEL = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_MODEL,
    RINS_ERR_ACCEL_LSB = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_LSB,
    RINS_ERR_ACCEL_SCALE_FACTOR = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_SCALE_FACTOR,
    RINS_ERR_ACCEL_MISALIGNMENT = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_MISALIGNMENT,
    RINS_ERR_ACCEL_BIAS = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_BIAS,
    RINS_ERR_ACCEL_SINGULAR = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_SINGULAR,
    RINS_ERR_ACCEL_FORM = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_FORM,
    RINS_ERR_ACCEL_MATRIX = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_MATRIX,
    RINS_ERR_ACCEL_MATRIX_CONDITION = RINS_ERR_ACCEL_BASE - RINS_ERR_TRIAD_MATRIX_CONDITION,

    /* Returned by rins_nav_step(): the sample was not used (the state was
     * propagated with the last good increments instead) and counted. */
    RINS_ERR_SAMPLE_NOT_FINITE = -60,
    RINS_ERR_SAMPLE_OUT_OF_RANGE = -61,
    /* Returned by rins_nav_step(): the IMU sample was used, the encoder angle
     * was not finite, so the angle was extrapolated from the last two good ones. */
    RINS_ERR_ENCODER_NOT_FINITE = -62,
    RINS_ERR_NOT_INITIALISED = -63,
    /* Returned by rins_nav_step(): as RINS_ERR_ENCODER_NOT_FINITE, for a
     * finite encoder angle beyond +-2 pi (no reading of a turntable encoder). */
    RINS_ERR_ENCODER_OUT_OF_RANGE = -64,
    /* Returned by rins_nav_step(): the step would have left a NaN or
     * diverged state; the last valid state was kept (RINS_HEALTH_STATE_INVALID). */
    RINS_ERR_STATE_INVALID = -65,
    RINS_ERR_ROTATION_SCHEME = -70,
    RINS_ERR_ROTATION_RATE = -71,
    RINS_ERR_ROTATION_TURNS = -73,
    RINS_ERR_ROTATION_POSITIONS = -74,
    RINS_ERR_ROTATION_DWELL = -75,

    /* Start-up and alignment plan (rins_ins.h); the sensor-spec codes are
     * per axis (rins_ins_config_error_index() gives the axis). */
    RINS_ERR_STARTUP_MODE = -80,
    RINS_ERR_ALIGN_COARSE_TIME = -81,
    RINS_ERR_ALIGN_FINE_TIME = -82,
    RINS_ERR_ALIGN_FINE_MIN_TIME = -83,
    RINS_ERR_ALIGN_HEADING_THRESHOLD = -84,
    RINS_ERR_ALIGN_TILT_THRESHOLD = -85,
    RINS_ERR_ALIGN_AFTER = -86,
    RINS_ERR_ALIGN_FILTER_PERIOD = -87,
    RINS_ERR_ALIGN_MEASUREMENT_PERIOD = -88,
    RINS_ERR_ALIGN_MEASUREMENTS = -89,
    RINS_ERR_ALIGN_VELOCITY_SIGMA = -90,
    RINS_ERR_ALIGN_DISPLACEMENT_SIGMA = -91,
    RINS_ERR_ALIGN_TILT_SIGMA = -92,
    RINS_ERR_ALIGN_HEADING_SIGMA = -93,
    RINS_ERR_ALIGN_GYRO_NOISE = -94,
    RINS_ERR_ALIGN_ACCEL_NOISE = -95,
    RINS_ERR_ALIGN_GYRO_BIAS_SIGMA = -96,
    RINS_ERR_ALIGN_ACCEL_BIAS_SIGMA = -97,
    RINS_ERR_ALIGN_GYRO_BIAS_INSTABILITY = -98,
    RINS_ERR_ALIGN_ACCEL_BIAS_INSTABILITY = -99,
    RINS_ERR_ALIGN_CORRELATION_TIME = -100
} rins_status_t;

/** Condition-number limit of an installation: kappa_2(M) above it is rejected
 *  at init as near-singular.  Rationale in docs/installation-analysis.md: the
 *  compensated error is amplified by up to kappa_2 in some direction, and 100
 *  (two decimal digits of the sensors' accuracy) is far beyond any sane
 *  design; the paper's sets lie between 7.7 and 14.6. */
#define RINS_INSTALLATION_CONDITION_LIMIT 100.0

/** The configuration field a code refers to, e.g. "gyro.alpha_rad", or a short
 *  description of a run-time condition; never NULL. */
const char *rins_status_field(int status);

/** The range the field accepts, in words and SI units; "" for codes that are
 *  not about a configuration field; never NULL. */
const char *rins_status_range(int status);

#ifdef __cplusplus
}
#endif

#endif /* RINS_STATUS_H */
