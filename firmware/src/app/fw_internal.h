/*
 * fw_internal.h — what the application's files share that is not its API:
 * constants, and the helpers fw_app.c provides to fw_app_params.c.
 */
#ifndef FW_INTERNAL_H
#define FW_INTERNAL_H

#include <stdint.h>

#include "fw_app.h"
#include "rins/rins_libm.h" /* RINS_PI */

#define FW_TWO_PI (2.0 * RINS_PI)

/* MAV_SEVERITY values of STATUSTEXT lines (the MAVLink common set), without
 * the generated headers: the application logic does not depend on them. */
#define FW_SEVERITY_WARNING 4u
#define FW_SEVERITY_NOTICE 5u
#define FW_SEVERITY_INFO 6u

/** Puts a STATUSTEXT line in the outbox (or counts the overflow). */
void fw_app_text(fw_app_t *app, fw_outbox_t *out, uint8_t severity, const char *text);

/** The telemetry periods in steps (app->every_*), derived from the rates in app->config. */
void fw_app_refresh_periods(fw_app_t *app);

/** Issues the rotation scheme's first command and prepares the frames
 *  announcing the firmware (app->hello: TT_COMMAND(0), FW_ACK(0)). */
void fw_app_prepare_hello(fw_app_t *app);

#endif /* FW_INTERNAL_H */
