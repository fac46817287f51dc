/*
 * rins_nav.h — the navigation core of a single-axis rotating SINS with
 * non-orthogonal sensors.  Pure computation: no I/O, no heap, no globals;
 * all state lives in a rins_nav_t the caller owns.
 *
 * Per fixed step the core
 *   1. compensates the raw counts of both triads into s-frame increments
 *      (rins_compensation.h: installation matrix, Eq. 5; error model, Eq. 1),
 *   2. mechanises in the IMU's own rotating frame s (attitude C_s_n by
 *      rotation vector with coning compensation; velocity with rotation and
 *      sculling compensation, gravity and Coriolis; latitude, longitude and
 *      height on WGS-84), so the turntable's motion is seen by the gyros like
 *      any other rotation and never enters the navigation equations,
 *   3. keeps the turntable encoder angle, brought to the IMU sample time, for
 *      the modulation compensation of the output: C_b_n = C_s_n (C_s_b)^T,
 *      with C_s_b the rotation by the encoder angle about the yaw axis.
 *
 * Frames (docs/frames.md): n = ENU, b = RFU (x right, y forward, z up),
 * s = b turned by the encoder angle theta about z (counter-clockwise seen
 * from above), so C_b_s = frame rotation about z by theta.
 *
 * Usage:
 *     rins_nav_config_t cfg;  rins_nav_config_default(&cfg);  ...set fields...
 *     rins_nav_t nav;  int rc = rins_nav_init(&nav, &cfg);   // rc < 0: bad field
 *     for each sample:  rins_nav_step(&nav, &sample);        // never fails fatally
 *     rins_solution_t sol;  rins_nav_get_solution(&nav, &sol);
 */
#ifndef RINS_NAV_H
#define RINS_NAV_H

#include <stdint.h>

#include "rins/rins_compensation.h"
#include "rins/rins_earth.h"
#include "rins/rins_math.h"
#include "rins/rins_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Vertical channel.  A ship at sea holds a reference height (the vertical
 *  channel of a pure INS is unstable); FREE integrates it. */
typedef enum {
    RINS_VERTICAL_HOLD = 0,
    RINS_VERTICAL_FREE = 1
} rins_vertical_mode_t;

/** Health bits of rins_solution_t.health. */
#define RINS_HEALTH_IMU_SAMPLE_REJECTED 0x01u /**< the last IMU sample was not finite or out of range */
#define RINS_HEALTH_ENCODER_INVALID 0x02u     /**< the last encoder angle was not finite or beyond +-2 pi */
#define RINS_HEALTH_VERTICAL_FREE 0x04u       /**< the vertical channel is free (informational) */
#define RINS_HEALTH_STATE_INVALID 0x08u       /**< the last step would have left a NaN or diverged state: it was
                                                   not committed, the last valid state is kept */

/** Everything the core needs at init.  SI units, radians. */
typedef struct {
    double step_s;                       /**< fixed step, [1e-4, 1] s */
    rins_triad_config_t gyro;            /**< gyro triad: increments in rad */
    rins_triad_config_t accel;           /**< accelerometer triad: increments in m/s */
    double latitude_rad;                 /**< initial geodetic latitude, |.| <= 89.9 deg */
    double longitude_rad;                /**< initial longitude, |.| <= 2 pi */
    double height_m;                     /**< initial ellipsoidal height, [-12000, 100000] m; held here in HOLD mode */
    double velocity_enu_mps[3];          /**< initial velocity (east, north, up), |.| <= 2000 m/s */
    double roll_rad;                     /**< initial vehicle roll (aerospace), |.| <= pi */
    double pitch_rad;                    /**< initial vehicle pitch, |.| <= pi/2 */
    double yaw_rad;                      /**< initial vehicle yaw = heading clockwise from north, |.| <= 2 pi */
    double encoder_angle_rad;            /**< encoder angle at the initial instant, |.| <= 2 pi */
    double encoder_delay_s;              /**< the encoder angle of a sample was latched this long before the IMU sample time, (-step, step) */
    rins_vertical_mode_t vertical_mode;  /**< HOLD (default) or FREE */
} rins_nav_config_t;

/** One fixed step of input. */
typedef struct {
    double gyro_counts[3];     /**< raw counts of gyro axes 1..3 over the step (integers carried in doubles) */
    double accel_counts[3];    /**< raw counts of accelerometer axes 1..3 over the step */
    double encoder_angle_rad;  /**< turntable encoder angle in [-2 pi, 2 pi], latched encoder_delay_s before the step's end; NaN if none */
} rins_imu_sample_t;

/** The navigation solution after the last step. */
typedef struct {
    double time_s;                  /**< step count * step (the firmware's clock) */
    double latitude_rad;
    double longitude_rad;           /**< wrapped to (-pi, pi] */
    double height_m;
    double velocity_enu_mps[3];
    double q_s_n[4];                /**< IMU attitude quaternion (w, x, y, z), s -> n (ENU) */
    double q_b_n[4];                /**< vehicle attitude quaternion, b (RFU) -> n (ENU) */
    double roll_rad;                /**< vehicle Euler angles (aerospace), from C_b_n */
    double pitch_rad;
    double yaw_rad;                 /**< heading clockwise from north, (-pi, pi] */
    double encoder_angle_rad;       /**< encoder angle at the step's end, wrapped to [0, 2 pi) */
    double encoder_rate_rad_s;      /**< turntable rate from the last two encoder readings */
    double omega_is_s_rad_s[3];     /**< last compensated angular rate in s (increment / step) */
    double f_s_m_s2[3];             /**< last compensated specific force in s (increment / step) */
    uint32_t health;                /**< RINS_HEALTH_* bits */
    uint32_t reserved;
    uint64_t steps;                 /**< steps taken since init */
    uint64_t samples_rejected;      /**< IMU samples rejected (not finite / out of range) */
    uint64_t encoder_rejected;      /**< encoder angles rejected (not finite or beyond +-2 pi) */
} rins_solution_t;

/** Navigation state.  The fields are the core's; read them through
 *  rins_nav_get_solution(), never write them. */
typedef struct {
    /* set at init */
    rins_triad_t gyro;
    rins_triad_t accel;
    double step_s;
    double encoder_delay_fraction;    /**< encoder_delay_s / step_s */
    rins_vertical_mode_t vertical_mode;
    double reference_height_m;
    int initialised;
    int config_error_index;           /**< axis index of the last init error, or -1 */
    /* navigation state at the end of the last step */
    rins_quat_t q_s_n;
    rins_vec3_t velocity_n;
    rins_vec3_t velocity_n_previous;  /**< one step older, for mid-interval extrapolation */
    double latitude_rad;
    double longitude_rad;             /**< wrapped to (-pi, pi] every step */
    double height_m;
    double latitude_step_previous_rad;
    double height_step_previous_m;
    /* sin and cos of the last mid-interval latitude, carried from step to
     * step (rins_nav.c: latitude_sincos) */
    double latitude_mid_rad;
    double sin_latitude_mid;
    double cos_latitude_mid;
    uint32_t latitude_mid_steps;      /**< steps since sin/cos were computed afresh */
    rins_vec3_t dtheta_previous_s;    /**< last compensated increments, for coning and sculling */
    rins_vec3_t dv_previous_s;
    /* modulation: encoder angle at the IMU sample time */
    double encoder_angle_rad;
    double encoder_raw_previous_rad;
    double encoder_rate_step_rad;     /**< last encoder change per step (wrapped) */
    /* bookkeeping */
    uint32_t health;
    uint64_t steps;
    uint64_t samples_rejected;
    uint64_t encoder_rejected;
    uint64_t states_rejected;         /**< steps whose result was not a valid state (RINS_ERR_STATE_INVALID) */
} rins_nav_t;

/** Fills *config with the paper's case: 100 Hz, orthogonal triads (Table 1
 *  row 7), perfect calibration, latitude 30 deg, longitude 110 deg, roll 5,
 *  pitch 0, yaw 5 deg, at rest, encoder 0, vertical channel held. */
void rins_nav_config_default(rins_nav_config_t *config);

/**
 * Validates the configuration and initialises the state.  Returns RINS_OK,
 * or the negative code of the first invalid field (rins_status_field() names
 * it, rins_status_range() gives the accepted range; nav->config_error_index
 * the axis for per-axis fields).  On error *nav is not usable.
 */
int rins_nav_init(rins_nav_t *nav, const rins_nav_config_t *config);

/**
 * One fixed step.  Returns RINS_OK; or, still having stepped:
 *   RINS_ERR_SAMPLE_NOT_FINITE / RINS_ERR_SAMPLE_OUT_OF_RANGE: a count was
 *     NaN, infinite or beyond +-2^31; the step used the previous step's
 *     compensated increments instead (zero-order hold) and counted it;
 *   RINS_ERR_ENCODER_NOT_FINITE / RINS_ERR_ENCODER_OUT_OF_RANGE: the encoder
 *     angle was NaN, infinite or beyond +-2 pi; it was extrapolated instead;
 *   RINS_ERR_STATE_INVALID: the step's result would have been NaN, infinite
 *     or diverged (speed beyond 20000 m/s, latitude beyond 89.999 deg, height
 *     outside [-1e5, 1e6] m): it was not committed, the state is the last
 *     valid one, RINS_HEALTH_STATE_INVALID is set until a step succeeds
 *     (checked every step with a few comparisons; the caller decides whether
 *     to re-initialise);
 * or RINS_ERR_NULL_ARGUMENT / RINS_ERR_NOT_INITIALISED without stepping.
 */
int rins_nav_step(rins_nav_t *nav, const rins_imu_sample_t *sample);

/** Axis index (0..2) of the field named by the last failed rins_nav_init(),
 *  or -1 when the field is not per axis (or init succeeded). */
int rins_nav_config_error_index(const rins_nav_t *nav);

/** Writes the solution after the last step into *solution. */
void rins_nav_get_solution(const rins_nav_t *nav, rins_solution_t *solution);

/** Attitude increment of one step by rotation vector with the
 *  one-plus-previous-sample coning correction (exposed for testing):
 *  q_s_n(k) = q(-zeta) (x) q_s_n(k-1) (x) q(dtheta + dtheta_prev x dtheta / 12),
 *  zeta = omega_in_n * step (the n-frame's own rotation over the step). */
rins_quat_t rins_nav_attitude_update(rins_quat_t q_s_n, rins_vec3_t dtheta_previous,
                                     rins_vec3_t dtheta, rins_vec3_t zeta);

/* ------------------------------------------------------------------------
 * Alignment support.  The start-up layer (rins_ins.h) sets and corrects the
 * navigation state through these three functions; nothing else writes it.
 */

/**
 * Replaces the IMU attitude, the velocity (ENU) and the position, e.g. with
 * what a coarse alignment found.  The step count, the encoder tracking and
 * the previous increments (coning, sculling, hold value) stay as they are; the
 * mid-interval extrapolation restarts from the new state.  In HOLD mode the
 * vertical velocity stays 0 and the height at the reference.  Returns RINS_OK,
 * or RINS_ERR_LATITUDE / RINS_ERR_LONGITUDE / RINS_ERR_HEIGHT /
 * RINS_ERR_VELOCITY (same ranges as the configuration) or
 * RINS_ERR_STATE_INVALID (q_s_n not finite, or of squared norm outside
 * [1e-6, 1e6]) without changing *nav.
 */
int rins_nav_set_state(rins_nav_t *nav, rins_quat_t q_s_n, rins_vec3_t velocity_enu_mps, double latitude_rad,
                       double longitude_rad, double height_m);

/**
 * Closed-loop feedback of an error-state estimate, with the error conventions
 * of docs/frames.md: attitude error phi in n with C_est = (I - [phi x]) C_true,
 * velocity error dv = v_est - v_true (ENU), position error dp = p_est - p_true
 * in metres east, north, up.  Afterwards
 *     q_s_n <- q(phi) (x) q_s_n,   v <- v - dv,   (lat, lon, h) <- (lat, lon, h) - dp,
 * the vertical components only in FREE mode (HOLD keeps v_up = 0 and the
 * reference height).  Small corrections (|phi| << 1) are what it is for.
 * Returns RINS_OK, or RINS_ERR_STATE_INVALID without changing the state
 * when the corrected state would not be valid (a NaN or diverged estimate;
 * the ranges of rins_nav_step), setting RINS_HEALTH_STATE_INVALID.
 */
int rins_nav_correct(rins_nav_t *nav, rins_vec3_t attitude_error_n_rad, rins_vec3_t velocity_error_enu_mps,
                     rins_vec3_t position_error_enu_m);

/**
 * Adds estimated residual biases, in s (gyro rad/s, accelerometer m/s^2), to
 * the compensation: every later compensated increment is the old one minus
 * bias * step_s.  Estimates are cumulative: call it with each new increment.
 */
void rins_nav_correct_biases(rins_nav_t *nav, rins_vec3_t gyro_bias_s_rad_s, rins_vec3_t accel_bias_s_m_s2);

/** Size in bytes of the structs, so bindings can check their mirror of them. */
uint32_t rins_nav_sizeof_config(void);
uint32_t rins_nav_sizeof_state(void);
uint32_t rins_nav_sizeof_solution(void);

#ifdef __cplusplus
}
#endif

#endif /* RINS_NAV_H */
