/*
 * fw_config.h — the firmware's configuration: a text of `key = value` lines
 * (values comma-separated for vectors; `#` comments), written by `rins hil`
 * from a scenario or by hand.  Doubles are read with strtod, so a value
 * printed with 17 significant digits comes back exact; a build with
 * FW_CONFIG_EXACT_NUMBERS (the board, whose strtod would need a heap) reads
 * them with fw_number.h instead: the same doubles, but only in the forms it
 * reads exactly (the ones `rins hil` writes), refusing the others by name.
 *
 * Pure: the text comes in a line at a time from the platform, which knows
 * where it is kept (the Linux target reads a file: config_file.h).  No heap,
 * no globals; each call is bounded by the length of its text.
 *
 * Keys: the fields of rins_nav_config_t (step_s, gyro.alpha_rad, ...,
 * vertical_mode; a triad's calibration in either form: gyro.form = angles
 * with the angle fields, or gyro.form = matrix with gyro.measurement_matrix,
 * 9 values row by row), the start-up of rins_ins_config_t (startup = given |
 * self-align, and every field of the alignment plan under alignment.*, named
 * as the core names them, SI units in the key: alignment.coarse_time_s, ...,
 * alignment.gyro.random_walk_rad_sqrt_s), the rotation scheme
 * (rotation.scheme, rotation.rate_rad_s, rotation.turns_per_reversal,
 * rotation.positions_rad, rotation.dwell_s), telemetry rates in simulated time
 * (telemetry.attitude_hz, .position_hz, .imu_hz, .turntable_hz, .status_hz,
 * .alignment_hz) and link supervision (link.* below).  docs/firmware.md lists
 * them with their defaults.
 *
 * A problem is one message naming the file, the line and the key, and what
 * is allowed; range checks of navigation fields are the core's
 * (rins_status_field / rins_status_range), done at init.
 */
#ifndef FW_CONFIG_H
#define FW_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include "rins/rins_ins.h"
#include "rins/rins_nav.h"
#include "rins/rins_rotation.h"

/** Telemetry rates are 0 (off) or in [FW_TELEMETRY_MIN_HZ, FW_TELEMETRY_MAX_HZ]
 *  (and at most one message per step): the period in steps is then a
 *  well-defined uint32_t for every step the core accepts. */
#define FW_TELEMETRY_MIN_HZ 0.001
#define FW_TELEMETRY_MAX_HZ 1000.0

/** The most simulated time one gap fill may add: link.max_gap_steps * step_s
 *  is at most this (checked at init), so a peer skipping sequence numbers
 *  cannot push the clock far ahead with one frame. */
#define FW_MAX_GAP_TIME_S 3600.0

typedef struct {
    double attitude_hz;    /**< ATTITUDE, ATTITUDE_QUATERNION */
    double position_hz;    /**< GLOBAL_POSITION_INT, LOCAL_POSITION_NED */
    double imu_hz;         /**< HIGHRES_IMU */
    double turntable_hz;   /**< NAMED_VALUE_FLOAT tt_angle, tt_rate */
    double status_hz;      /**< HEARTBEAT, SYS_STATUS */
    double alignment_hz;   /**< ESTIMATOR_STATUS; NAMED_VALUE_FLOAT sigmas and biases when self-aligning */
} fw_telemetry_config_t;

typedef struct {
    double imu_timeout_s;          /**< wall time without an IMU frame that counts as late */
    uint32_t encoder_stale_steps;  /**< encoder readings missed in a row that count as stale */
    double encoder_jump_rad;       /**< largest plausible encoder change per step */
    uint32_t max_gap_steps;        /**< a larger sequence jump resynchronises instead of filling */
    double status_period_s;        /**< FW_STATUS period, simulated time */
    uint32_t reorder_depth;        /**< samples the reorder buffer keeps, 1 .. FW_REORDER_CAPACITY (fw_reorder.h) */
    double reorder_timeout_s;      /**< wall time a sample waits for a missing frame before it is declared missing */
} fw_link_config_t;

typedef struct {
    rins_nav_config_t nav;
    rins_startup_mode_t startup;        /**< GIVEN (default) or SELF_ALIGN (rins_ins.h) */
    rins_alignment_plan_t alignment;    /**< the plan, used by SELF_ALIGN (validated by the core then) */
    rins_rotation_config_t rotation;
    fw_telemetry_config_t telemetry;
    fw_link_config_t link;
    uint8_t system_id;
    uint8_t component_id;
} fw_config_t;

/** The core's configuration of the INS (navigation, start-up, plan) from *config. */
void fw_config_ins(const fw_config_t *config, rins_ins_config_t *ins);

/** Defaults: the core's defaults (rins_ins_config_default: start-up GIVEN,
 *  the default alignment plan), continuous rotation at 6 deg/s, 10 Hz
 *  attitude/position/IMU telemetry, 2 Hz turntable, 1 Hz status and alignment. */
void fw_config_default(fw_config_t *config);

/**
 * Applies one `key = value` assignment (also used for command-line
 * -s KEY=VALUE).  Returns 0, or -1 with "key: problem" (what is allowed) in
 * error[0 .. error_size); the configuration is then unchanged, apart from
 * the elements of a list parsed before the problem was found.
 */
int fw_config_set(fw_config_t *config, const char *key, const char *value, char *error, size_t error_size);

/**
 * Applies line number line_no of the configuration text called source (a
 * file name, for messages): a `#` starts a comment, blank lines are
 * skipped, anything else must be `key = value` (spaces and tabs around both
 * are trimmed, as is a trailing CR/LF).  The line is modified in place.
 * Returns 0, or -1 with "source:line_no: problem" in error[0 .. error_size).
 */
int fw_config_parse_line(fw_config_t *config, char *line, const char *source, unsigned line_no, char *error,
                         size_t error_size);

#endif /* FW_CONFIG_H */
