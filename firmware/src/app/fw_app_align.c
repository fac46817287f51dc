/*
 * fw_app_align.c — the INS inside the application: starting it from the
 * configuration, configuration errors in the core's words, the HEARTBEAT
 * state, a STATUSTEXT at every alignment transition and the alignment
 * telemetry in MAVLink's units (fw_app.h, fw_internal.h; docs/alignment.md).
 */
#include "fw_app.h"

#include <math.h>
#include <stdio.h>

#include "fw_internal.h"

/* ------------------------------------------------------------- start-up */

int fw_app_start_ins(fw_app_t *app, double encoder_angle_rad)
{
    rins_ins_config_t config;
    fw_config_ins(&app->config, &config);
    config.nav.encoder_angle_rad = encoder_angle_rad;
    app->announced_phase = FW_PHASE_NONE;
    app->innovation_warned = 0;
    return rins_ins_init(&app->ins, &config);
}

void fw_app_describe_config_error(const fw_app_t *app, int code, char *error, size_t size)
{
    const int index = rins_ins_config_error_index(&app->ins);
    const int gyro = (code == RINS_ERR_GYRO_MATRIX_CONDITION || code == RINS_ERR_GYRO_SINGULAR);
    const int accel = (code == RINS_ERR_ACCEL_MATRIX_CONDITION || code == RINS_ERR_ACCEL_SINGULAR);
    if (gyro || accel) {
        /* The matrix the core refused, with the number it refused it for. */
        rins_mat3_t k;
        double kappa = (double)INFINITY;
        if (rins_triad_sensor_matrix(gyro ? &app->config.nav.gyro : &app->config.nav.accel, &k) == 0) {
            kappa = rins_mat3_condition_number(&k);
        }
        (void)snprintf(error, size, "%s: ill-conditioned, condition number %.4g; allowed: %s", rins_status_field(code),
                       kappa, rins_status_range(code));
    } else if (index >= 0) {
        (void)snprintf(error, size, "%s[%d]: out of range; allowed: %s", rins_status_field(code), index,
                       rins_status_range(code));
    } else {
        (void)snprintf(error, size, "%s: out of range; allowed: %s", rins_status_field(code), rins_status_range(code));
    }
}

/* --------------------------------------------------------------- status */

uint8_t fw_app_system_status(const fw_app_t *app, int healthy)
{
    if (!healthy) {
        return FW_STATE_CRITICAL;
    }
    if (app->counters.frames_sent == 0u) {
        return FW_STATE_BOOT;
    }
    if (!app->started || app->ended) {
        return FW_STATE_STANDBY;
    }
    if (rins_ins_get_phase(&app->ins) != (uint32_t)RINS_PHASE_NAV) {
        return FW_STATE_CALIBRATING;
    }
    return FW_STATE_ACTIVE;
}

/* -------------------------------------------------------- transitions */

static const char *end_of_fine(uint32_t flags)
{
    if ((flags & RINS_ALIGN_FLAG_THRESHOLDS_MET) != 0u) {
        return "thresholds met";
    }
    if ((flags & RINS_ALIGN_FLAG_FINE_TIMEOUT) != 0u) {
        return "fine time-out";
    }
    return "fine time";
}

static void announce(fw_app_t *app, fw_outbox_t *out, const rins_ins_status_t *st, double time_s)
{
    char text[2 * FW_TEXT_LEN]; /* the texts fit FW_TEXT_LEN for sane numbers */
    const rins_alignment_plan_t *plan = &app->config.alignment;
    const double heading_arcsec = st->heading_sigma_rad * FW_ARCSEC_PER_RAD;
    switch (st->phase) {
    case RINS_PHASE_COARSE:
        (void)snprintf(text, sizeof text, "align COARSE %.0f s, then FINE <= %.0f s", plan->coarse_time_s,
                       plan->fine_time_s);
        fw_app_text(app, out, FW_SEVERITY_INFO, text);
        break;
    case RINS_PHASE_FINE:
        (void)snprintf(text, sizeof text, "align FINE at %.1f s: hdg sigma %.4g arcsec", time_s, heading_arcsec);
        fw_app_text(app, out, FW_SEVERITY_INFO, text);
        break;
    default:
        if (isnan(st->heading_sigma_rad)) {
            (void)snprintf(text, sizeof text, "align NAV at %.1f s: coarse only, no sigma", time_s);
            fw_app_text(app, out, FW_SEVERITY_NOTICE, text);
            break;
        }
        (void)snprintf(text, sizeof text, "align NAV at %.1f s: hdg sigma %.4g arcsec", time_s, heading_arcsec);
        fw_app_text(app, out, FW_SEVERITY_NOTICE, text);
        (void)snprintf(text, sizeof text, "align tilt sigma %.4g arcsec, %s", st->tilt_sigma_rad * FW_ARCSEC_PER_RAD,
                       end_of_fine(st->flags));
        fw_app_text(app, out, ((st->flags & RINS_ALIGN_FLAG_FINE_TIMEOUT) != 0u) ? FW_SEVERITY_WARNING : FW_SEVERITY_NOTICE,
                    text);
        if ((st->flags & RINS_ALIGN_FLAG_FILTER_RUNNING) != 0u) {
            fw_app_text(app, out, FW_SEVERITY_INFO, "align: damped, the filter keeps running");
        }
        break;
    }
    if (st->phase != RINS_PHASE_COARSE && (st->flags & RINS_ALIGN_FLAG_COARSE_FAILED) != 0u &&
        app->announced_phase == (uint32_t)RINS_PHASE_COARSE) {
        fw_app_text(app, out, FW_SEVERITY_WARNING, "align: coarse solution degenerate, attitude kept");
    }
}

void fw_app_alignment_step(fw_app_t *app, fw_outbox_t *out)
{
    const uint32_t phase = rins_ins_get_phase(&app->ins);
    rins_ins_status_t st;
    rins_solution_t sol;
    if (phase == app->announced_phase) {
        return;
    }
    rins_ins_get_status(&app->ins, &st);
    if ((st.flags & RINS_ALIGN_FLAG_SELF_ALIGN) != 0u) {
        rins_ins_get_solution(&app->ins, &sol);
        announce(app, out, &st, sol.time_s);
    }
    app->announced_phase = phase;
}

/* ------------------------------------------------------------ telemetry */

static float test_ratio(int measuring, double innovation_sigmas)
{
    return (measuring && isfinite(innovation_sigmas)) ? (float)(innovation_sigmas / FW_INNOVATION_GATE_SIGMAS) : 0.0f;
}

void fw_app_alignment_telemetry(fw_app_t *app, fw_outbox_t *out, fw_alignment_telemetry_t *t)
{
    rins_ins_status_t st;
    int filter;
    int i;
    uint16_t flags = 0u;
    rins_ins_get_status(&app->ins, &st);
    filter = (st.flags & RINS_ALIGN_FLAG_FILTER_RUNNING) != 0u;
    if (st.phase == (uint32_t)RINS_PHASE_NAV) {
        flags |= FW_ESTIMATOR_ATTITUDE | FW_ESTIMATOR_VELOCITY_HORIZ | FW_ESTIMATOR_POS_HORIZ_REL |
                 FW_ESTIMATOR_POS_HORIZ_ABS;
        if (app->config.nav.vertical_mode == RINS_VERTICAL_FREE) {
            /* HOLD keeps the vertical at the reference: not an estimate */
            flags |= FW_ESTIMATOR_VELOCITY_VERT | FW_ESTIMATOR_POS_VERT_ABS;
        }
    }
    if (st.phase != (uint32_t)RINS_PHASE_NAV || filter) {
        /* aligning on zero velocity / displacement: a constant-position mode, no external measurement */
        flags |= FW_ESTIMATOR_CONST_POS_MODE;
    }
    t->self_align = (uint8_t)((st.flags & RINS_ALIGN_FLAG_SELF_ALIGN) != 0u);
    t->phase = (uint8_t)st.phase;
    t->estimator_flags = flags;
    t->vel_ratio = test_ratio(filter, st.velocity_innovation_sigmas);
    t->pos_horiz_ratio = test_ratio(filter, st.position_horizontal_innovation_sigmas);
    t->pos_vert_ratio = test_ratio(filter, st.position_vertical_innovation_sigmas);
    t->pos_horiz_accuracy_m = filter ? (float)sqrt(st.position_sigma_m[0] * st.position_sigma_m[0] +
                                                   st.position_sigma_m[1] * st.position_sigma_m[1])
                                     : (float)NAN;
    t->pos_vert_accuracy_m = filter ? (float)st.position_sigma_m[2] : (float)NAN;
    t->heading_sigma_deg = (float)(st.heading_sigma_rad * FW_DEG_PER_RAD);
    t->tilt_sigma_deg = (float)(st.tilt_sigma_rad * FW_DEG_PER_RAD);
    for (i = 0; i < 3; ++i) {
        t->gyro_bias_deg_h[i] = (float)(st.gyro_bias_estimate_rad_s[i] * FW_DEG_H_PER_RAD_S);
        t->accel_bias_mgal[i] = (float)(st.accel_bias_estimate_m_s2[i] * FW_MGAL_PER_M_S2);
    }
    if (!app->innovation_warned && (t->vel_ratio > 1.0f || t->pos_horiz_ratio > 1.0f || t->pos_vert_ratio > 1.0f)) {
        app->innovation_warned = 1;
        fw_app_text(app, out, FW_SEVERITY_WARNING, "align: an innovation beyond the 5-sigma gate");
    }
}
