/*
 * fd_frame.h — a CAN frame as the host sends the application its messages
 * (CAN FD with bit rate switch, rins.dbc), shared by the C tests and the
 * fuzz targets (no test framework here).
 */
#ifndef RINS_FD_FRAME_H
#define RINS_FD_FRAME_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "rins_can_frame.h"

/** An FD frame with BRS: identifier id, len bytes of data (zeros if data is
 *  NULL), every other field and byte 0. */
static inline rins_can_frame_t fd_frame(uint32_t id, const uint8_t *data, uint8_t len)
{
    rins_can_frame_t fr;
    memset(&fr, 0, sizeof fr);
    fr.id = id;
    fr.fd = 1u;
    fr.brs = 1u;
    fr.len = len;
    if (data != NULL) {
        memcpy(fr.data, data, len);
    }
    return fr;
}

#endif /* RINS_FD_FRAME_H */
