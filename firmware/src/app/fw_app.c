/*
 * fw_app.c — the application's frame handling: the outbox, start-up, fault
 * rules, navigation steps, turntable commands, telemetry scheduling and the
 * frames coming in (see fw_app.h; the lock-step sample sequence:
 * fw_app_sequence.c; parameters and commands: fw_app_params.c).
 */
#include "fw_app.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fw_internal.h"
#include "rins_can_db.h"

/* The encoder's 32-bit absolute count covers one turn. */
#define ENCODER_RAD_PER_COUNT (FW_TWO_PI / 4294967296.0)

/* ------------------------------------------------------------ the outbox */

void fw_app_frame(fw_app_t *app, fw_outbox_t *out, uint32_t id, const uint8_t *data, uint8_t len)
{
    rins_can_frame_t *f;
    if (out->n_frames >= FW_OUTBOX_FRAMES) {
        ++out->overflow;
        ++app->counters.outbox_overflow;
        return;
    }
    f = &out->frames[out->n_frames++];
    memset(f, 0, sizeof *f);
    f->id = id;
    f->fd = 1u;
    f->brs = 1u;
    f->len = len;
    memcpy(f->data, data, len);
}

void fw_app_text(fw_app_t *app, fw_outbox_t *out, uint8_t severity, const char *text)
{
    fw_text_t *t;
    if (out->n_texts >= FW_OUTBOX_TEXTS) {
        ++out->overflow;
        ++app->counters.outbox_overflow;
        return;
    }
    t = &out->texts[out->n_texts++];
    t->severity = severity;
    (void)snprintf(t->text, sizeof t->text, "%s", text);
}

/* A fault: flag it for this step and the next ack, announce it once per run. */
void fw_app_fault(fw_app_t *app, fw_outbox_t *out, uint16_t bit, const char *text)
{
    app->faults_step = (uint16_t)(app->faults_step | bit);
    app->faults_since_ack = (uint16_t)(app->faults_since_ack | bit);
    app->faults_since_status = (uint16_t)(app->faults_since_status | bit);
    if ((app->faults_announced & bit) == 0u) {
        app->faults_announced = (uint16_t)(app->faults_announced | bit);
        fw_app_text(app, out, FW_SEVERITY_WARNING, text);
    }
}

/* ----------------------------------------------------------------- frames */

static void send_ack(fw_app_t *app, fw_outbox_t *out, uint32_t seq)
{
    struct rins_can_db_fw_ack_t ack;
    uint8_t data[RINS_CAN_DB_FW_ACK_LENGTH];
    rins_solution_t sol;
    rins_ins_get_solution(&app->ins, &sol);
    ack.seq = seq;
    ack.health = (uint16_t)((sol.health & 0xFFu) | ((uint32_t)(app->faults_step | app->faults_since_ack) & 0xFFu) << 8);
    ack.faults = app->faults_since_ack;
    ack.commands = app->commands_issued;
    if (rins_can_db_fw_ack_pack(data, &ack, sizeof data) > 0) {
        fw_app_frame(app, out, RINS_CAN_DB_FW_ACK_FRAME_ID, data, (uint8_t)sizeof data);
    }
    app->faults_since_ack = 0u;
}

/* The core's turntable mode as the DBC's TT_COMMAND mode value (VAL_ 512
 * mode): the wire values are the DBC's, the enum is the core's. */
static uint8_t tt_mode_on_wire(rins_turntable_mode_t mode)
{
    switch (mode) {
    case RINS_TURNTABLE_RATE:
        return RINS_CAN_DB_TT_COMMAND_MODE_RATE_CHOICE;
    case RINS_TURNTABLE_POSITION:
        return RINS_CAN_DB_TT_COMMAND_MODE_POSITION_CHOICE;
    case RINS_TURNTABLE_MOVE:
        return RINS_CAN_DB_TT_COMMAND_MODE_MOVE_CHOICE;
    case RINS_TURNTABLE_STOP:
    default:
        return RINS_CAN_DB_TT_COMMAND_MODE_STOP_CHOICE;
    }
}

static void tt_command_frame(uint32_t seq, const rins_turntable_command_t *cmd, uint8_t data[RINS_CAN_DB_TT_COMMAND_LENGTH])
{
    struct rins_can_db_tt_command_t m;
    m.seq = seq;
    m.mode = tt_mode_on_wire(cmd->mode);
    m.rate = cmd->rate_rad_s;
    m.angle = cmd->angle_rad;
    (void)rins_can_db_tt_command_pack(data, &m, RINS_CAN_DB_TT_COMMAND_LENGTH);
}

void fw_app_status_frames(fw_app_t *app, fw_outbox_t *out)
{
    struct rins_can_db_fw_status_t s;
    struct rins_can_db_fw_status2_t s2;
    uint8_t data[RINS_CAN_DB_FW_STATUS_LENGTH];
    uint8_t data2[RINS_CAN_DB_FW_STATUS2_LENGTH];
    const fw_counters_t *c = &app->counters;
    s.imu_received = c->imu_received;
    s.imu_missing = c->imu_missing;
    s.imu_duplicate = c->imu_duplicate;
    s.imu_out_of_order = c->imu_out_of_order;
    s.encoder_stale = c->encoder_stale;
    s.encoder_jump = c->encoder_jump;
    s.unknown_frames = c->unknown_frames;
    s.malformed_frames = c->malformed_frames;
    s2.imu_timeouts = c->imu_timeouts;
    s2.steps = c->steps;
    s2.frames_sent = c->frames_sent;
    s2.samples_rejected = c->samples_rejected;
    s2.outbox_overflow = c->outbox_overflow;
    s2.imu_reordered = c->imu_reordered;
    if (rins_can_db_fw_status_pack(data, &s, sizeof data) > 0) {
        fw_app_frame(app, out, RINS_CAN_DB_FW_STATUS_FRAME_ID, data, (uint8_t)sizeof data);
    }
    if (rins_can_db_fw_status2_pack(data2, &s2, sizeof data2) > 0) {
        fw_app_frame(app, out, RINS_CAN_DB_FW_STATUS2_FRAME_ID, data2, (uint8_t)sizeof data2);
    }
    fw_app_link_status_frame(app, out);
}

/* ---------------------------------------------------------------- set-up */

/* The period of a rate in steps: 0 for off, saturated to [1, UINT32_MAX]
 * (the configuration keeps rates far inside: FW_TELEMETRY_MIN_HZ), so the
 * conversion is defined for every double. */
static uint32_t period_steps(double step_s, double hz)
{
    double n;
    if (!(hz > 0.0)) {
        return 0u;
    }
    n = floor(1.0 / (hz * step_s) + 0.5);
    if (!(n < 4294967295.0)) {
        return UINT32_MAX;
    }
    return (n < 1.0) ? 1u : (uint32_t)n;
}

void fw_app_refresh_periods(fw_app_t *app)
{
    const double step = app->config.nav.step_s;
    const fw_telemetry_config_t *t = &app->config.telemetry;
    app->every_attitude = period_steps(step, t->attitude_hz);
    app->every_position = period_steps(step, t->position_hz);
    app->every_imu = period_steps(step, t->imu_hz);
    app->every_turntable = period_steps(step, t->turntable_hz);
    app->every_status = period_steps(step, t->status_hz);
    app->every_can_status = period_steps(step, 1.0 / app->config.link.status_period_s);
    app->every_alignment = period_steps(step, t->alignment_hz);
}

static void describe(int code, const char *what, int index, char *error, size_t size)
{
    if (index >= 0) {
        (void)snprintf(error, size, "%s[%d]: out of range; allowed: %s", rins_status_field(code), index,
                       rins_status_range(code));
    } else {
        (void)snprintf(error, size, "%s: %s; allowed: %s", rins_status_field(code), what, rins_status_range(code));
    }
}

/* The scheme's first command is issued at step 0 from the initial encoder angle. */
void fw_app_prepare_hello(fw_app_t *app)
{
    rins_turntable_command_t first;
    uint8_t data[RINS_CAN_DB_TT_COMMAND_LENGTH];
    struct rins_can_db_fw_ack_t ack;
    uint8_t ack_data[RINS_CAN_DB_FW_ACK_LENGTH];
    rins_rotation_t probe = app->rotation;
    if (rins_rotation_update(&probe, 0.0, app->config.nav.encoder_angle_rad, &first) == 0) {
        first = rins_rotation_last_command(&probe);
    }
    app->rotation = probe; /* issued now: the scheduler does not issue it again at step 1 */
    tt_command_frame(0u, &first, data);
    memset(&app->hello[0], 0, sizeof app->hello);
    app->hello[0].id = RINS_CAN_DB_TT_COMMAND_FRAME_ID;
    app->hello[0].fd = 1u;
    app->hello[0].brs = 1u;
    app->hello[0].len = (uint8_t)sizeof data;
    memcpy(app->hello[0].data, data, sizeof data);
    ack.seq = 0u;
    ack.health = 0u;
    ack.faults = 0u;
    ack.commands = 0u;
    (void)rins_can_db_fw_ack_pack(ack_data, &ack, sizeof ack_data);
    app->hello[1].id = RINS_CAN_DB_FW_ACK_FRAME_ID;
    app->hello[1].fd = 1u;
    app->hello[1].brs = 1u;
    app->hello[1].len = (uint8_t)sizeof ack_data;
    memcpy(app->hello[1].data, ack_data, sizeof ack_data);
}

int fw_app_init(fw_app_t *app, const fw_config_t *config, char *error, size_t error_size)
{
    int rc;

    memset(app, 0, sizeof *app);
    app->config = *config;
    rc = fw_app_start_ins(app, config->nav.encoder_angle_rad);
    if (rc != RINS_OK) {
        fw_app_describe_config_error(app, rc, error, error_size);
        return -1;
    }
    rc = rins_rotation_init(&app->rotation, &config->rotation);
    if (rc != RINS_OK) {
        describe(rc, "out of range", -1, error, error_size);
        return -1;
    }
    if ((double)config->link.max_gap_steps * config->nav.step_s > FW_MAX_GAP_TIME_S) {
        (void)snprintf(error, error_size,
                       "link.max_gap_steps: %lu steps of %g s exceed %g s of simulated time; "
                       "allowed: link.max_gap_steps * step_s <= %g s",
                       (unsigned long)config->link.max_gap_steps, config->nav.step_s, FW_MAX_GAP_TIME_S,
                       FW_MAX_GAP_TIME_S);
        return -1;
    }
    app->origin.latitude_rad = config->nav.latitude_rad;
    app->origin.longitude_rad = config->nav.longitude_rad;
    app->origin.height_m = config->nav.height_m;
    fw_app_refresh_periods(app);
    fw_reorder_init(&app->reorder, config->link.reorder_depth, 1u);

    fw_app_prepare_hello(app);
    return 0;
}

void fw_app_hello(const fw_app_t *app, fw_outbox_t *out)
{
    size_t i;
    for (i = 0u; i < 2u && out->n_frames < FW_OUTBOX_FRAMES; ++i) {
        out->frames[out->n_frames++] = app->hello[i];
    }
}

/* --------------------------------------------------------------- stepping */

/* The encoder angle to use for the sample in slot (matched to it by seq), or
 * NaN (the core extrapolates).
 * A reading is checked against the prediction from the last accepted one
 * (its angle plus the last accepted rate times the steps since), so a gap in
 * the readings does not make every later reading look like a jump; after
 * link.encoder_stale_steps rejections in a row the reading is taken as the
 * new reference (the table really is there). */
double fw_app_encoder_for(fw_app_t *app, const fw_reorder_slot_t *slot, fw_outbox_t *out)
{
    double angle;
    double predicted;
    ++app->encoder_steps_since_used;
    if (!slot->have_encoder) {
        ++app->encoder_missed;
        if (app->encoder_missed >= app->config.link.encoder_stale_steps) {
            ++app->counters.encoder_stale;
            fw_app_fault(app, out, FW_FAULT_ENCODER_STALE, "turntable encoder stale: extrapolating");
        }
        return FW_NOT_A_NUMBER;
    }
    app->encoder_missed = 0u;
    if ((slot->encoder_status & 0x01u) != 0u) {
        ++app->counters.encoder_faults;
        fw_app_fault(app, out, FW_FAULT_ENCODER_FAULT, "turntable reports an encoder fault");
        return FW_NOT_A_NUMBER;
    }
    angle = (double)slot->encoder_counts * ENCODER_RAD_PER_COUNT;
    if (app->have_used_encoder) {
        predicted = app->last_used_encoder_rad + app->encoder_rate_step_rad * (double)app->encoder_steps_since_used;
        if (fabs(rins_wrap_pi(angle - predicted)) > app->config.link.encoder_jump_rad &&
            app->encoder_rejected_in_row < app->config.link.encoder_stale_steps) {
            ++app->encoder_rejected_in_row;
            ++app->counters.encoder_jump;
            fw_app_fault(app, out, FW_FAULT_ENCODER_JUMP, "turntable encoder jumped: reading rejected");
            return FW_NOT_A_NUMBER;
        }
        app->encoder_rate_step_rad =
            (app->encoder_rejected_in_row == 0u)
                ? rins_wrap_pi(angle - app->last_used_encoder_rad) / (double)app->encoder_steps_since_used
                : 0.0; /* re-referenced after a run of rejections: the rate is learnt again */
    }
    app->encoder_rejected_in_row = 0u;
    app->encoder_steps_since_used = 0u;
    app->last_used_encoder_rad = angle;
    app->have_used_encoder = 1;
    return angle;
}

static void telemetry_due(fw_app_t *app, fw_outbox_t *out)
{
    const uint32_t k = app->counters.steps;
    uint32_t kinds = 0u;
    fw_telemetry_item_t *item;
    rins_solution_t sol;
    if (app->every_attitude != 0u && k % app->every_attitude == 0u) {
        kinds |= FW_TEL_ATTITUDE;
    }
    if (app->every_position != 0u && k % app->every_position == 0u) {
        kinds |= FW_TEL_POSITION;
    }
    if (app->every_imu != 0u && k % app->every_imu == 0u) {
        kinds |= FW_TEL_IMU;
    }
    if (app->every_turntable != 0u && k % app->every_turntable == 0u) {
        kinds |= FW_TEL_TURNTABLE;
    }
    if (app->every_status != 0u && k % app->every_status == 0u) {
        kinds |= FW_TEL_STATUS;
    }
    if (app->every_alignment != 0u && k % app->every_alignment == 0u) {
        kinds |= FW_TEL_ALIGNMENT;
    }
    if (kinds == 0u) {
        return;
    }
    if (out->n_telemetry >= FW_OUTBOX_TELEMETRY) {
        ++out->overflow;
        ++app->counters.outbox_overflow;
        return;
    }
    item = &out->telemetry[out->n_telemetry++];
    item->kinds = kinds;
    item->faults = (uint16_t)(app->faults_since_status | fw_app_faults(app));
    if ((kinds & FW_TEL_STATUS) != 0u) {
        app->faults_since_status = 0u;
    }
    rins_ins_get_solution(&app->ins, &sol);
    rins_telemetry_compute(&sol, &app->origin, &item->telemetry);
    if ((kinds & FW_TEL_ALIGNMENT) != 0u) {
        fw_app_alignment_telemetry(app, out, &item->alignment);
    }
    /* Simulated time counts every step since start, across navigation resets. */
    item->telemetry.time_boot_ms = rins_telemetry_time_boot_ms((double)k * app->config.nav.step_s);
}

/* One navigation step for sample seq; gyro == NULL fills a missing sample
 * (the core holds the last increments).  Telemetry and status go out on the
 * steps of received samples only: a long gap fill must not flood the outbox. */
void fw_app_step(fw_app_t *app, uint32_t seq, const double *gyro, const double *accel, double encoder, fw_outbox_t *out)
{
    const int filling = (gyro == NULL);
    rins_imu_sample_t sample;
    rins_turntable_command_t command;
    int i;
    int rc;
    double time_s;
    for (i = 0; i < 3; ++i) {
        sample.gyro_counts[i] = (gyro != NULL) ? gyro[i] : FW_NOT_A_NUMBER;
        sample.accel_counts[i] = (accel != NULL) ? accel[i] : FW_NOT_A_NUMBER;
    }
    sample.encoder_angle_rad = encoder;
    rc = rins_ins_step(&app->ins, &sample);
    fw_app_alignment_step(app, out);
    if (!filling && (rc == RINS_ERR_SAMPLE_NOT_FINITE || rc == RINS_ERR_SAMPLE_OUT_OF_RANGE)) {
        ++app->counters.samples_rejected;
        fw_app_fault(app, out, FW_FAULT_SAMPLE_REJECTED, "IMU sample rejected by the navigation");
    }
    fw_app_check_navigation(app, rc, out);
    ++app->counters.steps;
    app->last_seq = seq;
    time_s = (double)app->counters.steps * app->config.nav.step_s;
    {
        rins_solution_t sol;
        rins_ins_get_solution(&app->ins, &sol);
        if (rins_rotation_update(&app->rotation, time_s, sol.encoder_angle_rad, &command) != 0) {
            uint8_t data[RINS_CAN_DB_TT_COMMAND_LENGTH];
            tt_command_frame(seq, &command, data);
            fw_app_frame(app, out, RINS_CAN_DB_TT_COMMAND_FRAME_ID, data, (uint8_t)sizeof data);
            ++app->commands_issued; /* FW_ACK.commands: the host knows when it has them all */
        }
    }
    if (filling) {
        return;
    }
    telemetry_due(app, out);
    if (app->every_can_status != 0u && app->counters.steps % app->every_can_status == 0u) {
        fw_app_status_frames(app, out);
    }
}

/* ------------------------------------------------------------- frames in */

static int length_ok(const rins_can_frame_t *frame, size_t expected)
{
    return frame->fd != 0u && frame->len == expected;
}

uint32_t fw_app_on_frame(fw_app_t *app, const rins_can_frame_t *frame, double now_s, fw_outbox_t *out)
{
    if (app->parked) {
        /* the platform must wait for fw_app_ready(): not lost silently */
        ++out->overflow;
        ++app->counters.outbox_overflow;
        return 0u;
    }
    if (frame->extended != 0u) {
        ++app->counters.unknown_frames;
        fw_app_fault(app, out, FW_FAULT_UNKNOWN_FRAME, "unknown CAN frame (extended id) ignored");
        return 0u;
    }
    switch (frame->id) {
    case RINS_CAN_DB_IMU_SAMPLE_FRAME_ID: {
        struct rins_can_db_imu_sample_t m;
        fw_reorder_slot_t data;
        if (!length_ok(frame, RINS_CAN_DB_IMU_SAMPLE_LENGTH) ||
            rins_can_db_imu_sample_unpack(&m, frame->data, frame->len) != 0) {
            break;
        }
        memset(&data, 0, sizeof data);
        data.gyro_counts[0] = m.dtheta_1;
        data.gyro_counts[1] = m.dtheta_2;
        data.gyro_counts[2] = m.dtheta_3;
        data.accel_counts[0] = m.dv_1;
        data.accel_counts[1] = m.dv_2;
        data.accel_counts[2] = m.dv_3;
        data.imu_status = m.status;
        ++app->counters.imu_received;
        app->last_imu_wall_s = now_s;
        app->timeout_active = 0;
        fw_app_on_sample_frame(app, 1, m.seq, &data, now_s, out);
        return fw_app_release(app, now_s, out);
    }
    case RINS_CAN_DB_TT_ENCODER_FRAME_ID: {
        struct rins_can_db_tt_encoder_t m;
        fw_reorder_slot_t data;
        if (!length_ok(frame, RINS_CAN_DB_TT_ENCODER_LENGTH) ||
            rins_can_db_tt_encoder_unpack(&m, frame->data, frame->len) != 0) {
            break;
        }
        memset(&data, 0, sizeof data);
        data.encoder_counts = m.angle;
        data.encoder_status = m.status;
        fw_app_on_sample_frame(app, 0, m.seq, &data, now_s, out);
        return fw_app_release(app, now_s, out);
    }
    case RINS_CAN_DB_HOST_CONTROL_FRAME_ID: {
        struct rins_can_db_host_control_t m;
        if (!length_ok(frame, RINS_CAN_DB_HOST_CONTROL_LENGTH) ||
            rins_can_db_host_control_unpack(&m, frame->data, frame->len) != 0) {
            break;
        }
        if (m.command == RINS_CAN_DB_HOST_CONTROL_COMMAND_RUN_END_CHOICE && !app->ended && !app->end_pending) {
            /* End of run: release (and fill) everything up to the last
             * sample sent, over as many calls as it takes, then report. */
            const uint32_t tail = m.last_seq + 1u - app->reorder.head; /* samples left, wrap-safe */
            app->end_pending = 1;
            app->end_seq = m.last_seq;
            app->end_fill = app->started && tail <= app->config.link.max_gap_steps + app->reorder.depth;
            if (!app->started || tail >= 0x80000000u) {
                app->end_seq = app->reorder.head - 1u; /* nothing to release */
                app->end_fill = 1;
            } else if (!app->end_fill) {
                ++app->counters.resyncs;
                fw_app_fault(app, out, FW_FAULT_RESYNC, "IMU run ended far past the last sample: not filled");
            }
            return fw_app_release(app, now_s, out);
        }
        if (m.command == RINS_CAN_DB_HOST_CONTROL_COMMAND_RUN_START_CHOICE) {
            fw_app_text(app, out, FW_SEVERITY_INFO, "run started");
        } else if (m.command == RINS_CAN_DB_HOST_CONTROL_COMMAND_ACK_REQUEST_CHOICE) {
            /* an acknowledgement asked for: the host lost one, or waits long */
            app->ack_pending = 1;
        }
        return 0u;
    }
    case RINS_CAN_DB_TT_COMMAND_FRAME_ID:
    case RINS_CAN_DB_FW_ACK_FRAME_ID:
    case RINS_CAN_DB_FW_STATUS_FRAME_ID:
    case RINS_CAN_DB_FW_STATUS2_FRAME_ID:
    case RINS_CAN_DB_FW_LINK_STATUS_FRAME_ID:
        /* Our own messages coming back (a bus with loopback): not for us. */
        return 0u;
    default:
        ++app->counters.unknown_frames;
        fw_app_fault(app, out, FW_FAULT_UNKNOWN_FRAME, "unknown CAN frame ignored");
        return 0u;
    }
    ++app->counters.malformed_frames;
    fw_app_fault(app, out, FW_FAULT_MALFORMED_FRAME, "malformed CAN frame ignored");
    return 0u;
}

void fw_app_flush_ack(fw_app_t *app, fw_outbox_t *out)
{
    if (app->ack_pending) {
        send_ack(app, out, app->last_seq);
        app->ack_pending = 0;
    }
}

uint32_t fw_app_poll(fw_app_t *app, double now_s, fw_outbox_t *out)
{
    /* Late samples: none for link.imu_timeout_s while none waits in the
     * reorder buffer (frames waiting for a missing one are the reorder
     * timeout's: that sample is missing, not late). */
    if (app->started && !app->ended && !app->timeout_active && app->reorder.occupied == 0u &&
        now_s - app->last_imu_wall_s > app->config.link.imu_timeout_s) {
        app->timeout_active = 1;
        ++app->counters.imu_timeouts;
        fw_app_fault(app, out, FW_FAULT_IMU_TIMEOUT, "IMU samples late (timeout)");
        app->faults_step = 0u; /* flagged in the next ack and SYS_STATUS */
    }
    return fw_app_release(app, now_s, out);
}

int fw_app_ready(const fw_app_t *app)
{
    return !app->parked;
}

int fw_app_pending(const fw_app_t *app)
{
    const fw_reorder_slot_t *head = fw_reorder_head(&app->reorder);
    return app->parked || app->end_pending || (head->have_imu && head->have_encoder);
}

uint16_t fw_app_faults(const fw_app_t *app)
{
    return (uint16_t)(app->faults_step | app->faults_since_ack | (app->timeout_active ? FW_FAULT_IMU_TIMEOUT : 0u));
}
