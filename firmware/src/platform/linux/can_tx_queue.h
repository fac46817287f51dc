/*
 * can_tx_queue.h — frames on their way to the CAN link, kept until the link
 * takes them: a lock-step link must never lose a frame to a slow peer.
 *
 * rins_can_send() gives up after RINS_CAN_TX_WAIT_MS of a full transmit
 * queue with RINS_CAN_ERR_TX_BUSY (the frame not taken).  Dropping it then
 * (as the firmware once did) loses an FW_ACK, and both sides wait for each
 * other for ever.  So the main loop puts every frame the application
 * produces here and pumps the queue each turn; a frame leaves only when the
 * link took it, or with a hard error (counted).  While the queue has less
 * room than one outbox (FW_OUTBOX_FRAMES) the main loop stops feeding the
 * application input (back-pressure): the queue never overflows.
 *
 * A fixed ring, no heap; not thread-safe.
 */
#ifndef CAN_TX_QUEUE_H
#define CAN_TX_QUEUE_H

#include <stddef.h>
#include <stdint.h>

#include "rins_can.h"

#define CAN_TX_QUEUE_CAPACITY 256u

typedef struct {
    rins_can_frame_t frames[CAN_TX_QUEUE_CAPACITY];
    size_t first;
    size_t count;
    uint64_t sent;      /**< frames the link took */
    uint64_t deferred;  /**< pumps that stopped at a full transmit queue (frames kept) */
    uint64_t failed;    /**< frames dropped for a hard error (invalid frame, I/O error) */
    uint64_t overflow;  /**< frames refused because the queue was full (never, with the back-pressure) */
    int last_error;     /**< the RINS_CAN_ERR_* of the last hard error (0: none yet) */
} can_tx_queue_t;

void can_tx_queue_init(can_tx_queue_t *q);

/** Appends a frame; 0, or -1 (counted in overflow) when the queue is full. */
int can_tx_queue_push(can_tx_queue_t *q, const rins_can_frame_t *frame);

/** Free places. */
size_t can_tx_queue_room(const can_tx_queue_t *q);

/** Hands queued frames to the link in order and flushes it, until the queue
 *  is empty or the link is busy.  Returns the frames handed over; *busy is
 *  set to 1 when frames (or a pending datagram) are left for a later pump. */
size_t can_tx_queue_pump(can_tx_queue_t *q, rins_can_link_t *link, int *busy);

#endif /* CAN_TX_QUEUE_H */
