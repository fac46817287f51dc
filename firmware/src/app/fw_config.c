/*
 * fw_config.c — the firmware's key = value configuration: defaults, one
 * assignment, one line of a configuration text (see fw_config.h).
 */
#include "fw_config.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fw_reorder.h"

#define PI 3.14159265358979323846

void fw_config_default(fw_config_t *config)
{
    memset(config, 0, sizeof *config);
    rins_nav_config_default(&config->nav);
    config->rotation.scheme = RINS_ROTATION_CONTINUOUS;
    config->rotation.rate_rad_s = 6.0 * (PI / 180.0);
    config->rotation.turns_per_reversal = 1u;
    config->rotation.n_positions = 2u;
    config->rotation.positions_rad[0] = 0.0;
    config->rotation.positions_rad[1] = PI;
    config->rotation.dwell_s = 300.0;
    config->telemetry.attitude_hz = 10.0;
    config->telemetry.position_hz = 10.0;
    config->telemetry.imu_hz = 10.0;
    config->telemetry.turntable_hz = 2.0;
    config->telemetry.status_hz = 1.0;
    config->link.imu_timeout_s = 1.0;
    config->link.encoder_stale_steps = 3u;
    config->link.encoder_jump_rad = 0.05;
    config->link.max_gap_steps = 1000u;
    config->link.status_period_s = 1.0;
    config->link.reorder_depth = 64u;
    config->link.reorder_timeout_s = 2.0;
    config->system_id = 1u;
    config->component_id = 200u; /* MAV_COMP_ID_IMU */
}

static int fail(char *error, size_t size, const char *key, const char *what)
{
    if (error != NULL && size > 0u) {
        (void)snprintf(error, size, "%s: %s", key, what);
    }
    return -1;
}

/* Parses up to `max` comma-separated doubles; returns how many, or -1. */
static int parse_doubles(const char *text, double *out, int max)
{
    int n = 0;
    const char *p = text;
    while (*p != '\0') {
        char *end = NULL;
        double v;
        while (*p == ' ' || *p == '\t') {
            ++p;
        }
        if (*p == '\0') {
            break;
        }
        if (n >= max) {
            return -1;
        }
        errno = 0;
        v = strtod(p, &end);
        if (end == p || errno == ERANGE) {
            return -1;
        }
        out[n++] = v;
        p = end;
        while (*p == ' ' || *p == '\t') {
            ++p;
        }
        if (*p == ',') {
            ++p;
        } else if (*p != '\0') {
            return -1;
        }
    }
    return n;
}

static int set_doubles(const char *key, const char *value, double *dst, int count, int allow_broadcast,
                       char *error, size_t size)
{
    double v[9];
    int i;
    const int n = parse_doubles(value, v, 9);
    if (n == count) {
        for (i = 0; i < count; ++i) {
            dst[i] = v[i];
        }
        return 0;
    }
    if (allow_broadcast && n == 1) {
        for (i = 0; i < count; ++i) {
            dst[i] = v[0];
        }
        return 0;
    }
    if (count == 1) {
        return fail(error, size, key, "expected one number");
    }
    return fail(error, size, key, allow_broadcast ? "expected one number or a comma-separated list of them, one per axis"
                                                  : "expected a comma-separated list of numbers");
}

static int set_u32(const char *key, const char *value, uint32_t *dst, uint32_t lo, uint32_t hi, char *error, size_t size)
{
    char *end = NULL;
    unsigned long v;
    errno = 0;
    v = strtoul(value, &end, 10);
    if (end == value || *end != '\0' || errno == ERANGE || v < lo || v > hi) {
        char what[96];
        (void)snprintf(what, sizeof what, "expected an integer in [%lu, %lu]", (unsigned long)lo, (unsigned long)hi);
        return fail(error, size, key, what);
    }
    *dst = (uint32_t)v;
    return 0;
}

static int set_rate_hz(const char *key, const char *value, double *dst, char *error, size_t size)
{
    double v;
    if (parse_doubles(value, &v, 1) != 1 || !(v >= 0.0 && v <= 1000.0)) {
        return fail(error, size, key, "expected a rate in [0, 1000] Hz (0 = off)");
    }
    *dst = v;
    return 0;
}

static int set_triad(rins_triad_config_t *t, const char *field, const char *key, const char *value, char *error,
                     size_t size)
{
    if (strcmp(field, "alpha_rad") == 0) {
        return set_doubles(key, value, t->alpha_rad, 3, 0, error, size);
    }
    if (strcmp(field, "beta_rad") == 0) {
        return set_doubles(key, value, t->beta_rad, 3, 0, error, size);
    }
    if (strcmp(field, "lsb") == 0) {
        return set_doubles(key, value, t->lsb, 3, 1, error, size);
    }
    if (strcmp(field, "scale_factor_error") == 0) {
        return set_doubles(key, value, t->scale_factor_error, 3, 1, error, size);
    }
    if (strcmp(field, "bias") == 0) {
        return set_doubles(key, value, t->bias, 3, 1, error, size);
    }
    if (strcmp(field, "misalignment_rad") == 0) {
        return set_doubles(key, value, &t->misalignment_rad[0][0], 9, 0, error, size);
    }
    if (strcmp(field, "model") == 0) {
        if (strcmp(value, "physical") == 0) {
            t->model = RINS_INSTALLATION_PHYSICAL;
        } else if (strcmp(value, "paper") == 0) {
            t->model = RINS_INSTALLATION_PAPER_EQ5;
        } else {
            return fail(error, size, key, "expected 'physical' or 'paper'");
        }
        return 0;
    }
    return fail(error, size, key, "unknown key (triad keys: alpha_rad, beta_rad, model, lsb, scale_factor_error, misalignment_rad, bias)");
}

static int set_rotation(rins_rotation_config_t *r, const char *field, const char *key, const char *value, char *error,
                        size_t size)
{
    if (strcmp(field, "scheme") == 0) {
        static const char *const names[] = {"none", "continuous", "reversing", "positions"};
        int i;
        for (i = 0; i < 4; ++i) {
            if (strcmp(value, names[i]) == 0) {
                r->scheme = (rins_rotation_scheme_t)i;
                return 0;
            }
        }
        return fail(error, size, key, "expected none, continuous, reversing or positions");
    }
    if (strcmp(field, "rate_rad_s") == 0) {
        return set_doubles(key, value, &r->rate_rad_s, 1, 0, error, size);
    }
    if (strcmp(field, "turns_per_reversal") == 0) {
        return set_u32(key, value, &r->turns_per_reversal, 1u, 1000u, error, size);
    }
    if (strcmp(field, "dwell_s") == 0) {
        return set_doubles(key, value, &r->dwell_s, 1, 0, error, size);
    }
    if (strcmp(field, "positions_rad") == 0) {
        double v[RINS_ROTATION_MAX_POSITIONS];
        const int n = parse_doubles(value, v, RINS_ROTATION_MAX_POSITIONS);
        int i;
        if (n < 1) {
            return fail(error, size, key, "expected 1 to 8 comma-separated angles (rad)");
        }
        for (i = 0; i < n; ++i) {
            r->positions_rad[i] = v[i];
        }
        r->n_positions = (uint32_t)n;
        return 0;
    }
    return fail(error, size, key, "unknown key (rotation keys: scheme, rate_rad_s, turns_per_reversal, positions_rad, dwell_s)");
}

int fw_config_set(fw_config_t *config, const char *key, const char *value, char *error, size_t size)
{
    rins_nav_config_t *n = &config->nav;
    if (strncmp(key, "gyro.", 5) == 0) {
        return set_triad(&n->gyro, key + 5, key, value, error, size);
    }
    if (strncmp(key, "accel.", 6) == 0) {
        return set_triad(&n->accel, key + 6, key, value, error, size);
    }
    if (strncmp(key, "rotation.", 9) == 0) {
        return set_rotation(&config->rotation, key + 9, key, value, error, size);
    }
    if (strcmp(key, "step_s") == 0) {
        return set_doubles(key, value, &n->step_s, 1, 0, error, size);
    }
    if (strcmp(key, "latitude_rad") == 0) {
        return set_doubles(key, value, &n->latitude_rad, 1, 0, error, size);
    }
    if (strcmp(key, "longitude_rad") == 0) {
        return set_doubles(key, value, &n->longitude_rad, 1, 0, error, size);
    }
    if (strcmp(key, "height_m") == 0) {
        return set_doubles(key, value, &n->height_m, 1, 0, error, size);
    }
    if (strcmp(key, "velocity_enu_mps") == 0) {
        return set_doubles(key, value, n->velocity_enu_mps, 3, 0, error, size);
    }
    if (strcmp(key, "roll_rad") == 0) {
        return set_doubles(key, value, &n->roll_rad, 1, 0, error, size);
    }
    if (strcmp(key, "pitch_rad") == 0) {
        return set_doubles(key, value, &n->pitch_rad, 1, 0, error, size);
    }
    if (strcmp(key, "yaw_rad") == 0) {
        return set_doubles(key, value, &n->yaw_rad, 1, 0, error, size);
    }
    if (strcmp(key, "encoder_angle_rad") == 0) {
        return set_doubles(key, value, &n->encoder_angle_rad, 1, 0, error, size);
    }
    if (strcmp(key, "encoder_delay_s") == 0) {
        return set_doubles(key, value, &n->encoder_delay_s, 1, 0, error, size);
    }
    if (strcmp(key, "vertical_mode") == 0) {
        if (strcmp(value, "hold") == 0) {
            n->vertical_mode = RINS_VERTICAL_HOLD;
        } else if (strcmp(value, "free") == 0) {
            n->vertical_mode = RINS_VERTICAL_FREE;
        } else {
            return fail(error, size, key, "expected 'hold' or 'free'");
        }
        return 0;
    }
    if (strcmp(key, "telemetry.attitude_hz") == 0) {
        return set_rate_hz(key, value, &config->telemetry.attitude_hz, error, size);
    }
    if (strcmp(key, "telemetry.position_hz") == 0) {
        return set_rate_hz(key, value, &config->telemetry.position_hz, error, size);
    }
    if (strcmp(key, "telemetry.imu_hz") == 0) {
        return set_rate_hz(key, value, &config->telemetry.imu_hz, error, size);
    }
    if (strcmp(key, "telemetry.turntable_hz") == 0) {
        return set_rate_hz(key, value, &config->telemetry.turntable_hz, error, size);
    }
    if (strcmp(key, "telemetry.status_hz") == 0) {
        return set_rate_hz(key, value, &config->telemetry.status_hz, error, size);
    }
    if (strcmp(key, "link.imu_timeout_s") == 0) {
        if (set_doubles(key, value, &config->link.imu_timeout_s, 1, 0, error, size) != 0 ||
            !(config->link.imu_timeout_s > 0.0 && config->link.imu_timeout_s <= 3600.0)) {
            return fail(error, size, key, "expected a time in (0, 3600] s");
        }
        return 0;
    }
    if (strcmp(key, "link.encoder_stale_steps") == 0) {
        return set_u32(key, value, &config->link.encoder_stale_steps, 1u, 100000u, error, size);
    }
    if (strcmp(key, "link.encoder_jump_rad") == 0) {
        if (set_doubles(key, value, &config->link.encoder_jump_rad, 1, 0, error, size) != 0 ||
            !(config->link.encoder_jump_rad > 0.0 && config->link.encoder_jump_rad <= PI)) {
            return fail(error, size, key, "expected an angle in (0, pi] rad");
        }
        return 0;
    }
    if (strcmp(key, "link.max_gap_steps") == 0) {
        return set_u32(key, value, &config->link.max_gap_steps, 1u, 1000000u, error, size);
    }
    if (strcmp(key, "link.status_period_s") == 0) {
        if (set_doubles(key, value, &config->link.status_period_s, 1, 0, error, size) != 0 ||
            !(config->link.status_period_s > 0.0 && config->link.status_period_s <= 3600.0)) {
            return fail(error, size, key, "expected a period in (0, 3600] s");
        }
        return 0;
    }
    if (strcmp(key, "link.reorder_depth") == 0) {
        return set_u32(key, value, &config->link.reorder_depth, 1u, FW_REORDER_CAPACITY, error, size);
    }
    if (strcmp(key, "link.reorder_timeout_s") == 0) {
        if (set_doubles(key, value, &config->link.reorder_timeout_s, 1, 0, error, size) != 0 ||
            !(config->link.reorder_timeout_s > 0.0 && config->link.reorder_timeout_s <= 60.0)) {
            return fail(error, size, key, "expected a time in (0, 60] s");
        }
        return 0;
    }
    if (strcmp(key, "mavlink.system_id") == 0 || strcmp(key, "mavlink.component_id") == 0) {
        uint32_t v;
        if (set_u32(key, value, &v, 1u, 255u, error, size) != 0) {
            return -1;
        }
        if (key[8] == 's') {
            config->system_id = (uint8_t)v;
        } else {
            config->component_id = (uint8_t)v;
        }
        return 0;
    }
    return fail(error, size, key, "unknown key (see docs/firmware.md for the list)");
}

static char *trim(char *s)
{
    char *end;
    while (*s == ' ' || *s == '\t') {
        ++s;
    }
    end = s + strlen(s);
    while (end > s && (end[-1] == ' ' || end[-1] == '\t' || end[-1] == '\n' || end[-1] == '\r')) {
        *--end = '\0';
    }
    return s;
}

int fw_config_parse_line(fw_config_t *config, char *line, const char *source, unsigned line_no, char *error,
                         size_t error_size)
{
    char *text;
    char *eq;
    char *hash;
    char message[512];
    hash = strchr(line, '#');
    if (hash != NULL) {
        *hash = '\0';
    }
    text = trim(line);
    if (*text == '\0') {
        return 0;
    }
    eq = strchr(text, '=');
    if (eq == NULL) {
        (void)snprintf(error, error_size, "%s:%u: expected 'key = value'", source, line_no);
        return -1;
    }
    *eq = '\0';
    if (fw_config_set(config, trim(text), trim(eq + 1), message, sizeof message) != 0) {
        (void)snprintf(error, error_size, "%s:%u: %s", source, line_no, message);
        return -1;
    }
    return 0;
}
