/*
 * fw_config.c — the firmware's key = value configuration: defaults, one
 * assignment, one line of a configuration text (see fw_config.h).
 */
#include "fw_config.h"

#include "fw_number.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fw_reorder.h"

void fw_config_default(fw_config_t *config)
{
    rins_ins_config_t ins;
    memset(config, 0, sizeof *config);
    rins_ins_config_default(&ins);
    config->nav = ins.nav;
    config->startup = ins.startup;
    config->alignment = ins.alignment;
    config->rotation.scheme = RINS_ROTATION_CONTINUOUS;
    config->rotation.rate_rad_s = 6.0 * (RINS_PI / 180.0);
    config->rotation.turns_per_reversal = 1u;
    config->rotation.n_positions = 2u;
    config->rotation.positions_rad[0] = 0.0;
    config->rotation.positions_rad[1] = RINS_PI;
    config->rotation.dwell_s = 300.0;
    config->telemetry.attitude_hz = 10.0;
    config->telemetry.position_hz = 10.0;
    config->telemetry.imu_hz = 10.0;
    config->telemetry.turntable_hz = 2.0;
    config->telemetry.status_hz = 1.0;
    config->telemetry.alignment_hz = 1.0;
    config->link.imu_timeout_s = 1.0;
    config->link.encoder_stale_steps = 3u;
    config->link.encoder_jump_rad = 0.05;
    config->link.max_gap_steps = 1000u;
    config->link.status_period_s = 1.0;
    config->link.reorder_depth = 64u;
    config->link.reorder_timeout_s = 2.0;
    config->system_id = 1u;
    config->component_id = 1u; /* MAV_COMP_ID_AUTOPILOT1: what a ground station talks to */
}

void fw_config_ins(const fw_config_t *config, rins_ins_config_t *ins)
{
    ins->nav = config->nav;
    ins->startup = config->startup;
    ins->alignment = config->alignment;
}

static int fail(char *error, size_t size, const char *key, const char *what)
{
    if (error != NULL && size > 0u) {
        (void)snprintf(error, size, "%s: %s", key, what);
    }
    return -1;
}

/* One number at p: strtod, or on a target built with FW_CONFIG_EXACT_NUMBERS
 * (the board: newlib's strtod allocates, docs/mcu.md) the exact reader of
 * fw_number.h, which returns strtod's double or refuses (FW_NUMBER_NOT_EXACT). */
static int read_number(const char *p, const char **end, double *v)
{
#ifdef FW_CONFIG_EXACT_NUMBERS
    return fw_number_parse(p, end, v);
#else
    char *e = NULL;
    errno = 0;
    *v = strtod(p, &e);
    *end = e;
    return (e == p || errno == ERANGE) ? FW_NUMBER_NONE : FW_NUMBER_OK;
#endif
}

#define NOT_EXACT "a number this target cannot read exactly (it reads " FW_NUMBER_FORMS ")"

/* Parses up to `max` comma-separated doubles; returns how many, or -1, or
 * FW_NUMBER_NOT_EXACT for a number this target cannot read exactly. */
static int parse_doubles(const char *text, double *out, int max)
{
    int n = 0;
    const char *p = text;
    while (*p != '\0') {
        const char *end = NULL;
        double v = 0.0;
        int status;
        while (*p == ' ' || *p == '\t') {
            ++p;
        }
        if (*p == '\0') {
            break;
        }
        if (n >= max) {
            return -1;
        }
        status = read_number(p, &end, &v);
        if (status != FW_NUMBER_OK) {
            return (status == FW_NUMBER_NOT_EXACT) ? FW_NUMBER_NOT_EXACT : -1;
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
    if (n == FW_NUMBER_NOT_EXACT) {
        return fail(error, size, key, NOT_EXACT);
    }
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
    return fail(error, size, key,
                allow_broadcast ? "expected one number or a comma-separated list of them, one per axis"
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
    double v = 0.0;
    const int n = parse_doubles(value, &v, 1);
    if (n != 1 || !(v == 0.0 || (v >= FW_TELEMETRY_MIN_HZ && v <= FW_TELEMETRY_MAX_HZ))) {
        char what[96];
        if (n == FW_NUMBER_NOT_EXACT) {
            return fail(error, size, key, NOT_EXACT);
        }
        (void)snprintf(what, sizeof what, "expected 0 (off) or a rate in [%g, %g] Hz", FW_TELEMETRY_MIN_HZ,
                       FW_TELEMETRY_MAX_HZ);
        return fail(error, size, key, what);
    }
    *dst = v;
    return 0;
}

/* A word among names[0 .. n): its index in *choice, or -1 naming the key and what is allowed. */
static int choose(const char *key, const char *value, const char *const *names, int n, int *choice,
                  const char *allowed, char *error, size_t size)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (strcmp(value, names[i]) == 0) {
            *choice = i;
            return 0;
        }
    }
    return fail(error, size, key, allowed);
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
    if (strcmp(field, "form") == 0) {
        static const char *const forms[] = {"angles", "matrix"}; /* rins_calibration_form_t order */
        int form;
        if (choose(key, value, forms, 2, &form,
                   "expected 'angles' (alpha/beta, scale factor, misalignment) or "
                   "'matrix' (measurement_matrix)",
                   error, size) != 0) {
            return -1;
        }
        t->form = (rins_calibration_form_t)form;
        return 0;
    }
    if (strcmp(field, "measurement_matrix") == 0) {
        /* K row by row: row i = sensor axis i, column j = s axis j */
        return set_doubles(key, value, &t->measurement_matrix[0][0], 9, 0, error, size);
    }
    return fail(error, size, key, "unknown key (triad keys: alpha_rad, beta_rad, model, lsb, scale_factor_error, "
                                  "misalignment_rad, bias, form, measurement_matrix)");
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
            return fail(error, size, key, (n == FW_NUMBER_NOT_EXACT) ? NOT_EXACT : "expected 1 to 8 comma-separated angles (rad)");
        }
        for (i = 0; i < n; ++i) {
            r->positions_rad[i] = v[i];
        }
        r->n_positions = (uint32_t)n;
        return 0;
    }
    return fail(error, size, key, "unknown key (rotation keys: scheme, rate_rad_s, turns_per_reversal, positions_rad, dwell_s)");
}

/* The plan's scalar fields, by the core's names (rins_status_field). */
static double *plan_scalar(rins_alignment_plan_t *p, const char *field)
{
    if (strcmp(field, "coarse_time_s") == 0) {
        return &p->coarse_time_s;
    }
    if (strcmp(field, "fine_time_s") == 0) {
        return &p->fine_time_s;
    }
    if (strcmp(field, "fine_min_time_s") == 0) {
        return &p->fine_min_time_s;
    }
    if (strcmp(field, "heading_sigma_threshold_rad") == 0) {
        return &p->heading_sigma_threshold_rad;
    }
    if (strcmp(field, "tilt_sigma_threshold_rad") == 0) {
        return &p->tilt_sigma_threshold_rad;
    }
    if (strcmp(field, "filter_period_s") == 0) {
        return &p->filter_period_s;
    }
    if (strcmp(field, "measurement_period_s") == 0) {
        return &p->measurement_period_s;
    }
    if (strcmp(field, "velocity_sigma_mps") == 0) {
        return &p->velocity_sigma_mps;
    }
    if (strcmp(field, "displacement_sigma_m") == 0) {
        return &p->displacement_sigma_m;
    }
    if (strcmp(field, "initial_tilt_sigma_rad") == 0) {
        return &p->initial_tilt_sigma_rad;
    }
    if (strcmp(field, "initial_heading_sigma_rad") == 0) {
        return &p->initial_heading_sigma_rad;
    }
    if (strcmp(field, "correlation_time_s") == 0) {
        return &p->correlation_time_s;
    }
    return NULL;
}

/* alignment.gyro.* / alignment.accel.*: a data-sheet vector, one value or one per sensor axis. */
static double *spec_vector(rins_sensor_spec_t *spec, const char *field, const char *walk, const char *bias,
                           const char *instability)
{
    if (strcmp(field, walk) == 0) {
        return spec->random_walk;
    }
    if (strcmp(field, bias) == 0) {
        return spec->bias_sigma;
    }
    if (strcmp(field, instability) == 0) {
        return spec->bias_instability;
    }
    return NULL;
}

static int set_alignment(rins_alignment_plan_t *p, const char *field, const char *key, const char *value,
                         char *error, size_t size)
{
    double *scalar = plan_scalar(p, field);
    double *vector = NULL;
    if (scalar != NULL) {
        return set_doubles(key, value, scalar, 1, 0, error, size);
    }
    if (strncmp(field, "gyro.", 5) == 0) {
        vector = spec_vector(&p->gyro, field + 5, "random_walk_rad_sqrt_s", "bias_sigma_rad_s", "bias_instability_rad_s");
    } else if (strncmp(field, "accel.", 6) == 0) {
        vector = spec_vector(&p->accel, field + 6, "random_walk_m_s_sqrt_s", "bias_sigma_m_s2", "bias_instability_m_s2");
    }
    if (vector != NULL) {
        return set_doubles(key, value, vector, 3, 1, error, size);
    }
    if (strcmp(field, "after") == 0) {
        static const char *const afters[] = {"free", "damped"}; /* rins_after_align_t order */
        int after;
        if (choose(key, value, afters, 2, &after,
                   "expected 'free' (free inertial) or 'damped' (the filter keeps running)",
                   error, size) != 0) {
            return -1;
        }
        p->after = (rins_after_align_t)after;
        return 0;
    }
    if (strcmp(field, "measurements") == 0) {
        /* index + 1 = the RINS_ALIGN_MEASURE_* bits */
        static const char *const measurements[] = {"velocity", "displacement", "both"};
        int m;
        if (choose(key, value, measurements, 3, &m, "expected 'velocity', 'displacement' or 'both'", error, size) != 0) {
            return -1;
        }
        p->measurements = (uint32_t)(m + 1);
        return 0;
    }
    return fail(error, size, key, "unknown key (see docs/firmware.md for the alignment.* keys)");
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
    if (strncmp(key, "alignment.", 10) == 0) {
        return set_alignment(&config->alignment, key + 10, key, value, error, size);
    }
    if (strcmp(key, "startup") == 0) {
        static const char *const modes[] = {"given", "self-align"}; /* rins_startup_mode_t order */
        int mode;
        if (choose(key, value, modes, 2, &mode,
                   "expected 'given' (attitude from roll_rad, pitch_rad, yaw_rad) or "
                   "'self-align' (alignment.* plan)",
                   error, size) != 0) {
            return -1;
        }
        config->startup = (rins_startup_mode_t)mode;
        return 0;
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
    if (strcmp(key, "telemetry.alignment_hz") == 0) {
        return set_rate_hz(key, value, &config->telemetry.alignment_hz, error, size);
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
            !(config->link.encoder_jump_rad > 0.0 && config->link.encoder_jump_rad <= RINS_PI)) {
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
