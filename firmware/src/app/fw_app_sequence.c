/*
 * fw_app_sequence.c — the lock-step sample sequence: IMU samples and encoder
 * readings filed by seq in the reorder buffer (fw_reorder.h), frames parked
 * while the head must move first, duplicates and late frames counted, and
 * the head released when it is complete or must go (buffer full, reorder
 * timeout, run end, resynchronisation), within the work budget of one call
 * (FW_APP_MAX_STEPS_PER_CALL; see fw_app.h, docs/can.md).  The steps
 * themselves are fw_app.c's.
 */
#include "fw_app.h"

#include <stdio.h>
#include <string.h>

#include "fw_internal.h"

/* Room in the outbox for one more step: a step may add a TT_COMMAND, two
 * status frames and one telemetry item; stepping waits for a drain rather
 * than overflow (fault texts are rare, once per kind, and only counted). */
static int outbox_has_room(const fw_outbox_t *out)
{
    return out->n_frames + 4u <= FW_OUTBOX_FRAMES && out->n_telemetry < FW_OUTBOX_TELEMETRY;
}

/* Steps the head sample with what it has (its IMU sample, its encoder
 * reading if in), or fills it when its IMU sample is missing; skip (a
 * resynchronisation) releases an empty head without a step. */
static void release_head(fw_app_t *app, fw_outbox_t *out, int skip)
{
    const fw_reorder_slot_t *slot = fw_reorder_head(&app->reorder);
    const uint32_t seq = app->reorder.head;
    if (slot->have_imu) {
        const double gyro[3] = {(double)slot->gyro_counts[0], (double)slot->gyro_counts[1], (double)slot->gyro_counts[2]};
        const double accel[3] = {(double)slot->accel_counts[0], (double)slot->accel_counts[1],
                                 (double)slot->accel_counts[2]};
        if ((slot->imu_status & 0x03u) != 0u) {
            ++app->counters.imu_saturated;
            fw_app_fault(app, out, FW_FAULT_IMU_SATURATED, "IMU count saturated");
        }
        fw_app_step(app, seq, gyro, accel, fw_app_encoder_for(app, slot, out), out);
        fw_reorder_release(&app->reorder, 1);
    } else if (skip) {
        fw_reorder_release(&app->reorder, 0);
        app->last_seq = seq;
        return;
    } else {
        ++app->counters.imu_missing;
        fw_app_fault(app, out, FW_FAULT_IMU_GAP, "IMU samples missing: held the last increments");
        fw_app_step(app, seq, NULL, NULL, FW_NOT_A_NUMBER, out);
        fw_reorder_release(&app->reorder, 0);
    }
    app->ack_pending = 1;
    app->faults_step = 0u;
}

/* Files one IMU sample or encoder reading under its seq (the frame is in the
 * window: fw_reorder_place() == IN_WINDOW). */
static void file_in_window(fw_app_t *app, int is_imu, uint32_t seq, const fw_reorder_slot_t *data, double now_s,
                           fw_outbox_t *out)
{
    fw_reorder_slot_t *slot = fw_reorder_slot(&app->reorder, seq);
    const int was_empty = !slot->have_imu && !slot->have_encoder;
    if (is_imu) {
        if (slot->have_imu) {
            ++app->counters.imu_duplicate;
            fw_app_fault(app, out, FW_FAULT_IMU_DUPLICATE, "IMU sample repeated: dropped");
            app->ack_pending = 1;
            app->faults_step = 0u;
            return;
        }
        memcpy(slot->gyro_counts, data->gyro_counts, sizeof slot->gyro_counts);
        memcpy(slot->accel_counts, data->accel_counts, sizeof slot->accel_counts);
        slot->imu_status = data->imu_status;
        slot->have_imu = 1u;
        if (app->have_imu_seq && seq - app->highest_imu_seq >= 0x80000000u) {
            /* a later sample came first: absorbed here, not a fault */
            ++app->counters.imu_reordered;
            if (!app->reorder_announced) {
                app->reorder_announced = 1;
                fw_app_text(app, out, FW_SEVERITY_INFO, "IMU frames out of order: re-sequenced");
            }
        } else {
            app->highest_imu_seq = seq;
            app->have_imu_seq = 1;
        }
    } else {
        if (slot->have_encoder) {
            return; /* the same reading again: nothing new */
        }
        slot->encoder_counts = data->encoder_counts;
        slot->encoder_status = data->encoder_status;
        slot->have_encoder = 1u;
    }
    if (was_empty) {
        fw_reorder_touch(&app->reorder, slot, now_s);
    }
}

/* A frame whose sample was released already: a duplicate of a stepped
 * sample, or too late for one that was filled. */
static void on_released(fw_app_t *app, int is_imu, uint32_t seq, fw_outbox_t *out)
{
    if (!is_imu) {
        return; /* a reading too late (its sample counted stale) or again: nothing to do */
    }
    if (fw_reorder_was_stepped(&app->reorder, seq)) {
        ++app->counters.imu_duplicate;
        fw_app_fault(app, out, FW_FAULT_IMU_DUPLICATE, "IMU sample repeated: dropped");
        app->ack_pending = 1;
    } else {
        ++app->counters.imu_out_of_order;
        fw_app_fault(app, out, FW_FAULT_IMU_OUT_OF_ORDER, "IMU sample out of order: dropped");
    }
    app->faults_step = 0u;
}

/* An IMU sample or encoder reading for seq, at wall time now_s. */
void fw_app_on_sample_frame(fw_app_t *app, int is_imu, uint32_t seq, const fw_reorder_slot_t *data, double now_s,
                            fw_outbox_t *out)
{
    if (!app->started) {
        app->started = 1;
    }
    switch (fw_reorder_place(&app->reorder, seq)) {
    case FW_REORDER_RELEASED:
        on_released(app, is_imu, seq, out);
        return;
    case FW_REORDER_IN_WINDOW:
        file_in_window(app, is_imu, seq, data, now_s, out);
        return;
    case FW_REORDER_AHEAD:
    default:
        /* The head must move first: park the frame (one at most; the
         * platform stops giving frames while one is parked). */
        app->parked = 1;
        app->parked_is_imu = is_imu;
        app->parked_seq = seq;
        app->parked_frame = *data;
        app->parked_frame.first_seen_s = now_s;
        if (fw_reorder_ahead(&app->reorder, seq) - app->reorder.depth >= app->config.link.max_gap_steps) {
            app->resync_pending = 1;
            ++app->counters.resyncs;
            fw_app_fault(app, out, FW_FAULT_RESYNC,
                         (app->counters.steps == 0u) ? "IMU stream starts past sample 1: resynchronised"
                                                     : "IMU sequence jumped: resynchronised");
        }
        return;
    }
}

/* The sample at the head must be released now although a frame of it (or
 * an earlier one) is missing: the buffer is full, the run ends, or the
 * oldest frame waiting is older than link.reorder_timeout_s. */
static int head_forced(const fw_app_t *app, double now_s)
{
    double oldest;
    if (app->parked && !app->resync_pending) {
        return 1;
    }
    if (app->end_pending && fw_reorder_ahead(&app->reorder, app->end_seq) < 0x80000000u) {
        return app->end_fill || app->reorder.occupied > 0u;
    }
    oldest = fw_reorder_oldest_s(&app->reorder);
    return oldest >= 0.0 && now_s - oldest > app->config.link.reorder_timeout_s;
}

/* The run end is complete once every sample through end_seq is released. */
static void finish_end(fw_app_t *app, fw_outbox_t *out)
{
    char text[FW_TEXT_LEN + 1];
    app->end_pending = 0;
    app->ended = 1;
    fw_app_flush_ack(app, out);
    fw_app_status_frames(app, out);
    (void)snprintf(text, sizeof text, "run ended: %lu samples, %lu missing", (unsigned long)app->counters.imu_received,
                   (unsigned long)app->counters.imu_missing);
    fw_app_text(app, out, FW_SEVERITY_NOTICE, text);
}

/* Releases what can or must be released, at most FW_APP_MAX_STEPS_PER_CALL
 * steps and while the outbox has room; returns the steps taken. */
uint32_t fw_app_release(fw_app_t *app, double now_s, fw_outbox_t *out)
{
    uint32_t steps = 0u;
    uint32_t turns = 0u; /* releases without a step (resync skips) count too: bounded either way */
    while (turns < FW_APP_MAX_STEPS_PER_CALL && outbox_has_room(out)) {
        const fw_reorder_slot_t *head = fw_reorder_head(&app->reorder);
        if (app->parked) {
            if (app->resync_pending && app->reorder.occupied == 0u) {
                fw_reorder_jump(&app->reorder, app->parked_seq);
                app->last_seq = app->parked_seq - 1u;
                app->resync_pending = 0;
            }
            if (fw_reorder_place(&app->reorder, app->parked_seq) == FW_REORDER_IN_WINDOW) {
                app->parked = 0;
                file_in_window(app, app->parked_is_imu, app->parked_seq, &app->parked_frame,
                               app->parked_frame.first_seen_s, out);
                continue;
            }
        }
        if (app->end_pending && (app->end_fill ? fw_reorder_ahead(&app->reorder, app->end_seq) >= 0x80000000u
                                               : app->reorder.occupied == 0u)) {
            finish_end(app, out);
            break;
        }
        ++turns;
        if (head->have_imu && head->have_encoder) {
            release_head(app, out, 0);
            ++steps;
        } else if (app->resync_pending || (app->end_pending && !app->end_fill)) {
            if (!head->have_imu && app->reorder.occupied == 0u) {
                continue; /* nothing kept: the jump comes next turn */
            }
            steps += head->have_imu ? 1u : 0u;
            release_head(app, out, 1);
        } else if (head_forced(app, now_s)) {
            release_head(app, out, 0);
            ++steps;
        } else {
            break;
        }
    }
    return steps;
}
