/*
 * fw_app_recovery.c — what the application does when the navigation state
 * goes bad.  The core checks its state every step and does not commit a
 * step whose result is NaN or diverged (RINS_ERR_STATE_INVALID: the last
 * valid state is kept, RINS_HEALTH_STATE_INVALID set).  Here that is
 * counted, flagged (FW_FAULT_NAV_INVALID: FW_ACK, SYS_STATUS) and announced
 * once; if it lasts FW_NAV_REINIT_S of simulated time in a row, the
 * navigation is re-initialised from the configured initial state at the
 * current encoder angle (as a MAVLink navigation reset), with a STATUSTEXT.
 */
#include "fw_app.h"

#include "fw_internal.h"

/* Simulated time of refused steps in a row after which the navigation is
 * re-initialised from the configuration. */
#define FW_NAV_REINIT_S 1.0

void fw_app_check_navigation(fw_app_t *app, int step_status, fw_outbox_t *out)
{
    if (step_status != RINS_ERR_STATE_INVALID) {
        app->nav_invalid_in_row = 0u;
        return;
    }
    ++app->counters.nav_invalid;
    fw_app_fault(app, out, FW_FAULT_NAV_INVALID, "navigation state invalid: kept the last valid one");
    if (app->nav_invalid_in_row < UINT32_MAX) {
        ++app->nav_invalid_in_row;
    }
    if ((double)app->nav_invalid_in_row * app->config.nav.step_s >= FW_NAV_REINIT_S &&
        fw_app_reset_navigation(app) == 0) {
        app->nav_invalid_in_row = 0u;
        if (app->counters.nav_reinits == 0u) {
            fw_app_text(app, out, FW_SEVERITY_WARNING, "navigation re-initialised from the configuration");
        }
        ++app->counters.nav_reinits;
    }
}
