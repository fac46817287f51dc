/*
 * rins_ins.h — the INS around the navigation core: start-up modes and the
 * alignment state machine.  Pure computation like rins_nav.h; all state in a
 * rins_ins_t the caller owns (about 4 kB: sizeof reported by make mcu's
 * caller and rins_ins_sizeof_state()).
 *
 * Start-up modes:
 *   GIVEN       the initial attitude is the configuration's roll, pitch, yaw
 *               (today's and the paper's experiment); the core navigates
 *               from the first step (phase NAV).
 *   SELF_ALIGN  the system knows only where it is (the configuration's
 *               latitude, longitude, height; a base with no net motion:
 *               stationary, or a ship at anchor) and finds its attitude:
 *       COARSE  inertial-frame alignment (rins_coarse.h): apparent gravity
 *               in the inertial frame over coarse_time_s, from any heading,
 *               robust to sway and to the turning table; the provisional
 *               attitude is written into the navigation state every epoch
 *               (1 s), so the solution converges visibly.
 *       FINE    the error-state Kalman filter (rins_kf.h) on zero-velocity
 *               and/or zero-displacement measurements, with the turntable in
 *               the model so the horizontal biases become observable; every
 *               filter period the estimate is fed back (attitude, velocity,
 *               position, and the biases into the compensation).
 *       NAV     free inertial (the filter stops, the estimated biases stay in
 *               the compensation; the paper's case), or damped (the filter
 *               keeps running on the same measurements).
 *
 * Transitions (documented criteria, checked at the end of each filter period
 * for FINE, at every step for COARSE):
 *   COARSE -> FINE  after coarse_time_s; if fine_time_s is 0, straight to NAV.
 *   FINE -> NAV     after fine_time_s (flag FINE_TIMEOUT when thresholds were
 *                   set and not met); or earlier, once fine_min_time_s has
 *                   passed and every threshold that is set (> 0) is met:
 *                   heading sigma <= heading_sigma_threshold_rad and both
 *                   tilt sigmas <= tilt_sigma_threshold_rad (flag
 *                   THRESHOLDS_MET).
 *
 * Usage:
 *     rins_ins_config_t cfg;  rins_ins_config_default(&cfg);  cfg.startup = RINS_STARTUP_SELF_ALIGN; ...
 *     rins_ins_t ins;  int rc = rins_ins_init(&ins, &cfg);    // rc < 0: bad field (rins_status_field)
 *     for each sample:  rins_ins_step(&ins, &sample);           // as rins_nav_step
 *     rins_ins_get_solution(&ins, &sol);  rins_ins_get_status(&ins, &status);
 */
#ifndef RINS_INS_H
#define RINS_INS_H

#include <stdint.h>

#include "rins/rins_coarse.h"
#include "rins/rins_kf.h"
#include "rins/rins_nav.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    RINS_STARTUP_GIVEN_ATTITUDE = 0,
    RINS_STARTUP_SELF_ALIGN = 1
} rins_startup_mode_t;

/** What follows the alignment. */
typedef enum {
    RINS_AFTER_ALIGN_FREE_INERTIAL = 0,
    RINS_AFTER_ALIGN_DAMPED = 1
} rins_after_align_t;

typedef enum {
    RINS_PHASE_COARSE = 0,
    RINS_PHASE_FINE = 1,
    RINS_PHASE_NAV = 2
} rins_ins_phase_t;

/** Bits of rins_alignment_plan_t.measurements. */
#define RINS_ALIGN_MEASURE_VELOCITY 1u      /**< zero velocity (ZUPT): a stationary base */
#define RINS_ALIGN_MEASURE_DISPLACEMENT 2u  /**< zero displacement from the configured position: a moored base */

/** Bits of rins_ins_status_t.flags. */
#define RINS_ALIGN_FLAG_SELF_ALIGN 0x01u      /**< start-up mode SELF_ALIGN */
#define RINS_ALIGN_FLAG_FILTER_RUNNING 0x02u  /**< the Kalman filter runs (FINE, or NAV damped) */
#define RINS_ALIGN_FLAG_THRESHOLDS_MET 0x04u  /**< FINE ended on the covariance thresholds */
#define RINS_ALIGN_FLAG_FINE_TIMEOUT 0x08u    /**< FINE ended at fine_time_s with a threshold not met */
#define RINS_ALIGN_FLAG_COARSE_FAILED 0x10u   /**< the coarse solution was degenerate (attitude kept) */
#define RINS_ALIGN_FLAG_UPDATE_REJECTED 0x20u /**< a filter update was rejected (counted) */

/** Data-sheet errors of one triad, per sensor axis (they are mapped into s
 *  through the installation, so a non-orthogonal triad's noise and bias are
 *  correlated between the s axes as they physically are). */
typedef struct {
    double random_walk[3];      /**< angle (rad/sqrt(s)) or velocity (m/s/sqrt(s)) random walk, > 0 */
    double bias_sigma[3];       /**< turn-on bias uncertainty, rad/s or m/s^2, > 0 */
    double bias_instability[3]; /**< Gauss-Markov sigma of the in-run bias, >= 0 (modelled as a random
                                     walk of density 2 sigma^2 / correlation_time) */
} rins_sensor_spec_t;

/** The self-alignment plan.  SI units. */
typedef struct {
    double coarse_time_s;               /**< [10, 3600] s */
    double fine_time_s;                 /**< longest FINE, [0, 86400] s (0: coarse only) */
    double fine_min_time_s;             /**< shortest FINE, [0, fine_time_s] s */
    double heading_sigma_threshold_rad; /**< [0, 0.5] rad, 0: not a criterion */
    double tilt_sigma_threshold_rad;    /**< [0, 0.5] rad, 0: not a criterion */
    rins_after_align_t after;           /**< FREE_INERTIAL or DAMPED */
    double filter_period_s;             /**< covariance propagation, [step_s, 10] s, whole steps */
    double measurement_period_s;        /**< updates, [filter_period_s, 600] s, whole filter periods */
    uint32_t measurements;              /**< RINS_ALIGN_MEASURE_* bits, 1..3 */
    double velocity_sigma_mps;          /**< the base's true velocity about 0 (ZUPT noise, initial sigma), (0, 100] */
    double displacement_sigma_m;        /**< the base's true displacement about the configured position, (0, 1000] */
    double initial_tilt_sigma_rad;      /**< uncertainty of the coarse tilt, (0, 0.5] */
    double initial_heading_sigma_rad;   /**< uncertainty of the coarse heading, (0, 0.5] */
    rins_sensor_spec_t gyro;
    rins_sensor_spec_t accel;
    double correlation_time_s;          /**< of the bias instability, [1, 1e7] s */
} rins_alignment_plan_t;

/** Everything the INS needs at init. */
typedef struct {
    rins_nav_config_t nav;              /**< GIVEN: the whole initial state; SELF_ALIGN: attitude ignored */
    rins_startup_mode_t startup;
    rins_alignment_plan_t alignment;    /**< SELF_ALIGN only (validated then) */
} rins_ins_config_t;

/** Alignment status, for telemetry (HEARTBEAT CALIBRATING/ACTIVE,
 *  ESTIMATOR_STATUS, ...).  Sigmas are NaN where nothing was estimated. */
typedef struct {
    uint32_t phase;                      /**< rins_ins_phase_t */
    uint32_t flags;                      /**< RINS_ALIGN_FLAG_* */
    double phase_time_s;                 /**< time spent in the current phase */
    double time_to_nav_s;                /**< time NAV began (0 for GIVEN), NaN before */
    double attitude_sigma_rad[3];        /**< IMU attitude error sigmas, ENU (phi_E, phi_N tilts, phi_U heading) */
    double heading_sigma_rad;            /**< = attitude_sigma_rad[2] */
    double tilt_sigma_rad;               /**< the larger of the two tilt sigmas */
    double velocity_sigma_mps[3];
    double position_sigma_m[3];
    double gyro_bias_sigma_rad_s[3];     /**< s frame */
    double accel_bias_sigma_m_s2[3];
    double gyro_bias_estimate_rad_s[3];  /**< s frame: the total fed into the compensation */
    double accel_bias_estimate_m_s2[3];
    double attitude_covariance_rad2[3][3];
    uint64_t filter_updates;
    uint64_t filter_updates_rejected;
    /* Normalised innovations of the last measurement epoch, |z - x| / sqrt(P + r)
     * before each scalar update, the largest of the group (what an innovation
     * gate would test; the filter has none); NaN for a group not measured. */
    double velocity_innovation_sigmas;            /**< zero velocity, E N U */
    double position_horizontal_innovation_sigmas; /**< zero displacement, E N */
    double position_vertical_innovation_sigmas;   /**< zero displacement, U */
} rins_ins_status_t;

/** INS state.  Fields are the INS's; read them through the functions below. */
typedef struct {
    rins_nav_t nav;
    rins_coarse_t coarse;
    rins_kf_t kf;
    rins_startup_mode_t startup;
    rins_alignment_plan_t plan;
    rins_ins_phase_t phase;
    uint32_t flags;
    uint64_t coarse_steps;              /**< COARSE length in steps */
    uint64_t fine_steps;                /**< longest FINE in steps */
    uint64_t fine_min_steps;
    uint32_t steps_per_filter;
    uint32_t filters_per_measurement;
    uint32_t step_in_filter;
    uint32_t filter_in_measurement;
    uint64_t phase_start_step;
    uint64_t nav_start_step;
    double latitude_rad;                /**< the configured position: the base's mean */
    double longitude_rad;
    double height_m;
    rins_earth_t earth;                 /**< at the last filter period */
    double aux_velocity_up_mps;         /**< HOLD: the filter's own vertical channel */
    double aux_height_m;                /**< HOLD: its height above the configured one */
    rins_mat3_t gyro_axes_to_s;         /**< sensor-axis errors into s (installation, calibration) */
    rins_mat3_t accel_axes_to_s;
    rins_vec3_t gyro_bias_estimate_s;
    rins_vec3_t accel_bias_estimate_s;
    double innovation_sigmas[3];        /**< last epoch: velocity, horizontal position, vertical position */
    int filter_started;
    int initialised;
    int config_error_index;
} rins_ins_t;

/** rins_nav_config_default, start-up GIVEN, and a plan of 2 min coarse,
 *  10 min fine, free inertial after, 1 s filter period, zero-velocity
 *  updates, the paper's sensor errors as the data sheet. */
void rins_ins_config_default(rins_ins_config_t *config);

/** Validates and initialises.  Returns RINS_OK or the negative code of the
 *  first invalid field (navigation fields as rins_nav_init; RINS_ERR_STARTUP_MODE,
 *  RINS_ERR_ALIGN_*); rins_ins_config_error_index() gives the axis. */
int rins_ins_init(rins_ins_t *ins, const rins_ins_config_t *config);

/** One fixed step; returns what rins_nav_step returned. */
int rins_ins_step(rins_ins_t *ins, const rins_imu_sample_t *sample);

/** The navigation solution (rins_nav_get_solution of the inner core). */
void rins_ins_get_solution(const rins_ins_t *ins, rins_solution_t *solution);

/** The alignment status after the last step. */
void rins_ins_get_status(const rins_ins_t *ins, rins_ins_status_t *status);

/** The phase after the last step (rins_ins_phase_t): cheap, for a caller that
 *  watches for transitions every step. */
uint32_t rins_ins_get_phase(const rins_ins_t *ins);

/** Validates an alignment plan for a step of step_s seconds as rins_ins_init
 *  does in SELF_ALIGN (same codes and ranges), without initialising anything;
 *  bad_index (may be NULL) receives the axis of a per-axis field or -1. */
int rins_ins_check_plan(const rins_alignment_plan_t *plan, double step_s, int *bad_index);

/** Changes the end-of-FINE criteria of an initialised INS (e.g. from a ground
 *  station while it aligns): fine_time_s, fine_min_time_s and the two sigma
 *  thresholds, validated with the rest of the plan (same codes and ranges as
 *  rins_ins_init).  In FINE they apply at the next filter period's check (a
 *  fine time already passed ends FINE there); in COARSE at its end; in NAV
 *  they are only kept in the plan.  Returns RINS_OK (the plan changed) or the
 *  code of the first invalid field (nothing changed). */
int rins_ins_set_fine_criteria(rins_ins_t *ins, double fine_time_s, double fine_min_time_s,
                               double heading_sigma_threshold_rad, double tilt_sigma_threshold_rad);

/** Axis (0..2) of the last failed init's per-axis field, or -1. */
int rins_ins_config_error_index(const rins_ins_t *ins);

uint32_t rins_ins_sizeof_config(void);
uint32_t rins_ins_sizeof_state(void);
uint32_t rins_ins_sizeof_status(void);

#ifdef __cplusplus
}
#endif

#endif /* RINS_INS_H */
