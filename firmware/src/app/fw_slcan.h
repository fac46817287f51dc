/*
 * fw_slcan.h — the firmware as a CANable 2.0 on a serial line: the SLCAN
 * adapter's side of the protocol (python-can's `slcan` interface on the
 * host), in front of the application.  The frames a host "transmits" are
 * the frames the firmware receives, and the firmware's own frames go back
 * as received-frame lines.
 *
 * Received bytes are split into '\r'-terminated lines; each line is a
 * command or a frame, answered as the CANable 2.0 firmware answers:
 *
 *   (empty)   \r                          O, L   open (L: listen only)  \r, or \a if open
 *   C         close                  \r   Sn     nominal bit rate n = 0..9   \r, \a if open or bad
 *   Yn        data bit rate n = 0 1 2 4 5 8  \r, \a if open or bad
 *   V         "V" hardware version, software version (2 digits each) \r
 *   N         "N" serial number (4 hex digits) \r
 *   F         "F" status flags (2 hex digits: bit 3 data overrun) \r, \a if closed
 *   Z0        timestamps off \r (timestamps on, Z1, Z2: \a)
 *   t T d D b B  a frame: z\r (Z\r for 29-bit), delivered to the application; \a if closed or malformed
 *   r R       a remote frame: z\r / Z\r, counted, not delivered (the firmware uses none)
 *   anything else, a character that is not a hex digit after the first,
 *   or a line longer than RINS_SLCAN_MAX_LINE: \a
 *
 * Every line answered with \a is counted (errors), and so are frames the
 * firmware sends while the channel is closed or listen-only (dropped).
 * Pure C99, no heap, no globals, bounded time per byte.
 */
#ifndef FW_SLCAN_H
#define FW_SLCAN_H

#include <stddef.h>
#include <stdint.h>

#include "rins_can_frame.h"
#include "rins_slcan.h"

/* What V reports (python-can's get_version reads two 2-digit numbers). */
#define FW_SLCAN_HW_VERSION 1u
#define FW_SLCAN_SW_VERSION 0u
/* F's flag for received bytes lost before they were read (LAWICEL bit 3). */
#define FW_SLCAN_FLAG_DATA_OVERRUN 0x08u

typedef struct {
    uint32_t lines;           /**< lines handled */
    uint32_t frames_in;       /**< frames delivered to the application */
    uint32_t frames_out;      /**< frame lines produced */
    uint32_t errors;          /**< lines answered with \a */
    uint32_t overlong;        /**< lines longer than RINS_SLCAN_MAX_LINE (also in errors) */
    uint32_t closed_frames;   /**< frames received while closed (also in errors) */
    uint32_t remote_frames;   /**< remote frames received (not delivered) */
    uint32_t dropped_out;     /**< frames not sent: channel closed or listen-only */
} fw_slcan_counters_t;

typedef struct {
    char line[RINS_SLCAN_MAX_LINE + 1];
    size_t line_len;
    int overlong;             /* the line being read is too long: skip to its '\r' */
    int open;
    int listen_only;
    uint8_t bitrate;          /* S code */
    uint8_t data_bitrate;     /* Y code */
    uint16_t serial_number;
    uint8_t status_flags;     /* F's flags, set by the platform (FW_SLCAN_FLAG_*) */
    fw_slcan_counters_t counters;
} fw_slcan_t;

/** What one line gave: a reply to send back, and maybe a frame. */
typedef struct {
    char reply[16];
    size_t reply_len;
    int has_frame;
    rins_can_frame_t frame;
} fw_slcan_event_t;

/** A closed channel at 500 kbit/s nominal, 2 Mbit/s data, like a CANable
 *  after power-up, reporting `serial_number` to N. */
void fw_slcan_init(fw_slcan_t *slcan, uint16_t serial_number);

/**
 * Consumes bytes[0 .. length) up to and including the first '\r'.  Returns
 * the number of bytes consumed; when a line was completed, *event holds its
 * reply (reply_len > 0) and maybe a frame (has_frame), else reply_len == 0
 * and has_frame == 0 (all bytes consumed, the line goes on).
 */
size_t fw_slcan_feed(fw_slcan_t *slcan, const uint8_t *bytes, size_t length, fw_slcan_event_t *event);

/**
 * The line for a frame the firmware sends, into line[0 .. capacity):
 * returns its length, 0 if the channel is closed or listen-only (the frame
 * is dropped and counted), or a negative RINS_SLCAN_ERR_* (invalid frame,
 * buffer too small).
 */
int fw_slcan_frame_line(fw_slcan_t *slcan, const rins_can_frame_t *frame, char *line, size_t capacity);

#endif /* FW_SLCAN_H */
