/*
 * fw_mavlink_link.c — the link counters (fw_app_link_stats) in MAVLink:
 * NAMED_VALUE_FLOAT, one message per counter, sent with each status item
 * once any of them is not 0 (a clean link adds no traffic; SYS_STATUS
 * errors_comm carries their sum always), so a GCS sees garbage on the CAN
 * link without the CAN side.  Counts are exact as floats up to 2^24.
 */
#include "fw_mavlink.h"

#include <string.h>

static void named_value(fw_mavlink_t *mav, uint32_t time_boot_ms, const char *name, uint32_t count)
{
    mavlink_message_t msg;
    char field[MAVLINK_MSG_NAMED_VALUE_FLOAT_FIELD_NAME_LEN];
    const size_t n = strlen(name);
    memset(field, 0, sizeof field);
    memcpy(field, name, (n < sizeof field) ? n : sizeof field);
    (void)mavlink_msg_named_value_float_pack_status(mav->system_id, mav->component_id, &mav->tx_status, &msg,
                                                    time_boot_ms, field, (float)count);
    fw_mavlink_stream_message(mav, &msg);
}

void fw_mavlink_pack_link_status(fw_mavlink_t *mav, const fw_app_t *app, uint32_t time_boot_ms)
{
    fw_link_stats_t s;
    fw_app_link_stats(app, &s);
    if ((s.rx_malformed | s.rx_foreign | s.rx_seq_gaps | s.tx_errors | s.tx_retries) == 0u) {
        return;
    }
    named_value(mav, time_boot_ms, "lnk_malf", s.rx_malformed);
    named_value(mav, time_boot_ms, "lnk_forgn", s.rx_foreign);
    named_value(mav, time_boot_ms, "lnk_seqgap", s.rx_seq_gaps);
    named_value(mav, time_boot_ms, "lnk_txerr", s.tx_errors);
    named_value(mav, time_boot_ms, "lnk_txrtry", s.tx_retries);
}
