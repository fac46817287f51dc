/*
 * fuzz_fw_app.c — the application on arbitrary sequences of CAN frames and
 * platform calls: IMU samples and encoder readings with sequence numbers
 * near the last one or anywhere, run control, frames of any id and length,
 * timeouts, acknowledgements, MAVLink parameters and commands; telemetry
 * packed into MAVLink as the platform would.
 *
 * Contracts: a call takes at most FW_APP_MAX_STEPS_PER_CALL navigation
 * steps (the work budget fw_app.h promises: a gap is filled over calls),
 * the outbox never holds more than its capacity, the step count adds up,
 * the navigation solution stays finite, every telemetry rate stays 0 or
 * in its range.
 */
#include "fuzz_support.h"

#include "fd_frame.h"
#include "fw_app.h"
#include "fw_mavlink.h"
#include "rins_can_db.h"

static fw_app_t app_storage;
static fw_outbox_t out_storage;
static fw_mavlink_t mav_storage;
static uint8_t stream[512];

static void discard(void *context, const uint8_t *bytes, size_t length)
{
    (void)context;
    (void)bytes;
    FUZZ_CONTRACT(length <= sizeof stream);
}

static void drain(fw_app_t *app, fw_outbox_t *out)
{
    size_t i;
    FUZZ_CONTRACT(out->n_frames <= FW_OUTBOX_FRAMES && out->n_texts <= FW_OUTBOX_TEXTS &&
                  out->n_telemetry <= FW_OUTBOX_TELEMETRY);
    for (i = 0; i < out->n_frames; ++i) {
        FUZZ_CONTRACT(rins_can_frame_check(&out->frames[i]) == RINS_CAN_OK);
    }
    for (i = 0; i < out->n_telemetry; ++i) {
        fw_mavlink_pack_telemetry(&mav_storage, app, &out->telemetry[i]);
    }
    for (i = 0; i < out->n_texts; ++i) {
        FUZZ_CONTRACT(strlen(out->texts[i].text) <= FW_TEXT_LEN);
        fw_mavlink_pack_text(&mav_storage, out->texts[i].severity, out->texts[i].text);
    }
    fw_mavlink_flush(&mav_storage);
    out->n_frames = 0u;
    out->n_texts = 0u;
    out->n_telemetry = 0u;
}

static int rate_ok(double hz, double step_s)
{
    return hz == 0.0 || (hz >= FW_TELEMETRY_MIN_HZ && hz <= FW_TELEMETRY_MAX_HZ && hz <= 1.0 / step_s * (1.0 + 1e-6));
}

/* A sequence number near the last one (most of the time) or anywhere. */
static uint32_t next_seq(fuzz_reader_t *r, uint32_t last)
{
    const uint8_t how = fuzz_u8(r);
    if (how < 200u) {
        return last + 1u + (uint32_t)(how % 8u) - 2u; /* last - 1 .. last + 6 */
    }
    if (how < 250u) {
        return last + (uint32_t)fuzz_u16(r);
    }
    return fuzz_u32(r);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader_t r = fuzz_reader(data, size);
    fw_app_t *app = &app_storage;
    fw_outbox_t *out = &out_storage;
    fw_config_t cfg;
    fw_mavlink_port_t port;
    char error[256];
    double now = 0.0;
    uint32_t seq = 0u;
    uint64_t steps = 0u;
    fw_config_default(&cfg);
    /* a smaller gap bound now and then: both sides of it get reached */
    cfg.link.max_gap_steps = (fuzz_u8(&r) < 128u) ? 1000u : 1u + (uint32_t)fuzz_u8(&r);
    memset(out, 0, sizeof *out);
    FUZZ_CONTRACT(fw_app_init(app, &cfg, error, sizeof error) == 0);
    port.context = NULL;
    port.send_stream = discard;
    port.send_reply = discard;
    FUZZ_CONTRACT(fw_mavlink_init(&mav_storage, 1u, 200u, stream, sizeof stream, &port) == FW_MAVLINK_OK);
    fw_app_hello(app, out);
    drain(app, out);
    while (fuzz_more(&r)) {
        const uint8_t kind = fuzz_u8(&r);
        uint32_t taken = 0u;
        now += (double)(fuzz_u8(&r) % 16u) * 0.01;
        switch (kind % 10u) {
        case 0:
        case 1:
        case 2: { /* IMU sample */
            struct rins_can_db_imu_sample_t m;
            rins_can_frame_t fr = fd_frame(RINS_CAN_DB_IMU_SAMPLE_FRAME_ID, NULL, RINS_CAN_DB_IMU_SAMPLE_LENGTH);
            seq = next_seq(&r, seq);
            m.seq = seq;
            m.status = fuzz_u8(&r);
            m.dtheta_1 = (int32_t)fuzz_u32(&r) >> (fuzz_u8(&r) % 32u);
            m.dtheta_2 = (int32_t)fuzz_u32(&r) >> 20;
            m.dtheta_3 = (int32_t)fuzz_u32(&r) >> 20;
            m.dv_1 = (int32_t)fuzz_u32(&r) >> 12;
            m.dv_2 = (int32_t)(97930000u + (fuzz_u32(&r) >> (fuzz_u8(&r) % 32u)));
            m.dv_3 = (int32_t)fuzz_u32(&r) >> 12;
            (void)rins_can_db_imu_sample_pack(fr.data, &m, sizeof fr.data);
            taken = fw_app_on_frame(app, &fr, now, out);
            break;
        }
        case 3: { /* encoder reading, mostly for the next sample */
            struct rins_can_db_tt_encoder_t m;
            rins_can_frame_t fr = fd_frame(RINS_CAN_DB_TT_ENCODER_FRAME_ID, NULL, RINS_CAN_DB_TT_ENCODER_LENGTH);
            m.seq = (fuzz_u8(&r) < 200u) ? seq + 1u : fuzz_u32(&r);
            m.angle = fuzz_u32(&r);
            m.rate = (int16_t)fuzz_u16(&r);
            m.status = fuzz_u8(&r);
            (void)rins_can_db_tt_encoder_pack(fr.data, &m, sizeof fr.data);
            taken = fw_app_on_frame(app, &fr, now, out);
            break;
        }
        case 4: { /* run control */
            struct rins_can_db_host_control_t m;
            rins_can_frame_t fr = fd_frame(RINS_CAN_DB_HOST_CONTROL_FRAME_ID, NULL, RINS_CAN_DB_HOST_CONTROL_LENGTH);
            m.command = fuzz_u8(&r) % 4u;
            m.last_seq = next_seq(&r, seq);
            (void)rins_can_db_host_control_pack(fr.data, &m, sizeof fr.data);
            taken = fw_app_on_frame(app, &fr, now, out);
            break;
        }
        case 5: { /* any frame */
            rins_can_frame_t fr = fd_frame(fuzz_u16(&r), NULL, fuzz_u8(&r));
            fr.extended = fuzz_u8(&r) & 1u;
            fr.fd = fuzz_u8(&r) & 1u;
            fr.id &= fr.extended ? RINS_CAN_EFF_MAX_ID : RINS_CAN_SFF_MAX_ID;
            fr.len = (uint8_t)(fr.len % (RINS_CAN_MAX_DATA + 1u));
            fuzz_bytes(&r, fr.data, fr.len);
            taken = fw_app_on_frame(app, &fr, now, out);
            break;
        }
        case 6:
            now += (double)fuzz_u8(&r) * 0.1;
            taken = fw_app_poll(app, now, out);
            break;
        case 7:
            fw_app_flush_ack(app, out);
            break;
        case 8: {
            const uint16_t index = (uint16_t)(fuzz_u8(&r) % (fw_app_param_count() + 2u));
            (void)fw_app_param_set(app, index, fuzz_float(&r));
            break;
        }
        default:
            (void)fw_app_command(app, (uint16_t)(31009u + fuzz_u8(&r) % 4u), fuzz_float(&r), out);
            break;
        }
        FUZZ_CONTRACT(taken <= FW_APP_MAX_STEPS_PER_CALL);
        steps += taken;
        FUZZ_CONTRACT(app->counters.steps == (uint32_t)steps);
        drain(app, out);
        {
            rins_solution_t sol;
            rins_ins_get_solution(&app->ins, &sol);
            FUZZ_CONTRACT(isfinite(sol.latitude_rad) && isfinite(sol.longitude_rad) && isfinite(sol.height_m) &&
                          isfinite(sol.velocity_enu_mps[0]) && isfinite(sol.velocity_enu_mps[1]) &&
                          isfinite(sol.q_b_n[0]) && isfinite(sol.q_b_n[3]));
        }
        {
            const fw_telemetry_config_t *t = &app->config.telemetry;
            const double step_s = app->config.nav.step_s;
            FUZZ_CONTRACT(rate_ok(t->attitude_hz, step_s) && rate_ok(t->position_hz, step_s) &&
                          rate_ok(t->imu_hz, step_s) && rate_ok(t->turntable_hz, step_s) &&
                          rate_ok(t->status_hz, step_s));
        }
    }
    fw_app_status_frames(app, out);
    drain(app, out);
    return 0;
}
