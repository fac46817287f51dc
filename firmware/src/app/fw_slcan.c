/*
 * fw_slcan.c — the SLCAN adapter's side of the protocol, CANable 2.0 style (see fw_slcan.h).
 */
#include "fw_slcan.h"

#include <string.h>

/* CANable 2.0 defaults after power-up: S6 (500 kbit/s), Y2 (2 Mbit/s). */
#define DEFAULT_BITRATE 6u
#define DEFAULT_DATA_BITRATE 2u

void fw_slcan_init(fw_slcan_t *slcan, uint16_t serial_number)
{
    memset(slcan, 0, sizeof *slcan);
    slcan->bitrate = DEFAULT_BITRATE;
    slcan->data_bitrate = DEFAULT_DATA_BITRATE;
    slcan->serial_number = serial_number;
}

static void reply(fw_slcan_event_t *event, const char *text)
{
    const size_t n = strlen(text);
    memcpy(event->reply, text, n);
    event->reply_len = n;
}

static char hex_digit(unsigned v)
{
    return "0123456789ABCDEF"[v & 0xFu];
}

static void error(fw_slcan_t *slcan, fw_slcan_event_t *event)
{
    ++slcan->counters.errors;
    reply(event, "\a");
}

static int is_hex(char c)
{
    return (c >= '0' && c <= '9') || (c >= 'A' && c <= 'F') || (c >= 'a' && c <= 'f');
}

/* A configuration command: only while the channel is closed. */
static void set_code(fw_slcan_t *slcan, fw_slcan_event_t *event, const char *line, size_t len, uint8_t *code,
                     const char *allowed)
{
    if (len != 2u || slcan->open || strchr(allowed, line[1]) == NULL) {
        error(slcan, event);
        return;
    }
    *code = (uint8_t)(line[1] - '0');
    reply(event, "\r");
}

static void frame_line(fw_slcan_t *slcan, fw_slcan_event_t *event, const char *line, size_t len)
{
    const int rc = rins_slcan_decode(line, len, &event->frame);
    if (rc != RINS_SLCAN_OK && rc != RINS_SLCAN_ERR_REMOTE) {
        error(slcan, event);
        return;
    }
    if (!slcan->open) {
        ++slcan->counters.closed_frames;
        error(slcan, event);
        return;
    }
    if (rc == RINS_SLCAN_ERR_REMOTE) {
        ++slcan->counters.remote_frames;
    } else {
        event->has_frame = 1;
        ++slcan->counters.frames_in;
    }
    reply(event, event->frame.extended ? "Z\r" : "z\r");
}

/* A frame line is checked by the decoder itself; a command line first
 * for characters that are not hex digits after the first (CANable's
 * order). */
static void handle_line(fw_slcan_t *slcan, const char *line, size_t len, fw_slcan_event_t *event)
{
    size_t i;
    ++slcan->counters.lines;
    if (len == 0u) {
        reply(event, "\r");
        return;
    }
    switch (line[0]) {
    case 't':
    case 'T':
    case 'd':
    case 'D':
    case 'b':
    case 'B':
    case 'r':
    case 'R':
        frame_line(slcan, event, line, len);
        return;
    default:
        break;
    }
    for (i = 1u; i < len; ++i) {
        if (!is_hex(line[i])) {
            error(slcan, event);
            return;
        }
    }
    switch (line[0]) {
    case 'O':
    case 'L':
        if (len != 1u || slcan->open) {
            error(slcan, event);
            return;
        }
        slcan->open = 1;
        slcan->listen_only = (line[0] == 'L');
        reply(event, "\r");
        return;
    case 'C':
        if (len != 1u) {
            error(slcan, event);
            return;
        }
        slcan->open = 0;
        slcan->listen_only = 0;
        reply(event, "\r");
        return;
    case 'S':
        set_code(slcan, event, line, len, &slcan->bitrate, "0123456789");
        return;
    case 'Y':
        set_code(slcan, event, line, len, &slcan->data_bitrate, "012458");
        return;
    case 'V': {
        const char text[7] = {'V', hex_digit(FW_SLCAN_HW_VERSION / 10u), hex_digit(FW_SLCAN_HW_VERSION % 10u),
                              hex_digit(FW_SLCAN_SW_VERSION / 10u), hex_digit(FW_SLCAN_SW_VERSION % 10u), '\r', '\0'};
        if (len != 1u) {
            error(slcan, event);
            return;
        }
        reply(event, text);
        return;
    }
    case 'N': {
        const uint16_t n = slcan->serial_number;
        const char text[7] = {'N', hex_digit(n >> 12), hex_digit(n >> 8), hex_digit(n >> 4), hex_digit(n), '\r', '\0'};
        if (len != 1u) {
            error(slcan, event);
            return;
        }
        reply(event, text);
        return;
    }
    case 'F': {
        const char text[5] = {'F', hex_digit((unsigned)slcan->status_flags >> 4), hex_digit(slcan->status_flags), '\r',
                              '\0'};
        if (len != 1u || !slcan->open) {
            error(slcan, event);
            return;
        }
        reply(event, text);
        return;
    }
    case 'Z':
        if (len != 2u || slcan->open || line[1] != '0') {
            error(slcan, event);
            return;
        }
        reply(event, "\r");
        return;
    default:
        error(slcan, event);
        return;
    }
}

size_t fw_slcan_feed(fw_slcan_t *slcan, const uint8_t *bytes, size_t length, fw_slcan_event_t *event)
{
    const uint8_t *end = memchr(bytes, '\r', length);
    const size_t n = (end == NULL) ? length : (size_t)(end - bytes);
    event->reply_len = 0u;
    event->has_frame = 0;
    if (end != NULL && slcan->line_len == 0u && !slcan->overlong) {
        /* The whole line is in this buffer: decode it where it is. */
        if (n > RINS_SLCAN_MAX_LINE) {
            ++slcan->counters.lines;
            ++slcan->counters.overlong;
            error(slcan, event);
        } else {
            handle_line(slcan, (const char *)bytes, n, event);
        }
        return n + 1u;
    }
    /* A line spanning buffers: gathered in slcan->line. */
    if (slcan->line_len + n > RINS_SLCAN_MAX_LINE) {
        slcan->overlong = 1;
    } else {
        memcpy(slcan->line + slcan->line_len, bytes, n);
        slcan->line_len += n;
    }
    if (end == NULL) {
        return length;
    }
    if (slcan->overlong) {
        ++slcan->counters.lines;
        ++slcan->counters.overlong;
        error(slcan, event);
    } else {
        handle_line(slcan, slcan->line, slcan->line_len, event);
    }
    slcan->line_len = 0u;
    slcan->overlong = 0;
    return n + 1u;
}

int fw_slcan_frame_line(fw_slcan_t *slcan, const rins_can_frame_t *frame, char *line, size_t capacity)
{
    int n;
    if (!slcan->open || slcan->listen_only) {
        ++slcan->counters.dropped_out;
        return 0;
    }
    n = rins_slcan_encode(frame, line, capacity);
    if (n > 0) {
        ++slcan->counters.frames_out;
    }
    return n;
}
