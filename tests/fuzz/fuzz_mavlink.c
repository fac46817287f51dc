/*
 * fuzz_mavlink.c — the MAVLink receive path (fw_mavlink_receive: bytes in,
 * parameters and commands handled, replies out) on arbitrary bytes and on
 * well-formed messages with arbitrary fields (parameter names and values,
 * commands, targets), split across calls anywhere.
 *
 * Contracts: each call answers at most fw_app_param_count() replies per
 * message it completed (a PARAM_REQUEST_LIST) and every reply is a whole
 * MAVLink message; the parameters keep to their ranges whatever was set
 * (telemetry rates 0 or in range; the rotation scheme one of four).
 */
#include "fuzz_support.h"

#include "fw_app.h"
#include "fw_mavlink.h"

static fw_app_t app_storage;
static fw_mavlink_t mav_storage;
static uint8_t stream[512];
static size_t replies;

static void on_stream(void *context, const uint8_t *bytes, size_t length)
{
    (void)context;
    (void)bytes;
    FUZZ_CONTRACT(length > 0u && length <= sizeof stream);
}

static void on_reply(void *context, const uint8_t *bytes, size_t length)
{
    (void)context;
    FUZZ_CONTRACT(length >= 12u && length <= MAVLINK_MAX_PACKET_LEN);
    FUZZ_CONTRACT(bytes[0] == MAVLINK_STX || bytes[0] == MAVLINK_STX_MAVLINK1);
    ++replies;
}

/* One well-formed message with fields from the input, serialised into buf. */
static uint16_t message(fuzz_reader_t *r, uint8_t buf[MAVLINK_MAX_PACKET_LEN])
{
    mavlink_message_t msg;
    mavlink_status_t status;
    char id[16];
    const uint8_t kind = fuzz_u8(r);
    const uint8_t target_system = (fuzz_u8(r) < 200u) ? 1u : fuzz_u8(r);
    const uint8_t target_component = (fuzz_u8(r) < 200u) ? 200u : fuzz_u8(r);
    memset(&status, 0, sizeof status);
    fuzz_bytes(r, id, sizeof id);
    if ((kind & 0x10u) != 0u) {
        /* a real name most of the time */
        char name[FW_PARAM_NAME_LEN + 1];
        float value;
        (void)fw_app_param_get(&app_storage, (uint16_t)(kind % fw_app_param_count()), name, &value);
        memset(id, 0, sizeof id);
        memcpy(id, name, strlen(name));
    }
    switch (kind % 5u) {
    case 0:
        (void)mavlink_msg_param_set_pack_status(255u, 190u, &status, &msg, target_system, target_component, id,
                                                fuzz_float(r), fuzz_u8(r));
        break;
    case 1:
        (void)mavlink_msg_param_request_read_pack_status(255u, 190u, &status, &msg, target_system, target_component,
                                                         id, (int16_t)fuzz_u16(r));
        break;
    case 2:
        (void)mavlink_msg_param_request_list_pack_status(255u, 190u, &status, &msg, target_system, target_component);
        break;
    case 3: {
        const uint16_t command = (fuzz_u8(r) < 200u) ? (uint16_t)(31010u + fuzz_u8(r) % 2u) : fuzz_u16(r);
        (void)mavlink_msg_command_long_pack_status(255u, 190u, &status, &msg, target_system, target_component, command,
                                                   fuzz_u8(r), fuzz_float(r), fuzz_float(r), 0.0f, 0.0f, 0.0f, 0.0f,
                                                   0.0f);
        break;
    }
    default:
        (void)mavlink_msg_heartbeat_pack_status(255u, 190u, &status, &msg, MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0u,
                                                0u, MAV_STATE_ACTIVE);
        break;
    }
    return mavlink_msg_to_send_buffer(buf, &msg);
}

static int rate_ok(double hz)
{
    return hz == 0.0 || (hz >= FW_TELEMETRY_MIN_HZ && hz <= FW_TELEMETRY_MAX_HZ);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader_t r = fuzz_reader(data, size);
    fw_config_t cfg;
    fw_outbox_t out;
    fw_mavlink_port_t port;
    char error[256];
    fw_config_default(&cfg);
    FUZZ_CONTRACT(fw_app_init(&app_storage, &cfg, error, sizeof error) == 0);
    port.context = NULL;
    port.send_stream = on_stream;
    port.send_reply = on_reply;
    FUZZ_CONTRACT(fw_mavlink_init(&mav_storage, 1u, 200u, stream, sizeof stream, &port) == FW_MAVLINK_OK);
    memset(&out, 0, sizeof out);
    while (fuzz_more(&r)) {
        uint8_t buf[2 * MAVLINK_MAX_PACKET_LEN];
        size_t n;
        size_t at = 0u;
        uint32_t received;
        if (fuzz_u8(&r) < 64u) {
            n = fuzz_u8(&r) % sizeof buf; /* raw bytes */
            fuzz_bytes(&r, buf, n);
        } else {
            n = message(&r, buf);
            if (fuzz_u8(&r) < 32u && n > 0u) {
                buf[fuzz_u8(&r) % n] ^= (uint8_t)(1u << (fuzz_u8(&r) % 8u)); /* a bit flipped */
            }
        }
        while (at < n) {
            /* split anywhere */
            size_t piece = 1u + fuzz_u8(&r) % 64u;
            if (piece > n - at) {
                piece = n - at;
            }
            received = mav_storage.received;
            replies = 0u;
            fw_mavlink_receive(&mav_storage, &app_storage, buf + at, piece, &out);
            FUZZ_CONTRACT(replies <= (size_t)(mav_storage.received - received) * fw_app_param_count());
            at += piece;
            out.n_frames = 0u;
            out.n_texts = 0u;
            out.n_telemetry = 0u;
        }
        fw_mavlink_flush(&mav_storage);
        {
            const fw_telemetry_config_t *t = &app_storage.config.telemetry;
            FUZZ_CONTRACT(rate_ok(t->attitude_hz) && rate_ok(t->position_hz) && rate_ok(t->imu_hz) &&
                          rate_ok(t->turntable_hz) && rate_ok(t->status_hz));
            FUZZ_CONTRACT((int)app_storage.config.rotation.scheme >= 0 && (int)app_storage.config.rotation.scheme <= 3);
            FUZZ_CONTRACT(app_storage.every_attitude == 0u || app_storage.every_attitude <= 100000u);
        }
    }
    return 0;
}
