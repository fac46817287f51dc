/*
 * fw_reorder.h — the reorder buffer of the lock-step link: IMU samples and
 * turntable encoder readings kept by their sample sequence number until the
 * sample can be stepped in order (docs/can.md, "Re-sequencing").
 *
 * Real transports reorder: cannelloni sends the frames that did not fit a
 * datagram in reverse order and, with -s, sorts a datagram by identifier (so
 * IMU_SAMPLE 0x100 overtakes TT_ENCODER 0x110); gateways, bridges and
 * multi-threaded drivers do it too.  So a frame is filed under its seq, and
 * the application releases the head (the lowest seq not yet released) when
 * both its frames are in, or when it must: the buffer is full, a timeout
 * passed, or the run ended (fw_app_sequence.c decides; this file only keeps).
 *
 * A window of `depth` slots, seqs [head, head + depth), in a fixed array of
 * FW_REORDER_CAPACITY slots indexed by seq modulo the capacity: no heap, O(1)
 * per frame.  Sequence numbers are compared modulo 2^32 (wrap-safe).  It also
 * remembers, for the last FW_REORDER_CAPACITY released seqs, whether each was
 * stepped with its own IMU sample or filled, so a frame arriving after its
 * sample was released can be told apart: a duplicate, or one too late.
 */
#ifndef FW_REORDER_H
#define FW_REORDER_H

#include <stdint.h>

/** Slots in the array; link.reorder_depth may use up to this many. */
#define FW_REORDER_CAPACITY 256u

typedef struct {
    int32_t gyro_counts[3];
    int32_t accel_counts[3];
    uint32_t encoder_counts;  /**< TT_ENCODER angle, 2^32 a turn */
    double first_seen_s;      /**< wall time of the first frame of this sample */
    uint8_t imu_status;
    uint8_t encoder_status;
    uint8_t have_imu;
    uint8_t have_encoder;
} fw_reorder_slot_t;

typedef struct {
    fw_reorder_slot_t slots[FW_REORDER_CAPACITY];
    uint32_t stepped[FW_REORDER_CAPACITY / 32u]; /**< bit set: that released seq was stepped with its IMU sample */
    uint32_t head;      /**< the next seq to release */
    uint32_t depth;     /**< slots in use: seqs [head, head + depth) are kept */
    uint32_t occupied;  /**< slots holding at least one frame */
} fw_reorder_t;

/** Where a seq falls relative to the window. */
typedef enum {
    FW_REORDER_RELEASED = 0, /**< older than head: its sample was released already */
    FW_REORDER_IN_WINDOW = 1,
    FW_REORDER_AHEAD = 2     /**< at or past head + depth: the head must move first */
} fw_reorder_place_t;

/** An empty buffer of depth slots (1 .. FW_REORDER_CAPACITY, clamped) whose head is first_seq. */
void fw_reorder_init(fw_reorder_t *r, uint32_t depth, uint32_t first_seq);

/** Where seq falls. */
fw_reorder_place_t fw_reorder_place(const fw_reorder_t *r, uint32_t seq);

/** seq - head, modulo 2^32 (how far ahead of the head; huge when released). */
uint32_t fw_reorder_ahead(const fw_reorder_t *r, uint32_t seq);

/** The slot of a seq in the window (fw_reorder_place() == IN_WINDOW), to fill;
 *  call fw_reorder_touch() after filling a slot that was empty. */
fw_reorder_slot_t *fw_reorder_slot(fw_reorder_t *r, uint32_t seq);

/** Marks a slot that just got its first frame (at wall time now_s) as occupied. */
void fw_reorder_touch(fw_reorder_t *r, fw_reorder_slot_t *slot, double now_s);

/** The head's slot (maybe empty). */
const fw_reorder_slot_t *fw_reorder_head(const fw_reorder_t *r);

/** Empties the head's slot and moves the head on, remembering whether that
 *  sample was stepped with its own IMU sample (1) or filled or skipped (0). */
void fw_reorder_release(fw_reorder_t *r, int stepped_with_imu);

/** For a released seq: 1 if it was stepped with its own IMU sample, 0 if it
 *  was filled or skipped, or is older than the memory (FW_REORDER_CAPACITY). */
int fw_reorder_was_stepped(const fw_reorder_t *r, uint32_t seq);

/** Wall time the oldest frame still waiting arrived (the first occupied slot
 *  from the head), or a negative number when nothing waits. O(depth). */
double fw_reorder_oldest_s(const fw_reorder_t *r);

/** Moves the head to seq (a resynchronisation); only when nothing is kept
 *  (occupied == 0), which the caller makes sure of. */
void fw_reorder_jump(fw_reorder_t *r, uint32_t seq);

#endif /* FW_REORDER_H */
