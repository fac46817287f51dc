/*
 * rins_limits.h — accepted ranges of the configuration fields (private to the core).
 *
 * The words for each range, returned to users by rins_status_range(), are in
 * rins_status.c next to the field names; keep the two in step (the Python
 * tests probe both sides of every limit).
 */
#ifndef RINS_LIMITS_H
#define RINS_LIMITS_H

#include "rins/rins_libm.h" /* RINS_PI */

#define RINS_LIMIT_HALF_PI (0.5 * RINS_PI)
#define RINS_LIMIT_TWO_PI (2.0 * RINS_PI)
#define RINS_LIMIT_DEG (RINS_PI / 180.0)

#define RINS_LIMIT_STEP_MIN_S 1.0e-4
#define RINS_LIMIT_STEP_MAX_S 1.0
/* 89.9 deg keeps tan(L) and 1 / cos(L) of the ENU mechanisation finite and
 * well conditioned; polar navigation needs a wander-azimuth frame. */
#define RINS_LIMIT_LATITUDE_RAD (89.9 * RINS_LIMIT_DEG)
#define RINS_LIMIT_LONGITUDE_RAD RINS_LIMIT_TWO_PI
#define RINS_LIMIT_HEIGHT_MIN_M (-12000.0)
#define RINS_LIMIT_HEIGHT_MAX_M 100000.0
#define RINS_LIMIT_SPEED_M_S 2000.0
#define RINS_LIMIT_ENCODER_ANGLE_RAD RINS_LIMIT_TWO_PI

#define RINS_LIMIT_LSB_MAX 1.0
#define RINS_LIMIT_SCALE_FACTOR 0.1
#define RINS_LIMIT_MISALIGNMENT_RAD 0.1
#define RINS_LIMIT_GYRO_BIAS 1.0    /* rad/s */
#define RINS_LIMIT_ACCEL_BIAS 100.0 /* m/s^2 */

/* The navigation state a step may leave behind (rins_nav.c: state_valid):
 * beyond these a solution has diverged (or is NaN) and the step is not
 * committed.  Far outside every configured range, so a sane run never
 * touches them: 10 times the configured speed limit, a latitude whose
 * 1 / cos is 5.7e4 (the ENU mechanisation breaks down at the pole), and a
 * height from the deepest trench's tenfold to ten times the configured
 * ceiling. */
#define RINS_LIMIT_STATE_SPEED_M_S (10.0 * RINS_LIMIT_SPEED_M_S)
#define RINS_LIMIT_STATE_LATITUDE_RAD (89.999 * RINS_LIMIT_DEG)
#define RINS_LIMIT_STATE_HEIGHT_MIN_M (-1.0e5)
#define RINS_LIMIT_STATE_HEIGHT_MAX_M 1.0e6

/* Start-up and alignment plan (rins_ins.h). */
#define RINS_LIMIT_COARSE_TIME_MIN_S 10.0
#define RINS_LIMIT_COARSE_TIME_MAX_S 3600.0
#define RINS_LIMIT_FINE_TIME_MAX_S 86400.0
#define RINS_LIMIT_TILT_MAX_RAD 0.5
#define RINS_LIMIT_FILTER_PERIOD_MAX_S 10.0
#define RINS_LIMIT_MEASUREMENT_PERIOD_MAX_S 600.0
#define RINS_LIMIT_BASE_VELOCITY_SIGMA_M_S 100.0
#define RINS_LIMIT_BASE_DISPLACEMENT_SIGMA_M 1000.0
#define RINS_LIMIT_GYRO_NOISE_RAD_SQRT_S 1.0e-2
#define RINS_LIMIT_ACCEL_NOISE_M_S_SQRT_S 1.0
#define RINS_LIMIT_CORRELATION_TIME_MIN_S 1.0
#define RINS_LIMIT_CORRELATION_TIME_MAX_S 1.0e7
/* A period must be this close to a whole number of steps (relative). */
#define RINS_LIMIT_WHOLE_STEPS_TOLERANCE 1.0e-9

/* A raw count beyond +-2^31 cannot come from an int32 sensor word. */
#define RINS_LIMIT_COUNT 2147483648.0

#endif /* RINS_LIMITS_H */
