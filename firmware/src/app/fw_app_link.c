/*
 * fw_app_link.c — the link-level counters the platform keeps below the
 * frames (malformed and foreign datagrams, transport sequence gaps, send
 * errors and retries): read through the platform's source function and
 * sent as FW_LINK_STATUS with FW_STATUS (see fw_app.h), so that garbage on
 * the link leaves a trace the host can read.
 */
#include "fw_app.h"

#include <string.h>

#include "fw_internal.h"
#include "rins_can_db.h"

uint32_t fw_app_saturate_u32(uint64_t value)
{
    return (value > (uint64_t)UINT32_MAX) ? UINT32_MAX : (uint32_t)value;
}

void fw_app_set_link_stats_source(fw_app_t *app, fw_link_stats_source_t source, void *context)
{
    app->link_stats_source = source;
    app->link_stats_context = context;
}

void fw_app_link_stats(const fw_app_t *app, fw_link_stats_t *stats)
{
    memset(stats, 0, sizeof *stats);
    if (app->link_stats_source != NULL) {
        app->link_stats_source(app->link_stats_context, stats);
    }
}

void fw_app_link_status_frame(fw_app_t *app, fw_outbox_t *out)
{
    fw_link_stats_t stats;
    struct rins_can_db_fw_link_status_t m;
    uint8_t data[RINS_CAN_DB_FW_LINK_STATUS_LENGTH];
    fw_app_link_stats(app, &stats);
    m.rx_malformed = stats.rx_malformed;
    m.rx_foreign = stats.rx_foreign;
    m.rx_seq_gaps = stats.rx_seq_gaps;
    m.tx_errors = stats.tx_errors;
    m.tx_retries = stats.tx_retries;
    if (rins_can_db_fw_link_status_pack(data, &m, sizeof data) > 0) {
        fw_app_frame(app, out, RINS_CAN_DB_FW_LINK_STATUS_FRAME_ID, data, (uint8_t)sizeof data);
    }
}
