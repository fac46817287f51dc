/*
 * rins_slcan.c — CAN frames as SLCAN lines, CANable 2.0 dialect (see rins_slcan.h).
 */
#include "rins_slcan.h"

#include <string.h>

static const uint8_t fd_lengths[16] = {0u, 1u, 2u, 3u, 4u, 5u, 6u, 7u, 8u, 12u, 16u, 20u, 24u, 32u, 48u, 64u};
static const char hex_digits[] = "0123456789ABCDEF";

int rins_slcan_dlc_of_length(unsigned length)
{
    int dlc;
    for (dlc = 0; dlc < 16; ++dlc) {
        if (fd_lengths[dlc] == length) {
            return dlc;
        }
    }
    return -1;
}

int rins_slcan_length_of_dlc(unsigned dlc)
{
    return (dlc < 16u) ? (int)fd_lengths[dlc] : -1;
}

int rins_slcan_encode(const rins_can_frame_t *frame, char *line, size_t capacity)
{
    const unsigned id_digits = frame->extended ? 8u : 3u;
    const size_t needed = 1u + id_digits + 1u + 2u * (size_t)frame->len + 1u;
    char kind;
    size_t n = 0u;
    unsigned i;
    if (rins_can_frame_check(frame) != RINS_CAN_OK) {
        return RINS_SLCAN_ERR_FRAME;
    }
    if (needed > capacity) {
        return RINS_SLCAN_ERR_CAPACITY;
    }
    kind = !frame->fd ? 't' : (frame->brs ? 'b' : 'd');
    line[n++] = frame->extended ? (char)(kind - 'a' + 'A') : kind;
    for (i = id_digits; i > 0u; --i) {
        line[n++] = hex_digits[(frame->id >> (4u * (i - 1u))) & 0xFu];
    }
    /* Classic frames have their length, FD frames their DLC code (the same
     * digit up to 8). */
    line[n++] = hex_digits[rins_slcan_dlc_of_length(frame->len)];
    for (i = 0u; i < frame->len; ++i) {
        line[n++] = hex_digits[frame->data[i] >> 4];
        line[n++] = hex_digits[frame->data[i] & 0xFu];
    }
    line[n++] = '\r';
    return (int)n;
}

/* Hex digit values, -1 for any other byte (one load per character), in
 * rows of 16 bytes from 0x00 to 0xFF. */
#define NONE16 -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1
#define DIGITS16 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, -1, -1, -1, -1, -1, -1           /* 0x30: '0'..'9' */
#define LETTERS16 -1, 10, 11, 12, 13, 14, 15, -1, -1, -1, -1, -1, -1, -1, -1, -1 /* 0x40, 0x60: 'A'..'F', 'a'..'f' */
static const int8_t hex_values[256] = {NONE16, NONE16, NONE16, DIGITS16, LETTERS16, NONE16, LETTERS16, NONE16,
                                       NONE16, NONE16, NONE16, NONE16, NONE16, NONE16, NONE16, NONE16};
#undef NONE16
#undef DIGITS16
#undef LETTERS16

int rins_slcan_decode(const char *line, size_t length, rins_can_frame_t *frame)
{
    const unsigned char *p = (const unsigned char *)line;
    int extended;
    int fd;
    int brs;
    int remote;
    unsigned id_digits;
    uint32_t id = 0u;
    int dlc;
    int bytes;
    int bad = 0;
    size_t i;
    size_t pos;
    if (length == 0u) {
        return RINS_SLCAN_ERR_NOT_A_FRAME;
    }
    switch (line[0]) {
    case 't':
    case 'T':
        fd = 0;
        brs = 0;
        remote = 0;
        break;
    case 'd':
    case 'D':
        fd = 1;
        brs = 0;
        remote = 0;
        break;
    case 'b':
    case 'B':
        fd = 1;
        brs = 1;
        remote = 0;
        break;
    case 'r':
    case 'R':
        fd = 0;
        brs = 0;
        remote = 1;
        break;
    default:
        return RINS_SLCAN_ERR_NOT_A_FRAME;
    }
    extended = (line[0] >= 'A' && line[0] <= 'Z');
    id_digits = extended ? 8u : 3u;
    if (length < 1u + id_digits + 1u) {
        /* too short for an id and a length; still a syntax error first if
         * a character is not a hex digit (what CANable checks first) */
        return RINS_SLCAN_ERR_SYNTAX;
    }
    for (pos = 1u; pos <= id_digits; ++pos) {
        const int v = hex_values[p[pos]];
        bad |= v;
        id = (id << 4) | (uint32_t)(v & 0xF);
    }
    dlc = hex_values[p[pos++]];
    bad |= dlc;
    /* Every character after the first must be a hex digit: the payload's
     * are checked as they are decoded; a line of the wrong length is
     * checked before (a non-digit anywhere is a syntax error either way). */
    if (bad < 0) {
        return RINS_SLCAN_ERR_SYNTAX;
    }
    bytes = remote ? 0 : (int)fd_lengths[dlc];
    if ((!fd && !remote && dlc > 8) || length != pos + 2u * (size_t)bytes) {
        for (i = pos; i < length; ++i) {
            if (hex_values[p[i]] < 0) {
                return RINS_SLCAN_ERR_SYNTAX;
            }
        }
        if (!fd && !remote && dlc > 8) {
            return RINS_SLCAN_ERR_DLC;
        }
        return RINS_SLCAN_ERR_SYNTAX;
    }
    if (!rins_can_id_valid(extended, id)) {
        return RINS_SLCAN_ERR_ID;
    }
    frame->id = id;
    frame->extended = (uint8_t)extended;
    frame->fd = (uint8_t)fd;
    frame->brs = (uint8_t)brs;
    frame->len = (uint8_t)bytes;
    for (i = 0u; i < (size_t)bytes; ++i, pos += 2u) {
        const int hi = hex_values[p[pos]];
        const int lo = hex_values[p[pos + 1u]];
        bad |= hi | lo;
        frame->data[i] = (uint8_t)((hi << 4) | (lo & 0xF));
    }
    if (bad < 0) {
        return RINS_SLCAN_ERR_SYNTAX;
    }
    return remote ? RINS_SLCAN_ERR_REMOTE : RINS_SLCAN_OK;
}
