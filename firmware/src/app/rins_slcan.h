/*
 * rins_slcan.h — CAN frames as SLCAN text lines, in the dialect of the
 * CANable 2.0 firmware (the one python-can's `slcan` interface speaks since
 * 4.6): LAWICEL's classic frames plus its CAN FD extensions.
 *
 *   tIIILDD..\r        classic, 11-bit id      TIIIIIIIILDD..\r  classic, 29-bit id
 *   dIIILDD..\r        FD, no bit rate switch  DIIIIIIIILDD..\r  FD, 29-bit id
 *   bIIILDD..\r        FD with bit rate switch BIIIIIIIILDD..\r  FD with BRS, 29-bit id
 *   rIIIL\r, RIIIIIIIIL\r   remote frames (decoded, not representable here)
 *
 * I: identifier in hex (3 or 8 digits); L: for classic frames the length
 * 0..8, for FD frames the DLC code 0..F (9..F: 12, 16, 20, 24, 32, 48, 64
 * bytes); DD: the payload, two hex digits a byte.  Encoding writes upper
 * case, as CANable and python-can do; decoding takes either case, and
 * rejects what the CANable firmware rejects (a character that is not a hex
 * digit, an identifier out of range, a length code out of range, a line of
 * the wrong length).
 *
 * Pure C99: no heap, no globals, bounded time (a line is at most
 * RINS_SLCAN_MAX_LINE characters).  The adapter around it (commands,
 * replies, the channel's state) is fw_slcan.h.
 */
#ifndef RINS_SLCAN_H
#define RINS_SLCAN_H

#include <stddef.h>
#include <stdint.h>

#include "rins_can_frame.h"

/** Longest line, without its '\r': 'B', 8 id digits, DLC, 128 data digits. */
#define RINS_SLCAN_MAX_LINE 138

/* Status codes (CAN range, apart from rins_can_frame.h's and the Linux
 * link's: -140..-149). */
typedef enum {
    RINS_SLCAN_OK = 0,
    RINS_SLCAN_ERR_NOT_A_FRAME = -140, /**< the line is a command, not a frame */
    RINS_SLCAN_ERR_SYNTAX = -141,      /**< not a hex digit, or the wrong number of characters */
    RINS_SLCAN_ERR_ID = -142,          /**< identifier out of range for its format */
    RINS_SLCAN_ERR_DLC = -143,         /**< length code out of range for classic / FD */
    RINS_SLCAN_ERR_REMOTE = -144,      /**< a remote frame (well formed; rins_can_frame_t has none) */
    RINS_SLCAN_ERR_FRAME = -145,       /**< encode: the frame is not valid (rins_can_frame_check) */
    RINS_SLCAN_ERR_CAPACITY = -146     /**< encode: the buffer is too small for the line */
} rins_slcan_status_t;

/** The FD length code of a payload length (0..8, 12, 16, 20, 24, 32, 48,
 *  64), or -1 for a length no frame can have. */
int rins_slcan_dlc_of_length(unsigned length);

/** The payload length of an FD length code 0..15, or -1. */
int rins_slcan_length_of_dlc(unsigned dlc);

/**
 * Writes the line of a valid frame, with its '\r', into line[0 ..
 * capacity); returns its length (at most RINS_SLCAN_MAX_LINE + 1), or
 * RINS_SLCAN_ERR_FRAME / RINS_SLCAN_ERR_CAPACITY (nothing written).
 */
int rins_slcan_encode(const rins_can_frame_t *frame, char *line, size_t capacity);

/**
 * Decodes line[0 .. length) (without the '\r') into *frame.  Returns
 * RINS_SLCAN_OK; RINS_SLCAN_ERR_REMOTE for a well-formed remote frame
 * (id and format in *frame, no payload); RINS_SLCAN_ERR_NOT_A_FRAME if the
 * first character is not one of t T d D b B r R (or the line is empty); else
 * a syntax, id or DLC error.
 */
int rins_slcan_decode(const char *line, size_t length, rins_can_frame_t *frame);

#endif /* RINS_SLCAN_H */
