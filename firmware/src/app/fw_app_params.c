/*
 * fw_app_params.c — the application's MAVLink parameters (rotation scheme,
 * telemetry rates; then the alignment and calibration block of
 * fw_app_params_align.c) and commands (rotation start/stop, navigation
 * reset); see fw_app.h.
 */
#include "fw_app.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fw_internal.h"

/* MAV_RESULT values (the MAVLink common set), without the generated headers:
 * the application logic does not depend on them. */
#define MAV_RESULT_ACCEPTED 0u
#define MAV_RESULT_DENIED 2u
#define MAV_RESULT_UNSUPPORTED 3u
#define MAV_RESULT_FAILED 4u

/* ------------------------------------------------------------- parameters */

typedef enum {
    P_ROT_SCHEME,
    P_ROT_RATE_DPS,
    P_ROT_TURNS,
    P_ROT_DWELL_S,
    P_TEL_ATT_HZ,
    P_TEL_POS_HZ,
    P_TEL_IMU_HZ,
    P_TEL_TT_HZ,
    P_TEL_SYS_HZ,
    P_COUNT
} param_id_t;

static const char *const param_names[P_COUNT] = {
    "ROT_SCHEME",
    "ROT_RATE_DPS",
    "ROT_TURNS",
    "ROT_DWELL_S",
    "TEL_ATT_HZ",
    "TEL_POS_HZ",
    "TEL_IMU_HZ",
    "TEL_TT_HZ",
    "TEL_SYS_HZ",
};

/* The telemetry rate a TEL_* parameter stands for. */
static double *telemetry_rate(fw_telemetry_config_t *t, param_id_t id)
{
    switch (id) {
    case P_TEL_ATT_HZ:
        return &t->attitude_hz;
    case P_TEL_POS_HZ:
        return &t->position_hz;
    case P_TEL_IMU_HZ:
        return &t->imu_hz;
    case P_TEL_TT_HZ:
        return &t->turntable_hz;
    default:
        return &t->status_hz;
    }
}

uint16_t fw_app_param_count(void)
{
    return (uint16_t)((uint16_t)P_COUNT + fw_align_param_count());
}

int fw_app_param_find(const char *name)
{
    int i;
    for (i = 0; i < (int)P_COUNT; ++i) {
        if (strncmp(name, param_names[i], FW_PARAM_NAME_LEN) == 0) {
            return i;
        }
    }
    for (i = 0; i < (int)fw_align_param_count(); ++i) {
        if (strncmp(name, fw_align_param_name((uint16_t)i), FW_PARAM_NAME_LEN) == 0) {
            return (int)P_COUNT + i;
        }
    }
    return -1;
}

int fw_app_param_get(const fw_app_t *app, uint16_t index, char name[FW_PARAM_NAME_LEN + 1], float *value)
{
    const fw_config_t *c = &app->config;
    if (index >= (uint16_t)P_COUNT) {
        const uint16_t own = (uint16_t)(index - (uint16_t)P_COUNT);
        if (own >= fw_align_param_count()) {
            return -1;
        }
        (void)snprintf(name, FW_PARAM_NAME_LEN + 1, "%s", fw_align_param_name(own));
        return fw_align_param_get(app, own, value);
    }
    (void)snprintf(name, FW_PARAM_NAME_LEN + 1, "%s", param_names[index]);
    switch ((param_id_t)index) {
    case P_ROT_SCHEME:
        *value = (float)c->rotation.scheme;
        break;
    case P_ROT_RATE_DPS:
        *value = (float)(c->rotation.rate_rad_s * 180.0 / RINS_PI);
        break;
    case P_ROT_TURNS:
        *value = (float)c->rotation.turns_per_reversal;
        break;
    case P_ROT_DWELL_S:
        *value = (float)c->rotation.dwell_s;
        break;
    case P_TEL_ATT_HZ:
    case P_TEL_POS_HZ:
    case P_TEL_IMU_HZ:
    case P_TEL_TT_HZ:
    case P_TEL_SYS_HZ: {
        fw_telemetry_config_t rates = c->telemetry;
        *value = (float)*telemetry_rate(&rates, (param_id_t)index);
        break;
    }
    default:
        return -1;
    }
    return 0;
}

static int restart_rotation(fw_app_t *app, const rins_rotation_config_t *cfg)
{
    rins_rotation_t fresh;
    const int running = app->rotation.running;
    if (rins_rotation_init(&fresh, cfg) != RINS_OK) {
        return -1;
    }
    app->config.rotation = *cfg;
    app->rotation = fresh;
    /* A rotation stopped by command stays stopped; the new scheme starts
     * when it is started again. */
    rins_rotation_set_running(&app->rotation, running);
    if (!app->started) {
        fw_app_prepare_hello(app);
    }
    return 0;
}

int fw_app_param_set(fw_app_t *app, uint16_t index, float value)
{
    fw_config_t *c = &app->config;
    const double v = (double)value;
    const double max_hz = 1.0 / c->nav.step_s;
    rins_rotation_config_t rot = c->rotation;
    if (!isfinite(v)) {
        return -1;
    }
    if (index >= (uint16_t)P_COUNT) {
        return fw_align_param_set(app, (uint16_t)(index - (uint16_t)P_COUNT), value);
    }
    switch ((param_id_t)index) {
    case P_ROT_SCHEME:
        if (v != floor(v) || v < 0.0 || v > 3.0) {
            return -1;
        }
        rot.scheme = (rins_rotation_scheme_t)(int)v;
        return restart_rotation(app, &rot);
    case P_ROT_RATE_DPS:
        rot.rate_rad_s = v * RINS_PI / 180.0;
        return restart_rotation(app, &rot);
    case P_ROT_TURNS:
        if (v != floor(v) || v < 1.0 || v > 1000.0) {
            return -1;
        }
        rot.turns_per_reversal = (uint32_t)v;
        return restart_rotation(app, &rot);
    case P_ROT_DWELL_S:
        rot.dwell_s = v;
        return restart_rotation(app, &rot);
    case P_TEL_ATT_HZ:
    case P_TEL_POS_HZ:
    case P_TEL_IMU_HZ:
    case P_TEL_TT_HZ:
    case P_TEL_SYS_HZ:
        if (!(v == 0.0 || (v >= FW_TELEMETRY_MIN_HZ && v <= max_hz && v <= FW_TELEMETRY_MAX_HZ))) {
            return -1; /* a tiny rate would be a period beyond any step count */
        }
        *telemetry_rate(&c->telemetry, (param_id_t)index) = v;
        fw_app_refresh_periods(app);
        return 0;
    default:
        return -1;
    }
}

/* --------------------------------------------------------------- commands */

int fw_app_reset_navigation(fw_app_t *app)
{
    rins_solution_t sol;
    double encoder;
    rins_ins_get_solution(&app->ins, &sol);
    encoder = sol.encoder_angle_rad;
    if (encoder > RINS_PI) {
        encoder -= FW_TWO_PI;
    }
    return (fw_app_start_ins(app, encoder) == RINS_OK) ? 0 : -1;
}

uint8_t fw_app_command(fw_app_t *app, uint16_t command, float param1, fw_outbox_t *out)
{
    if (command == FW_CMD_ROTATION) {
        if (param1 != 0.0f && param1 != 1.0f) {
            return MAV_RESULT_DENIED;
        }
        rins_rotation_set_running(&app->rotation, param1 == 1.0f);
        fw_app_text(app, out, FW_SEVERITY_INFO, (param1 == 1.0f) ? "rotation started" : "rotation stopped");
        return MAV_RESULT_ACCEPTED;
    }
    if (command == FW_CMD_NAV_RESET) {
        if (fw_app_reset_navigation(app) != 0) {
            return MAV_RESULT_FAILED;
        }
        fw_app_text(app, out, FW_SEVERITY_NOTICE, "navigation reset");
        return MAV_RESULT_ACCEPTED;
    }
    return MAV_RESULT_UNSUPPORTED;
}
