/*
 * can_tx_queue.c — frames kept until the CAN link takes them (see can_tx_queue.h).
 */
#include "can_tx_queue.h"

#include <string.h>

void can_tx_queue_init(can_tx_queue_t *q)
{
    memset(q, 0, sizeof *q);
}

int can_tx_queue_push(can_tx_queue_t *q, const rins_can_frame_t *frame)
{
    if (q->count >= CAN_TX_QUEUE_CAPACITY) {
        ++q->overflow;
        return -1;
    }
    q->frames[(q->first + q->count) % CAN_TX_QUEUE_CAPACITY] = *frame;
    ++q->count;
    return 0;
}

size_t can_tx_queue_room(const can_tx_queue_t *q)
{
    return CAN_TX_QUEUE_CAPACITY - q->count;
}

size_t can_tx_queue_pump(can_tx_queue_t *q, rins_can_link_t *link, int *busy)
{
    size_t handed = 0u;
    int rc;
    *busy = 0;
    while (q->count > 0u) {
        rc = rins_can_send(link, &q->frames[q->first]);
        if (rc == RINS_CAN_ERR_TX_BUSY) {
            ++q->deferred;
            *busy = 1;
            return handed;
        }
        if (rc == RINS_CAN_OK) {
            ++q->sent;
            ++handed;
        } else {
            ++q->failed;
            q->last_error = rc;
        }
        q->first = (q->first + 1u) % CAN_TX_QUEUE_CAPACITY;
        --q->count;
    }
    rc = rins_can_flush(link);
    if (rc == RINS_CAN_ERR_TX_BUSY) {
        ++q->deferred;
        *busy = 1;
    } else if (rc != RINS_CAN_OK) {
        ++q->failed; /* a datagram of frames that could not go out */
        q->last_error = rc;
    }
    return handed;
}
