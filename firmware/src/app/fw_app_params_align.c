/*
 * fw_app_params_align.c — the MAVLink parameters of the start-up and the
 * calibration, a block after the application's own (fw_app_params.c
 * dispatches to it; fw_internal.h).  Units at this edge: s, arcmin, arcsec,
 * Hz, deg/h, mGal; the core validates every value (its ranges, its codes).
 *
 *   ALN_MODE          0 attitude given, 1 self-align        from the next start
 *   ALN_COARSE_S      coarse alignment time                 from the next start
 *   ALN_FINE_S        longest fine alignment                at once (FINE: next filter period)
 *   ALN_FINE_MIN_S    shortest fine alignment               at once
 *   ALN_HDG_THR_AMIN  heading sigma threshold (0: none)     at once
 *   ALN_TILT_THR_AS   tilt sigma threshold (0: none)        at once
 *   TEL_ALN_HZ        alignment telemetry rate              at once
 *   CAL_G_FORM, CAL_A_FORM           0 angles, 1 matrix     read-only
 *   CAL_G_K11 .. K33, CAL_A_K11 ..   the sensor matrix K    read-only
 *   CAL_G_B1_DPH .. B3, CAL_A_B1_MGAL .. B3   biases        read-only
 *
 * "From the next start": before the first sample the INS is started again
 * with the new plan at once; during a run the value waits for the next
 * navigation reset (MAV_CMD_USER_2), which starts the alignment again (the
 * coarse window is sized at its start).  The calibration is read-only: it is
 * one matrix whose 9 entries only make sense together (each one set alone
 * would pass through ill-conditioned intermediate matrices), and a float
 * carries 7 digits where a calibration has 9; it is loaded from the
 * configuration (gyro.form = matrix, gyro.measurement_matrix), where the core
 * refuses an ill-conditioned one, naming the field.
 */
#include "fw_app.h"

#include <math.h>
#include <string.h>

#include "fw_internal.h"

typedef enum {
    A_MODE,
    A_COARSE_S,
    A_FINE_S,
    A_FINE_MIN_S,
    A_HEADING_THRESHOLD_ARCMIN,
    A_TILT_THRESHOLD_ARCSEC,
    A_TELEMETRY_HZ,
    A_GYRO_FORM,
    A_GYRO_K,                /* 9 entries, row by row */
    A_GYRO_BIAS = A_GYRO_K + 9,
    A_ACCEL_FORM = A_GYRO_BIAS + 3,
    A_ACCEL_K,
    A_ACCEL_BIAS = A_ACCEL_K + 9,
    A_COUNT = A_ACCEL_BIAS + 3
} align_param_t;

static const char *const names[A_COUNT] = {
    "ALN_MODE", "ALN_COARSE_S", "ALN_FINE_S", "ALN_FINE_MIN_S", "ALN_HDG_THR_AMIN", "ALN_TILT_THR_AS", "TEL_ALN_HZ",
    "CAL_G_FORM",
    "CAL_G_K11", "CAL_G_K12", "CAL_G_K13", "CAL_G_K21", "CAL_G_K22", "CAL_G_K23", "CAL_G_K31", "CAL_G_K32", "CAL_G_K33",
    "CAL_G_B1_DPH", "CAL_G_B2_DPH", "CAL_G_B3_DPH",
    "CAL_A_FORM",
    "CAL_A_K11", "CAL_A_K12", "CAL_A_K13", "CAL_A_K21", "CAL_A_K22", "CAL_A_K23", "CAL_A_K31", "CAL_A_K32", "CAL_A_K33",
    "CAL_A_B1_MGAL", "CAL_A_B2_MGAL", "CAL_A_B3_MGAL"};

#define ARCMIN_PER_RAD (FW_DEG_PER_RAD * 60.0)

uint16_t fw_align_param_count(void)
{
    return (uint16_t)A_COUNT;
}

const char *fw_align_param_name(uint16_t index)
{
    return (index < (uint16_t)A_COUNT) ? names[index] : "";
}

/* One triad's block: FORM, K11..K33, B1..B3 (first = its FORM index). */
static float triad_value(const rins_triad_config_t *t, int offset, double bias_unit)
{
    rins_mat3_t k;
    if (offset == 0) {
        return (float)t->form;
    }
    if (offset <= 9) {
        /* K as the core builds it, in either form */
        if (rins_triad_sensor_matrix(t, &k) != 0) {
            return (float)NAN;
        }
        return (float)k.m[(offset - 1) / 3][(offset - 1) % 3];
    }
    return (float)(t->bias[offset - 10] * bias_unit);
}

int fw_align_param_get(const fw_app_t *app, uint16_t index, float *value)
{
    const fw_config_t *c = &app->config;
    const rins_alignment_plan_t *p = &c->alignment;
    switch ((align_param_t)index) {
    case A_MODE:
        *value = (float)c->startup;
        return 0;
    case A_COARSE_S:
        *value = (float)p->coarse_time_s;
        return 0;
    case A_FINE_S:
        *value = (float)p->fine_time_s;
        return 0;
    case A_FINE_MIN_S:
        *value = (float)p->fine_min_time_s;
        return 0;
    case A_HEADING_THRESHOLD_ARCMIN:
        *value = (float)(p->heading_sigma_threshold_rad * ARCMIN_PER_RAD);
        return 0;
    case A_TILT_THRESHOLD_ARCSEC:
        *value = (float)(p->tilt_sigma_threshold_rad * FW_ARCSEC_PER_RAD);
        return 0;
    case A_TELEMETRY_HZ:
        *value = (float)c->telemetry.alignment_hz;
        return 0;
    default:
        break;
    }
    if (index >= (uint16_t)A_GYRO_FORM && index < (uint16_t)A_ACCEL_FORM) {
        *value = triad_value(&c->nav.gyro, (int)index - (int)A_GYRO_FORM, FW_DEG_H_PER_RAD_S);
        return 0;
    }
    if (index >= (uint16_t)A_ACCEL_FORM && index < (uint16_t)A_COUNT) {
        *value = triad_value(&c->nav.accel, (int)index - (int)A_ACCEL_FORM, FW_MGAL_PER_M_S2);
        return 0;
    }
    return -1;
}

/* ALN_MODE, ALN_COARSE_S: the configuration changes; before the first sample
 * the INS starts again with it (the old configuration back if the core refuses). */
static int set_for_next_start(fw_app_t *app, rins_startup_mode_t startup, const rins_alignment_plan_t *plan)
{
    const fw_config_t old = app->config;
    if (startup == RINS_STARTUP_SELF_ALIGN && rins_ins_check_plan(plan, app->config.nav.step_s, NULL) != RINS_OK) {
        return -1;
    }
    app->config.startup = startup;
    app->config.alignment = *plan;
    if (app->started) {
        return 0; /* in force from the next navigation reset */
    }
    if (fw_app_start_ins(app, app->config.nav.encoder_angle_rad) != RINS_OK) {
        app->config = old;
        (void)fw_app_start_ins(app, app->config.nav.encoder_angle_rad);
        return -1;
    }
    return 0;
}

/* The FINE criteria: checked with the plan waiting for the next start and
 * with the plan in force, then changed in both. */
static int set_fine_criteria(fw_app_t *app, const rins_alignment_plan_t *plan)
{
    if (rins_ins_check_plan(plan, app->config.nav.step_s, NULL) != RINS_OK ||
        rins_ins_set_fine_criteria(&app->ins, plan->fine_time_s, plan->fine_min_time_s,
                                   plan->heading_sigma_threshold_rad, plan->tilt_sigma_threshold_rad) != RINS_OK) {
        return -1;
    }
    app->config.alignment = *plan;
    return 0;
}

int fw_align_param_set(fw_app_t *app, uint16_t index, float value)
{
    const double v = (double)value;
    rins_alignment_plan_t plan = app->config.alignment;
    switch ((align_param_t)index) {
    case A_MODE:
        if (v != 0.0 && v != 1.0) {
            return -1;
        }
        return set_for_next_start(app, (v == 1.0) ? RINS_STARTUP_SELF_ALIGN : RINS_STARTUP_GIVEN_ATTITUDE, &plan);
    case A_COARSE_S:
        plan.coarse_time_s = v;
        return set_for_next_start(app, app->config.startup, &plan);
    case A_FINE_S:
        plan.fine_time_s = v;
        return set_fine_criteria(app, &plan);
    case A_FINE_MIN_S:
        plan.fine_min_time_s = v;
        return set_fine_criteria(app, &plan);
    case A_HEADING_THRESHOLD_ARCMIN:
        plan.heading_sigma_threshold_rad = v / ARCMIN_PER_RAD;
        return set_fine_criteria(app, &plan);
    case A_TILT_THRESHOLD_ARCSEC:
        plan.tilt_sigma_threshold_rad = v / FW_ARCSEC_PER_RAD;
        return set_fine_criteria(app, &plan);
    case A_TELEMETRY_HZ:
        if (!(v >= 0.0 && v <= 1.0 / app->config.nav.step_s)) {
            return -1;
        }
        app->config.telemetry.alignment_hz = v;
        fw_app_refresh_periods(app);
        return 0;
    default:
        return -1; /* the calibration: read-only */
    }
}
