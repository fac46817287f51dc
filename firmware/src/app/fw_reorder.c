/*
 * fw_reorder.c — the reorder buffer: frames kept by sample seq (see fw_reorder.h).
 */
#include "fw_reorder.h"

#include <string.h>

static uint32_t index_of(uint32_t seq)
{
    return seq % FW_REORDER_CAPACITY;
}

void fw_reorder_init(fw_reorder_t *r, uint32_t depth, uint32_t first_seq)
{
    memset(r, 0, sizeof *r);
    r->depth = (depth < 1u) ? 1u : (depth > FW_REORDER_CAPACITY ? FW_REORDER_CAPACITY : depth);
    r->head = first_seq;
}

uint32_t fw_reorder_ahead(const fw_reorder_t *r, uint32_t seq)
{
    return seq - r->head;
}

fw_reorder_place_t fw_reorder_place(const fw_reorder_t *r, uint32_t seq)
{
    const uint32_t ahead = seq - r->head;
    if (ahead >= 0x80000000u) {
        return FW_REORDER_RELEASED;
    }
    return (ahead < r->depth) ? FW_REORDER_IN_WINDOW : FW_REORDER_AHEAD;
}

fw_reorder_slot_t *fw_reorder_slot(fw_reorder_t *r, uint32_t seq)
{
    return &r->slots[index_of(seq)];
}

void fw_reorder_touch(fw_reorder_t *r, fw_reorder_slot_t *slot, double now_s)
{
    slot->first_seen_s = now_s;
    ++r->occupied;
}

const fw_reorder_slot_t *fw_reorder_head(const fw_reorder_t *r)
{
    return &r->slots[index_of(r->head)];
}

void fw_reorder_release(fw_reorder_t *r, int stepped_with_imu)
{
    fw_reorder_slot_t *slot = &r->slots[index_of(r->head)];
    const uint32_t i = index_of(r->head);
    const uint32_t bit = 1u << (i % 32u);
    if (slot->have_imu || slot->have_encoder) {
        --r->occupied;
    }
    memset(slot, 0, sizeof *slot);
    if (stepped_with_imu) {
        r->stepped[i / 32u] |= bit;
    } else {
        r->stepped[i / 32u] &= ~bit;
    }
    ++r->head;
}

int fw_reorder_was_stepped(const fw_reorder_t *r, uint32_t seq)
{
    const uint32_t behind = r->head - seq; /* 1 for the last one released */
    const uint32_t i = index_of(seq);
    if (behind == 0u || behind > FW_REORDER_CAPACITY) {
        return 0;
    }
    return (r->stepped[i / 32u] >> (i % 32u)) & 1u ? 1 : 0;
}

double fw_reorder_oldest_s(const fw_reorder_t *r)
{
    uint32_t k;
    if (r->occupied == 0u) {
        return -1.0;
    }
    for (k = 0u; k < r->depth; ++k) {
        const fw_reorder_slot_t *slot = &r->slots[index_of(r->head + k)];
        if (slot->have_imu || slot->have_encoder) {
            return slot->first_seen_s;
        }
    }
    return -1.0;
}

void fw_reorder_jump(fw_reorder_t *r, uint32_t seq)
{
    r->head = seq;
}
