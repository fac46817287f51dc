/*
 * fw_internal.h — what the application's files share that is not its API:
 * constants, and the helpers fw_app.c provides to fw_app_params.c.
 */
#ifndef FW_INTERNAL_H
#define FW_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "fw_app.h"
#include "rins/rins_libm.h" /* RINS_PI */

#define FW_TWO_PI (2.0 * RINS_PI)
/* Units at the MAVLink edge (parameters, NAMED_VALUE_FLOAT, STATUSTEXT). */
#define FW_DEG_PER_RAD (180.0 / RINS_PI)
#define FW_ARCSEC_PER_RAD (FW_DEG_PER_RAD * 3600.0)
#define FW_DEG_H_PER_RAD_S (FW_DEG_PER_RAD * 3600.0)
#define FW_MGAL_PER_M_S2 1.0e5

/* app->announced_phase before the first step's announcement. */
#define FW_PHASE_NONE 0xFFFFFFFFu

/* MAV_SEVERITY values of STATUSTEXT lines (the MAVLink common set), without
 * the generated headers: the application logic does not depend on them. */
#define FW_SEVERITY_WARNING 4u
#define FW_SEVERITY_NOTICE 5u
#define FW_SEVERITY_INFO 6u

/** Puts a CAN frame in the outbox (or counts the overflow). */
void fw_app_frame(fw_app_t *app, fw_outbox_t *out, uint32_t id, const uint8_t *data, uint8_t len);

/** A fault: flagged for this step and the next ack, announced once per run. */
void fw_app_fault(fw_app_t *app, fw_outbox_t *out, uint16_t bit, const char *text);

/** FW_LINK_STATUS into the outbox (fw_app_link.c; sent with FW_STATUS). */
void fw_app_link_status_frame(fw_app_t *app, fw_outbox_t *out);

/** After each navigation step with its return code: flags a state the core
 *  refused (RINS_ERR_STATE_INVALID) and re-initialises the navigation from
 *  the configuration when it lasts (fw_app_recovery.c). */
void fw_app_check_navigation(fw_app_t *app, int step_status, fw_outbox_t *out);

/** Puts a STATUSTEXT line in the outbox (or counts the overflow). */
void fw_app_text(fw_app_t *app, fw_outbox_t *out, uint8_t severity, const char *text);

/** The telemetry periods in steps (app->every_*), derived from the rates in app->config. */
void fw_app_refresh_periods(fw_app_t *app);

/** Issues the rotation scheme's first command and prepares the frames
 *  announcing the firmware (app->hello: TT_COMMAND(0), FW_ACK(0)). */
void fw_app_prepare_hello(fw_app_t *app);

/* ------------------------------------------- the INS (fw_app_align.c) */

/** (Re)initialises app->ins from app->config (navigation, start-up mode,
 *  plan) at the encoder angle given; returns RINS_OK or the core's negative
 *  code (app->ins is then not usable; rins_ins_config_error_index says the axis). */
int fw_app_start_ins(fw_app_t *app, double encoder_angle_rad);

/** "field: problem; allowed: range" for a code of the core (the core's own
 *  words; a calibrated matrix's condition number is given too). */
void fw_app_describe_config_error(const fw_app_t *app, int code, char *error, size_t size);

/** After each navigation step: a STATUSTEXT at every alignment transition
 *  (with the heading sigma reached). */
void fw_app_alignment_step(fw_app_t *app, fw_outbox_t *out);

/** The alignment telemetry of this instant; announces (once) an innovation
 *  test ratio above 1. */
void fw_app_alignment_telemetry(fw_app_t *app, fw_outbox_t *out, fw_alignment_telemetry_t *telemetry);

/* ----- the alignment and calibration parameters (fw_app_params_align.c),
 * indexed within their own block, after the application's own. */
uint16_t fw_align_param_count(void);
const char *fw_align_param_name(uint16_t index);
int fw_align_param_get(const fw_app_t *app, uint16_t index, float *value);
int fw_align_param_set(fw_app_t *app, uint16_t index, float value);

#endif /* FW_INTERNAL_H */
