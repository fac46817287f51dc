/*
 * fw_internal.h — what the application's files share that is not its API:
 * constants, and the helpers its files provide to each other.
 */
#ifndef FW_INTERNAL_H
#define FW_INTERNAL_H

#include <math.h>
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

/* "no value": the core holds or extrapolates (NAN itself is a float). */
#define FW_NOT_A_NUMBER ((double)NAN)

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

/** The encoder angle for the sample in slot (matched to it by seq), checked
 *  against the prediction from the last accepted reading, or FW_NOT_A_NUMBER
 *  (the core extrapolates); counts and flags stale, faulty and jumping
 *  readings (fw_app.c). */
double fw_app_encoder_for(fw_app_t *app, const fw_reorder_slot_t *slot, fw_outbox_t *out);

/** One navigation step for sample seq, its turntable command and the
 *  telemetry and status due; gyro == NULL fills a missing sample (fw_app.c). */
void fw_app_step(fw_app_t *app, uint32_t seq, const double *gyro, const double *accel, double encoder,
                 fw_outbox_t *out);

/* --------------------------- the sample sequence (fw_app_sequence.c) */

/** Files an IMU sample (is_imu) or encoder reading for seq, received at wall
 *  time now_s: into the reorder buffer, or parked when the head must move
 *  first (a resynchronisation when seq is far ahead); duplicates and late
 *  frames are counted and flagged. */
void fw_app_on_sample_frame(fw_app_t *app, int is_imu, uint32_t seq, const fw_reorder_slot_t *data, double now_s,
                            fw_outbox_t *out);

/** Releases what can or must be released, at most FW_APP_MAX_STEPS_PER_CALL
 *  steps and while the outbox has room; returns the steps taken. */
uint32_t fw_app_release(fw_app_t *app, double now_s, fw_outbox_t *out);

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
