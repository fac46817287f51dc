/*
 * fw_internal.h — what the application's files share that is not its API:
 * constants, and the helpers fw_app.c provides to fw_app_params.c.
 */
#ifndef FW_INTERNAL_H
#define FW_INTERNAL_H

#include <stdint.h>

#include "fw_app.h"

#define FW_PI 3.14159265358979323846
#define FW_TWO_PI (2.0 * FW_PI)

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

#endif /* FW_INTERNAL_H */
