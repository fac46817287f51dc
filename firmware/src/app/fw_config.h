/*
 * fw_config.h — the firmware's configuration: a text of `key = value` lines
 * (values comma-separated for vectors; `#` comments), written by `rins hil`
 * from a scenario or by hand.  Doubles are read with strtod, so a value
 * printed with 17 significant digits comes back exact.
 *
 * Pure: the text comes in a line at a time from the platform, which knows
 * where it is kept (the Linux target reads a file: config_file.h).  No heap,
 * no globals; each call is bounded by the length of its text.
 *
 * Keys: the fields of rins_nav_config_t (step_s, gyro.alpha_rad, ...,
 * vertical_mode), the rotation scheme (rotation.scheme, rotation.rate_rad_s,
 * rotation.turns_per_reversal, rotation.positions_rad, rotation.dwell_s),
 * telemetry rates in simulated time (telemetry.attitude_hz, .position_hz,
 * .imu_hz, .turntable_hz, .status_hz) and link supervision (link.* below).
 * docs/firmware.md lists them with their defaults.
 *
 * A problem is one message naming the file, the line and the key, and what
 * is allowed; range checks of navigation fields are the core's
 * (rins_status_field / rins_status_range), done at init.
 */
#ifndef FW_CONFIG_H
#define FW_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include "rins/rins_nav.h"
#include "rins/rins_rotation.h"

typedef struct {
    double attitude_hz;    /**< ATTITUDE, ATTITUDE_QUATERNION */
    double position_hz;    /**< GLOBAL_POSITION_INT, LOCAL_POSITION_NED */
    double imu_hz;         /**< HIGHRES_IMU */
    double turntable_hz;   /**< NAMED_VALUE_FLOAT tt_angle, tt_rate */
    double status_hz;      /**< HEARTBEAT, SYS_STATUS */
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
    rins_rotation_config_t rotation;
    fw_telemetry_config_t telemetry;
    fw_link_config_t link;
    uint8_t system_id;
    uint8_t component_id;
} fw_config_t;

/** Defaults: the core's defaults, continuous rotation at 6 deg/s, 10 Hz
 *  attitude/position/IMU telemetry, 2 Hz turntable, 1 Hz status. */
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
