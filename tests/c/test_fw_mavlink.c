/*
 * test_fw_mavlink.c — the app's MAVLink component without sockets: a ground
 * station's PARAM_*, COMMAND_* and other messages, packed with mavgen's
 * generated functions (signed with its signing code where a key is set), go
 * in as bytes; what comes out through the port is decoded with mavgen's
 * parser and checked against what MAVLink (the common message set, the
 * STATUSTEXT chunking rule, the FTP and mission protocols, signing) and the
 * parameter table (docs/firmware.md) say it must be.
 */
#include "test_support.h"

#include <string.h>

#include "fw_app.h"
#include "fw_mavlink.h"
#include "rins_can_db.h"

#define GCS_SYSTEM 255u
#define GCS_COMPONENT 190u
#define FW_SYSTEM 1u
#define FW_COMPONENT 1u /* MAV_COMP_ID_AUTOPILOT1, the default */
#define MAX_REPLIES 64
#define MAX_MESSAGES 64
#define STREAM_BYTES 8192
#define KEY_TIME 3000000000000ull /* a signing timestamp: about 9.5 years after 2015 */
/* A small stream buffer, so that telemetry fills it several times. */
#define FW_MAVLINK_TEST_STREAM (MAVLINK_MAX_PACKET_LEN + 40)

/* The platform side: collects what the component hands to its port. */
typedef struct {
    mavlink_message_t replies[MAX_REPLIES];
    size_t n_replies;
    uint8_t stream[STREAM_BYTES];
    size_t stream_len;
    size_t stream_calls;
    size_t largest_stream_call;
} port_log_t;

typedef struct {
    fw_app_t app;
    fw_outbox_t out;
    fw_mavlink_t mav;
    uint8_t stream_buffer[FW_MAVLINK_TEST_STREAM];
    port_log_t log;
    mavlink_status_t gcs_status;
    mavlink_signing_t gcs_signing;
} fixture_t;

/* Decodes whole messages from bytes; returns how many (fails on leftovers). */
static size_t decode(const uint8_t *bytes, size_t length, mavlink_message_t *messages, size_t max)
{
    mavlink_status_t status;
    mavlink_message_t work;
    size_t i;
    size_t n = 0u;
    memset(&status, 0, sizeof status);
    memset(&work, 0, sizeof work);
    for (i = 0u; i < length; ++i) {
        mavlink_message_t msg;
        const uint8_t r = mavlink_frame_char_buffer(&work, &status, bytes[i], &msg, NULL);
        assert_true(r == MAVLINK_FRAMING_INCOMPLETE || r == MAVLINK_FRAMING_OK);
        if (r == MAVLINK_FRAMING_OK) {
            assert_true(n < max);
            messages[n++] = msg;
        }
    }
    assert_int_equal(status.parse_state, MAVLINK_PARSE_STATE_IDLE); /* nothing cut off */
    return n;
}

static void on_stream(void *context, const uint8_t *bytes, size_t length)
{
    port_log_t *log = context;
    assert_true(log->stream_len + length <= sizeof log->stream);
    memcpy(log->stream + log->stream_len, bytes, length);
    log->stream_len += length;
    ++log->stream_calls;
    if (length > log->largest_stream_call) {
        log->largest_stream_call = length;
    }
}

static void on_reply(void *context, const uint8_t *bytes, size_t length)
{
    port_log_t *log = context;
    /* one message per reply */
    assert_int_equal(decode(bytes, length, &log->replies[log->n_replies], MAX_REPLIES - log->n_replies), 1u);
    ++log->n_replies;
}

/* Everything handed to the port's stream so far, decoded, in wire order. */
static size_t wire(fixture_t *f, mavlink_message_t *messages, size_t max);

static fixture_t *setup(void)
{
    static fixture_t f; /* the app is large: keep it off the test's stack */
    fw_config_t cfg;
    fw_mavlink_port_t port;
    char error[256];
    memset(&f, 0, sizeof f);
    fw_config_default(&cfg);
    assert_int_equal(fw_app_init(&f.app, &cfg, error, sizeof error), 0);
    port.context = &f.log;
    port.send_stream = on_stream;
    port.send_reply = on_reply;
    assert_int_equal(cfg.system_id, FW_SYSTEM);
    assert_int_equal(cfg.component_id, FW_COMPONENT);
    assert_int_equal(fw_mavlink_init(&f.mav, cfg.system_id, cfg.component_id, f.stream_buffer, sizeof f.stream_buffer,
                                     &port),
                     FW_MAVLINK_OK);
    return &f;
}

static size_t wire(fixture_t *f, mavlink_message_t *messages, size_t max)
{
    fw_mavlink_flush(&f->mav);
    return decode(f->log.stream, f->log.stream_len, messages, max);
}

/* Sequence numbers strictly increasing (mod 256) over the messages, in order. */
static void assert_sequence_strictly_increasing(const mavlink_message_t *messages, size_t n)
{
    size_t i;
    for (i = 1u; i < n; ++i) {
        if (messages[i].seq != (uint8_t)(messages[i - 1u].seq + 1u)) {
            fail_msg("message %u (id %u) has seq %u after seq %u", (unsigned)i, (unsigned)messages[i].msgid,
                     (unsigned)messages[i].seq, (unsigned)messages[i - 1u].seq);
        }
    }
}

/* What a GCS sends: the message as bytes, into the component. */
static void receive(fixture_t *f, const mavlink_message_t *msg)
{
    uint8_t bytes[MAVLINK_MAX_PACKET_LEN];
    const uint16_t n = mavlink_msg_to_send_buffer(bytes, msg);
    fw_mavlink_receive(&f->mav, &f->app, bytes, n, &f->out);
}

/* A parameter id field: the pack functions copy all 16 bytes. */
static void param_id(char id[MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN], const char *name)
{
    memset(id, 0, MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN);
    memcpy(id, name, strlen(name));
}

static void param_set(fixture_t *f, uint8_t target_system, const char *name, float value)
{
    mavlink_message_t msg;
    char id[MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN];
    param_id(id, name);
    (void)mavlink_msg_param_set_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, target_system, FW_COMPONENT,
                                            id, value, MAV_PARAM_TYPE_REAL32);
    receive(f, &msg);
}

static void command(fixture_t *f, uint16_t cmd, float param1)
{
    mavlink_message_t msg;
    (void)mavlink_msg_command_long_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM, FW_COMPONENT,
                                               cmd, 0u, param1, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f);
    receive(f, &msg);
}

static mavlink_param_value_t param_reply(const fixture_t *f, size_t i)
{
    mavlink_param_value_t v;
    assert_true(i < f->log.n_replies);
    assert_int_equal(f->log.replies[i].msgid, MAVLINK_MSG_ID_PARAM_VALUE);
    assert_int_equal(f->log.replies[i].sysid, FW_SYSTEM);
    assert_int_equal(f->log.replies[i].compid, FW_COMPONENT);
    mavlink_msg_param_value_decode(&f->log.replies[i], &v);
    return v;
}

static int stream_has_text(fixture_t *f, const char *what)
{
    mavlink_message_t messages[MAX_MESSAGES];
    size_t i;
    const size_t n = wire(f, messages, MAX_MESSAGES);
    for (i = 0u; i < n; ++i) {
        if (messages[i].msgid == MAVLINK_MSG_ID_STATUSTEXT) {
            char text[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN + 1];
            memset(text, 0, sizeof text);
            (void)mavlink_msg_statustext_get_text(&messages[i], text);
            if (strstr(text, what) != NULL) {
                return 1;
            }
        }
    }
    return 0;
}

static void test_param_set_is_answered_with_the_value_in_force(void **state)
{
    fixture_t *f = setup();
    mavlink_param_value_t v;
    (void)state;
    param_set(f, 1u, "TEL_ATT_HZ", 5.0f);
    assert_int_equal(f->log.n_replies, 1u);
    v = param_reply(f, 0u);
    assert_memory_equal(v.param_id, "TEL_ATT_HZ\0", 11u);
    assert_true(v.param_value == 5.0f);
    assert_int_equal(v.param_type, MAV_PARAM_TYPE_REAL32);
    assert_int_equal(v.param_count, 42u);
    assert_int_equal(v.param_index, (uint16_t)fw_app_param_find("TEL_ATT_HZ"));
    /* 5 Hz at the 100 Hz sample rate: every 20th step */
    assert_int_equal(f->app.every_attitude, 20u);

    /* out of range: refused with a warning, answered with the unchanged value */
    param_set(f, 0u, "ROT_SCHEME", 7.0f); /* system 0: broadcast */
    assert_int_equal(f->log.n_replies, 2u);
    v = param_reply(f, 1u);
    assert_memory_equal(v.param_id, "ROT_SCHEME\0", 11u);
    assert_true(v.param_value == 1.0f); /* continuous, the default */
    assert_true(stream_has_text(f, "ROT_SCHEME: value 7 out of range"));

    /* an unknown name: a warning, no PARAM_VALUE */
    param_set(f, 1u, "NO_SUCH", 1.0f);
    assert_int_equal(f->log.n_replies, 2u);
    assert_true(stream_has_text(f, "NO_SUCH: no such parameter"));

    /* for another system: ignored */
    param_set(f, 2u, "TEL_ATT_HZ", 1.0f);
    assert_int_equal(f->log.n_replies, 2u);
    assert_int_equal(f->app.every_attitude, 20u);
}

static void test_param_request_list_and_read(void **state)
{
    fixture_t *f = setup();
    mavlink_message_t msg;
    char id[MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN];
    uint16_t i;
    (void)state;
    (void)mavlink_msg_param_request_list_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM,
                                                     FW_COMPONENT);
    receive(f, &msg);
    assert_int_equal(f->log.n_replies, 42u); /* docs/hil.md: 9 + 7 start-up + 26 calibration */
    /* once on the wire too: 42 PARAM_VALUE in the stream, nothing else */
    {
        mavlink_message_t messages[MAX_MESSAGES];
        assert_int_equal(wire(f, messages, MAX_MESSAGES), 42u);
        for (i = 0u; i < 42u; ++i) {
            assert_int_equal(messages[i].msgid, MAVLINK_MSG_ID_PARAM_VALUE);
            mavlink_param_value_t v; /* decoded: the getters read unaligned fields of an array element */
            mavlink_msg_param_value_decode(&messages[i], &v);
            assert_int_equal(v.param_index, i);
        }
    }
    for (i = 0u; i < 42u; ++i) {
        const mavlink_param_value_t v = param_reply(f, i);
        char name[MAVLINK_MSG_PARAM_VALUE_FIELD_PARAM_ID_LEN + 1];
        memset(name, 0, sizeof name);
        memcpy(name, v.param_id, MAVLINK_MSG_PARAM_VALUE_FIELD_PARAM_ID_LEN);
        assert_int_equal(v.param_index, i);
        assert_int_equal(v.param_count, 42u);
        assert_int_equal(fw_app_param_find(name), (int)i);
        if (strcmp(name, "ROT_RATE_DPS") == 0) {
            assert_near(v.param_value, 6.0, 1e-6); /* the default 6 deg/s */
        }
    }
    param_id(id, "TEL_TT_HZ");
    (void)mavlink_msg_param_request_read_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM,
                                                     FW_COMPONENT, id, -1);
    receive(f, &msg);
    assert_int_equal(f->log.n_replies, 43u);
    assert_true(param_reply(f, 42u).param_value == 2.0f); /* the default 2 Hz */
}

static void test_command_long_is_acknowledged(void **state)
{
    fixture_t *f = setup();
    mavlink_command_ack_t ack;
    (void)state;
    command(f, FW_CMD_ROTATION, 0.0f);
    assert_int_equal(f->log.n_replies, 1u);
    assert_int_equal(f->log.replies[0].msgid, MAVLINK_MSG_ID_COMMAND_ACK);
    mavlink_msg_command_ack_decode(&f->log.replies[0], &ack);
    assert_int_equal(ack.command, FW_CMD_ROTATION);
    assert_int_equal(ack.result, MAV_RESULT_ACCEPTED);
    assert_int_equal(ack.target_system, GCS_SYSTEM);
    assert_int_equal(ack.target_component, GCS_COMPONENT);
    assert_int_equal(f->app.rotation.running, 0);
    assert_int_equal(f->out.n_texts, 1u);
    assert_string_equal(f->out.texts[0].text, "rotation stopped");

    command(f, 400u, 1.0f); /* MAV_CMD_DO_SET_MODE: not ours */
    assert_int_equal(f->log.n_replies, 2u);
    mavlink_msg_command_ack_decode(&f->log.replies[1], &ack);
    assert_int_equal(ack.command, 400u);
    assert_int_equal(ack.result, MAV_RESULT_UNSUPPORTED);
}

static void test_bytes_in_any_split_and_a_corrupt_message(void **state)
{
    fixture_t *f = setup();
    mavlink_message_t msg;
    uint8_t bytes[2 * MAVLINK_MAX_PACKET_LEN];
    uint16_t n;
    size_t i;
    (void)state;
    (void)mavlink_msg_command_long_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM,
                                               FW_COMPONENT, FW_CMD_NAV_RESET, 0u, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                               0.0f);
    n = mavlink_msg_to_send_buffer(bytes, &msg);
    memcpy(bytes + n, bytes, n);
    bytes[n - 1u] ^= 0xFFu; /* the first copy's CRC broken */
    for (i = 0u; i < 2u * n; ++i) {
        fw_mavlink_receive(&f->mav, &f->app, &bytes[i], 1u, &f->out); /* a byte at a time */
    }
    assert_int_equal(f->mav.parse_errors, 1u);
    assert_int_equal(f->mav.received, 1u);
    assert_int_equal(f->log.n_replies, 1u); /* the intact copy, acknowledged */
    assert_int_equal(f->log.replies[0].msgid, MAVLINK_MSG_ID_COMMAND_ACK);
}

static void test_stream_goes_out_in_whole_messages(void **state)
{
    fixture_t *f = setup();
    fw_telemetry_item_t item;
    mavlink_message_t messages[64];
    mavlink_heartbeat_t hb;
    size_t n;
    int k;
    (void)state;
    memset(&item, 0, sizeof item);
    item.kinds = FW_TEL_ATTITUDE | FW_TEL_POSITION | FW_TEL_IMU | FW_TEL_TURNTABLE | FW_TEL_STATUS;
    for (k = 0; k < 5; ++k) {
        fw_mavlink_pack_telemetry(&f->mav, &f->app, &item);
    }
    /* 5 x 9 messages do not fit the small buffer: handed over as it fills
     * (each time whole messages, checked by decode() below) */
    fw_mavlink_flush(&f->mav);
    assert_true(f->log.largest_stream_call <= FW_MAVLINK_TEST_STREAM);
    assert_true(f->log.stream_calls >= (f->log.stream_len + FW_MAVLINK_TEST_STREAM - 1u) / FW_MAVLINK_TEST_STREAM);
    assert_true(f->log.stream_calls >= 3u);
    k = (int)f->log.stream_calls;
    fw_mavlink_flush(&f->mav); /* nothing left: no empty hand-over */
    assert_int_equal(f->log.stream_calls, (size_t)k);
    n = decode(f->log.stream, f->log.stream_len, messages, 64u);
    assert_int_equal(n, 5u * 9u);
    assert_int_equal(messages[0].msgid, MAVLINK_MSG_ID_ATTITUDE);
    assert_int_equal(messages[7].msgid, MAVLINK_MSG_ID_HEARTBEAT);
    mavlink_msg_heartbeat_decode(&messages[7], &hb);
    /* what a GCS takes for a vehicle: a real autopilot value and a vehicle type */
    assert_int_equal(messages[7].compid, MAV_COMP_ID_AUTOPILOT1);
    assert_int_equal(hb.type, MAV_TYPE_SURFACE_BOAT);
    assert_int_equal(hb.autopilot, MAV_AUTOPILOT_GENERIC);
    assert_int_equal(hb.system_status, MAV_STATE_BOOT); /* nothing sent on CAN yet */
    assert_int_equal(messages[8].msgid, MAVLINK_MSG_ID_SYS_STATUS);
    for (k = 1; k < (int)n; ++k) {
        assert_int_equal(messages[k].seq, (uint8_t)(messages[k - 1].seq + 1u)); /* none lost */
    }
    fw_mavlink_pack_status(&f->mav, &f->app, FW_FAULT_IMU_GAP);
    f->log.stream_len = 0u;
    fw_mavlink_flush(&f->mav);
    assert_int_equal(decode(f->log.stream, f->log.stream_len, messages, 64u), 2u);
    mavlink_msg_heartbeat_decode(&messages[0], &hb);
    assert_int_equal(hb.system_status, MAV_STATE_CRITICAL);
}

static void test_init_checks_its_arguments(void **state)
{
    fw_mavlink_t mav;
    uint8_t small[MAVLINK_MAX_PACKET_LEN - 1];
    fw_mavlink_port_t port;
    (void)state;
    port.context = NULL;
    port.send_stream = on_stream;
    port.send_reply = NULL;
    port.send_stream = NULL;
    assert_int_equal(fw_mavlink_init(&mav, 1u, 1u, small, sizeof small, &port), FW_MAVLINK_ERR_ARGUMENT);
    port.send_stream = on_stream; /* send_reply is optional */
    assert_int_equal(fw_mavlink_init(&mav, 1u, 1u, small, sizeof small, &port), FW_MAVLINK_ERR_CAPACITY);
    assert_int_equal(fw_mavlink_init(NULL, 1u, 1u, small, sizeof small, &port), FW_MAVLINK_ERR_ARGUMENT);
}

/* Issue 8: a refused PARAM_SET used to send its PARAM_VALUE at once and its
 * STATUSTEXT later, so the two went out with their sequence numbers swapped
 * (and a monitor counted 255 messages lost).  Every message now leaves in
 * the order its sequence number was taken, replies included. */
static void test_one_sequence_in_wire_order_across_replies_texts_and_telemetry(void **state)
{
    fixture_t *f = setup();
    fw_telemetry_item_t item;
    mavlink_message_t messages[MAX_MESSAGES];
    size_t n;
    size_t i;
    size_t texts = 0u;
    (void)state;
    memset(&item, 0, sizeof item);
    item.kinds = FW_TEL_ATTITUDE | FW_TEL_STATUS;
    fw_mavlink_pack_telemetry(&f->mav, &f->app, &item);  /* stream, not flushed yet */
    param_set(f, 1u, "ROT_SCHEME", 7.0f);                /* refused: STATUSTEXT, then PARAM_VALUE */
    param_set(f, 1u, "NO_SUCH", 1.0f);                   /* STATUSTEXT only */
    command(f, FW_CMD_ROTATION, 1.0f);                   /* COMMAND_ACK */
    fw_mavlink_pack_text(&f->mav, MAV_SEVERITY_INFO, "a text");
    fw_mavlink_pack_telemetry(&f->mav, &f->app, &item);
    n = wire(f, messages, MAX_MESSAGES);
    /* 4 telemetry, the refusal's text (53 characters: 2 chunks) and value, 1
     * text, 1 ack, 1 text, 4 telemetry */
    assert_int_equal(n, 4u + 3u + 1u + 1u + 1u + 4u);
    assert_sequence_strictly_increasing(messages, n);
    for (i = 0u; i < n; ++i) {
        texts += messages[i].msgid == MAVLINK_MSG_ID_STATUSTEXT;
    }
    assert_int_equal(texts, 4u);
    /* the copies for the requester: a subsequence of the stream, in order */
    assert_int_equal(f->log.n_replies, 2u);
    assert_true((uint8_t)(f->log.replies[1].seq - f->log.replies[0].seq) > 0u);
    assert_int_equal(f->log.replies[0].msgid, MAVLINK_MSG_ID_PARAM_VALUE);
    assert_int_equal(f->log.replies[1].msgid, MAVLINK_MSG_ID_COMMAND_ACK);
}

static void test_command_int_is_handled_like_command_long(void **state)
{
    fixture_t *f = setup();
    mavlink_message_t msg;
    mavlink_command_ack_t ack;
    (void)state;
    (void)mavlink_msg_command_int_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM, FW_COMPONENT,
                                              MAV_FRAME_GLOBAL, FW_CMD_ROTATION, 0u, 0u, 0.0f, 0.0f, 0.0f, 0.0f, 0, 0,
                                              0.0f);
    receive(f, &msg);
    assert_int_equal(f->log.n_replies, 1u);
    assert_int_equal(f->log.replies[0].msgid, MAVLINK_MSG_ID_COMMAND_ACK);
    mavlink_msg_command_ack_decode(&f->log.replies[0], &ack);
    assert_int_equal(ack.command, FW_CMD_ROTATION);
    assert_int_equal(ack.result, MAV_RESULT_ACCEPTED);
    assert_int_equal(ack.target_system, GCS_SYSTEM);
    assert_int_equal(f->app.rotation.running, 0); /* param1 = 0: stopped */
    (void)mavlink_msg_command_int_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM, 99u,
                                              MAV_FRAME_GLOBAL, FW_CMD_ROTATION, 0u, 0u, 1.0f, 0.0f, 0.0f, 0.0f, 0, 0,
                                              0.0f);
    receive(f, &msg); /* another component's: not ours */
    assert_int_equal(f->log.n_replies, 1u);
}

/* MAVLink's STATUSTEXT: up to 50 characters in one message (id 0); longer
 * in chunks of 50 sharing a non-zero id, chunk_seq counting from 0, the last
 * shorter than 50 (an empty one after an exact multiple).  Reassembled as a
 * GCS does (MAVProxy: a chunk of fewer than 50 characters ends the text) the
 * chunks give back the text. */
static void check_text(fixture_t *f, size_t length, size_t expected_messages)
{
    mavlink_message_t messages[MAX_MESSAGES];
    char text[FW_TEXT_LEN + 1];
    char joined[FW_TEXT_LEN + MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN + 1];
    size_t n;
    size_t i;
    size_t at = 0u;
    for (i = 0u; i < length; ++i) {
        text[i] = (char)('A' + (char)(i % 26u));
    }
    text[length] = '\0';
    f->log.stream_len = 0u;
    fw_mavlink_pack_text(&f->mav, MAV_SEVERITY_NOTICE, text);
    n = wire(f, messages, MAX_MESSAGES);
    assert_int_equal(n, expected_messages);
    for (i = 0u; i < n; ++i) {
        mavlink_statustext_t s;
        size_t part;
        mavlink_msg_statustext_decode(&messages[i], &s);
        assert_int_equal(s.severity, MAV_SEVERITY_NOTICE);
        assert_int_equal(s.chunk_seq, i);
        if (length <= 50u) {
            assert_int_equal(s.id, 0u);
        } else {
            assert_int_not_equal(s.id, 0u);
            mavlink_statustext_t first;
            mavlink_msg_statustext_decode(&messages[0], &first);
            assert_int_equal(s.id, first.id);
        }
        for (part = 0u; part < sizeof s.text && s.text[part] != '\0'; ++part) {
        }
        assert_true(i + 1u == n ? part < 50u || length <= 50u : part == 50u);
        memcpy(joined + at, s.text, part);
        at += part;
    }
    joined[at] = '\0';
    assert_string_equal(joined, text);
}

static void test_long_statustext_goes_out_in_chunks(void **state)
{
    fixture_t *f = setup();
    (void)state;
    check_text(f, 49u, 1u);
    check_text(f, 50u, 1u);
    check_text(f, 51u, 2u);
    check_text(f, 100u, 3u); /* 50, 50 and the empty last chunk */
    check_text(f, 120u, 3u);
    check_text(f, FW_TEXT_LEN, FW_TEXT_LEN / 50u + 1u);
}

/* CAN frames for the state test: one IMU sample (rest, level), a run end. */
static void feed_imu(fixture_t *f, uint32_t seq)
{
    struct rins_can_db_imu_sample_t m;
    rins_can_frame_t fr;
    memset(&m, 0, sizeof m);
    memset(&fr, 0, sizeof fr);
    m.seq = seq;
    m.dv_2 = 97930000;
    fr.id = RINS_CAN_DB_IMU_SAMPLE_FRAME_ID;
    fr.fd = 1u;
    fr.len = RINS_CAN_DB_IMU_SAMPLE_LENGTH;
    assert_int_equal(rins_can_db_imu_sample_pack(fr.data, &m, sizeof fr.data), (int)fr.len);
    (void)fw_app_on_frame(&f->app, &fr, 0.01 * (double)seq, &f->out);
}

static void feed_run_end(fixture_t *f, uint32_t last_seq)
{
    struct rins_can_db_host_control_t m;
    rins_can_frame_t fr;
    memset(&m, 0, sizeof m);
    memset(&fr, 0, sizeof fr);
    m.command = 2u;
    m.last_seq = last_seq;
    fr.id = RINS_CAN_DB_HOST_CONTROL_FRAME_ID;
    fr.fd = 1u;
    fr.len = RINS_CAN_DB_HOST_CONTROL_LENGTH;
    assert_int_equal(rins_can_db_host_control_pack(fr.data, &m, sizeof fr.data), (int)fr.len);
    (void)fw_app_on_frame(&f->app, &fr, 1.0, &f->out);
}

static uint8_t heartbeat_state(fixture_t *f, uint16_t faults)
{
    mavlink_message_t messages[MAX_MESSAGES];
    f->log.stream_len = 0u;
    fw_mavlink_pack_status(&f->mav, &f->app, faults);
    assert_int_equal(wire(f, messages, MAX_MESSAGES), 2u);
    assert_int_equal(messages[0].msgid, MAVLINK_MSG_ID_HEARTBEAT);
    return mavlink_msg_heartbeat_get_system_status(&messages[0]);
}

static void test_heartbeat_state_follows_the_firmware(void **state)
{
    fixture_t *f = setup();
    (void)state;
    assert_int_equal(heartbeat_state(f, 0u), MAV_STATE_BOOT);     /* just initialised */
    f->app.counters.frames_sent = 2u;                               /* the hello went out (the platform counts it) */
    assert_int_equal(heartbeat_state(f, 0u), MAV_STATE_STANDBY);  /* waiting for the run */
    feed_imu(f, 1u);
    feed_imu(f, 2u);
    assert_int_equal(heartbeat_state(f, fw_app_faults(&f->app)), MAV_STATE_ACTIVE);
    feed_imu(f, 4u); /* sample 3 missing: sample 4 waits for it in the reorder buffer ... */
    (void)fw_app_poll(&f->app, 1.0 + 2.5, &f->out); /* ... until link.reorder_timeout_s (2 s): a gap */
    assert_int_equal(heartbeat_state(f, fw_app_faults(&f->app)), MAV_STATE_CRITICAL);
    assert_int_equal(heartbeat_state(f, FW_FAULT_ENCODER_JUMP), MAV_STATE_CRITICAL);
    feed_imu(f, 5u);
    fw_app_flush_ack(&f->app, &f->out);
    assert_int_equal(heartbeat_state(f, fw_app_faults(&f->app)), MAV_STATE_ACTIVE); /* survived */
    feed_run_end(f, 5u);
    assert_int_equal(heartbeat_state(f, fw_app_faults(&f->app)), MAV_STATE_STANDBY); /* the run is over */
}

/* What a GCS asks at connection and this component does not have: a
 * mission (MISSION_COUNT 0 ends the download) and MAVLink FTP (a NAK, the
 * request's sequence + 1, FileNotFound for an open, so MAVProxy falls back
 * to PARAM_REQUEST_LIST at once). */
static void test_mission_list_and_ftp_get_their_refusals(void **state)
{
    fixture_t *f = setup();
    mavlink_message_t msg;
    uint8_t payload[MAVLINK_MSG_FILE_TRANSFER_PROTOCOL_FIELD_PAYLOAD_LEN];
    mavlink_file_transfer_protocol_t nak;
    (void)state;
    (void)mavlink_msg_mission_request_list_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM,
                                                       FW_COMPONENT, MAV_MISSION_TYPE_MISSION);
    receive(f, &msg);
    assert_int_equal(f->log.n_replies, 1u);
    assert_int_equal(f->log.replies[0].msgid, MAVLINK_MSG_ID_MISSION_COUNT);
    {
        mavlink_mission_count_t count;
        mavlink_msg_mission_count_decode(&f->log.replies[0], &count);
        assert_int_equal(count.count, 0u);
        assert_int_equal(count.target_system, GCS_SYSTEM);
    }

    memset(payload, 0, sizeof payload);
    payload[0] = 0x34u; /* seq 0x1234 */
    payload[1] = 0x12u;
    payload[2] = 7u;    /* session */
    payload[3] = 4u;    /* OpenFileRO */
    payload[4] = 12u;
    memcpy(&payload[12], "@PARAM/param", 12u);
    (void)mavlink_msg_file_transfer_protocol_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, 0u,
                                                         FW_SYSTEM, FW_COMPONENT, payload);
    receive(f, &msg);
    assert_int_equal(f->log.n_replies, 2u);
    mavlink_msg_file_transfer_protocol_decode(&f->log.replies[1], &nak);
    assert_int_equal(nak.target_system, GCS_SYSTEM);
    assert_int_equal(nak.target_component, GCS_COMPONENT);
    assert_int_equal(nak.payload[0] | (nak.payload[1] << 8), 0x1235);
    assert_int_equal(nak.payload[2], 7u);
    assert_int_equal(nak.payload[3], 129u); /* NAK */
    assert_int_equal(nak.payload[4], 1u);
    assert_int_equal(nak.payload[5], 4u);   /* for OpenFileRO */
    assert_int_equal(nak.payload[12], 10u); /* FileNotFound */
}

/* What the bytes held: the UDP platform changes its telemetry peer only on
 * a HEARTBEAT of type GCS, never on junk. */
static void test_receive_says_what_the_bytes_held(void **state)
{
    fixture_t *f = setup();
    mavlink_message_t msg;
    uint8_t bytes[MAVLINK_MAX_PACKET_LEN];
    const uint8_t junk[3] = {0x00u, 0xFDu, 0x05u};
    uint16_t n;
    (void)state;
    assert_int_equal(fw_mavlink_receive(&f->mav, &f->app, junk, 1u, &f->out), 0u);
    (void)mavlink_msg_heartbeat_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, MAV_TYPE_GCS,
                                            MAV_AUTOPILOT_INVALID, 0u, 0u, MAV_STATE_ACTIVE);
    n = mavlink_msg_to_send_buffer(bytes, &msg);
    assert_int_equal(fw_mavlink_receive(&f->mav, &f->app, bytes, n, &f->out),
                     FW_MAVLINK_RX_MESSAGE | FW_MAVLINK_RX_GCS_HEARTBEAT);
    (void)mavlink_msg_heartbeat_pack_status(GCS_SYSTEM, 42u, &f->gcs_status, &msg, MAV_TYPE_ONBOARD_CONTROLLER,
                                            MAV_AUTOPILOT_INVALID, 0u, 0u, MAV_STATE_ACTIVE);
    n = mavlink_msg_to_send_buffer(bytes, &msg);
    assert_int_equal(fw_mavlink_receive(&f->mav, &f->app, bytes, n, &f->out), FW_MAVLINK_RX_MESSAGE);
    /* a packet ending inside a message: dropped at the packet's end, the next packet parses */
    assert_int_equal(fw_mavlink_receive(&f->mav, &f->app, junk, sizeof junk, &f->out), 0u);
    fw_mavlink_end_of_packet(&f->mav);
    assert_int_equal(f->mav.partial_dropped, 1u);
    (void)mavlink_msg_heartbeat_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, MAV_TYPE_GCS,
                                            MAV_AUTOPILOT_INVALID, 0u, 0u, MAV_STATE_ACTIVE);
    n = mavlink_msg_to_send_buffer(bytes, &msg);
    assert_int_equal(fw_mavlink_receive(&f->mav, &f->app, bytes, n, &f->out),
                     FW_MAVLINK_RX_MESSAGE | FW_MAVLINK_RX_GCS_HEARTBEAT);
}

/* The key text: FIPS 180-2's SHA-256 test vector "abc" for a passphrase
 * (MAVProxy's `signing setup abc` key), 64 hex digits as the key itself. */
static void test_key_from_text(void **state)
{
    static const uint8_t sha256_abc[32] = {0xba, 0x78, 0x16, 0xbf, 0x8f, 0x01, 0xcf, 0xea, 0x41, 0x41, 0x40,
                                           0xde, 0x5d, 0xae, 0x22, 0x23, 0xb0, 0x03, 0x61, 0xa3, 0x96, 0x17,
                                           0x7a, 0x9c, 0xb4, 0x10, 0xff, 0x61, 0xf2, 0x00, 0x15, 0xad};
    const char *hex = "BA7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad\n";
    uint8_t key[FW_MAVLINK_KEY_LEN];
    char too_long[300];
    (void)state;
    assert_int_equal(fw_mavlink_key_from_text("abc\n", 4u, key), 2);
    assert_memory_equal(key, sha256_abc, 32u);
    assert_int_equal(fw_mavlink_key_from_text("  abc \r\n", 8u, key), 2);
    assert_memory_equal(key, sha256_abc, 32u);
    memset(key, 0, sizeof key);
    assert_int_equal(fw_mavlink_key_from_text(hex, strlen(hex), key), 1);
    assert_memory_equal(key, sha256_abc, 32u);
    assert_int_equal(fw_mavlink_key_from_text("", 0u, key), -1);
    assert_int_equal(fw_mavlink_key_from_text(" \n", 2u, key), -1);
    assert_int_equal(fw_mavlink_key_from_text("two words", 9u, key), -1);
    assert_int_equal(fw_mavlink_key_from_text("caf\xc3\xa9", 5u, key), -1);
    memset(too_long, 'x', sizeof too_long);
    assert_int_equal(fw_mavlink_key_from_text(too_long, 255u, key), 2);
    assert_int_equal(fw_mavlink_key_from_text(too_long, 256u, key), -1);
}

/* The GCS side of signing: the generated library's own signing on the
 * fixture's GCS status. */
static void gcs_signs_with(fixture_t *f, const uint8_t key[FW_MAVLINK_KEY_LEN], uint64_t timestamp)
{
    memset(&f->gcs_signing, 0, sizeof f->gcs_signing);
    memcpy(f->gcs_signing.secret_key, key, FW_MAVLINK_KEY_LEN);
    f->gcs_signing.timestamp = timestamp;
    f->gcs_signing.flags = MAVLINK_SIGNING_FLAG_SIGN_OUTGOING;
    f->gcs_status.signing = &f->gcs_signing;
}

static void test_signing_accepts_signed_and_rejects_unsigned_and_wrong_keys(void **state)
{
    fixture_t *f = setup();
    uint8_t key[FW_MAVLINK_KEY_LEN];
    uint8_t wrong[FW_MAVLINK_KEY_LEN];
    mavlink_message_t messages[MAX_MESSAGES];
    mavlink_status_t check_status;
    mavlink_signing_t check_signing;
    mavlink_signing_streams_t check_streams;
    size_t n;
    size_t i;
    (void)state;
    assert_int_equal(fw_mavlink_key_from_text("rins-test", 9u, key), 2);
    memcpy(wrong, key, sizeof wrong);
    wrong[0] ^= 0x01u;
    assert_int_equal(fw_mavlink_set_key(&f->mav, key, KEY_TIME), FW_MAVLINK_OK);

    command(f, FW_CMD_ROTATION, 0.0f); /* unsigned: rejected */
    param_set(f, 1u, "TEL_ATT_HZ", 5.0f);
    assert_int_equal(f->log.n_replies, 0u);
    assert_int_equal(f->mav.rejected_unsigned, 2u);
    assert_int_equal(f->app.rotation.running, 1);
    gcs_signs_with(f, wrong, KEY_TIME); /* the wrong key: rejected */
    command(f, FW_CMD_ROTATION, 0.0f);
    assert_int_equal(f->log.n_replies, 0u);
    assert_int_equal(f->mav.rejected_bad_signature, 1u);
    gcs_signs_with(f, key, KEY_TIME + 10u); /* the right key: done and acknowledged */
    command(f, FW_CMD_ROTATION, 0.0f);
    assert_int_equal(f->log.n_replies, 1u);
    assert_int_equal(f->app.rotation.running, 0);
    assert_true(stream_has_text(f, "unsigned message rejected"));
    assert_true(stream_has_text(f, "wrong signature"));

    /* a replay of a signed message is refused too */
    {
        mavlink_message_t msg;
        uint8_t bytes[MAVLINK_MAX_PACKET_LEN];
        uint16_t len;
        (void)mavlink_msg_command_long_pack_status(GCS_SYSTEM, GCS_COMPONENT, &f->gcs_status, &msg, FW_SYSTEM,
                                                   FW_COMPONENT, FW_CMD_NAV_RESET, 0u, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                                   0.0f, 0.0f);
        len = mavlink_msg_to_send_buffer(bytes, &msg);
        fw_mavlink_receive(&f->mav, &f->app, bytes, len, &f->out);
        fw_mavlink_receive(&f->mav, &f->app, bytes, len, &f->out);
        assert_int_equal(f->log.n_replies, 2u);
        assert_int_equal(f->mav.rejected_bad_signature, 2u);
    }

    /* everything sent is signed with the key: a receiver holding it accepts
     * every message, one holding the wrong key none */
    fw_mavlink_pack_status(&f->mav, &f->app, 0u);
    n = wire(f, messages, MAX_MESSAGES);
    assert_true(n >= 6u);
    for (i = 0u; i < 2u; ++i) {
        size_t k;
        size_t j;
        size_t accepted = 0u;
        memset(&check_status, 0, sizeof check_status);
        memset(&check_signing, 0, sizeof check_signing);
        memset(&check_streams, 0, sizeof check_streams);
        memcpy(check_signing.secret_key, (i == 0u) ? key : wrong, FW_MAVLINK_KEY_LEN);
        check_signing.timestamp = KEY_TIME;
        check_status.signing = &check_signing;
        check_status.signing_streams = &check_streams;
        for (k = 0u; k < n; ++k) {
            uint8_t bytes[MAVLINK_MAX_PACKET_LEN];
            const uint16_t len = mavlink_msg_to_send_buffer(bytes, &messages[k]);
            mavlink_message_t work;
            mavlink_message_t out;
            assert_true((messages[k].incompat_flags & MAVLINK_IFLAG_SIGNED) != 0u);
            memset(&work, 0, sizeof work);
            for (j = 0u; j < len; ++j) {
                accepted += mavlink_frame_char_buffer(&work, &check_status, bytes[j], &out, NULL) == MAVLINK_FRAMING_OK;
            }
        }
        assert_int_equal(accepted, (i == 0u) ? n : 0u);
    }
    /* the counts go out with the status */
    {
        int found = 0;
        for (i = 0u; i < n; ++i) {
            if (messages[i].msgid == MAVLINK_MSG_ID_NAMED_VALUE_INT) {
                mavlink_named_value_int_t v;
                char name[11] = {0};
                mavlink_msg_named_value_int_decode(&messages[i], &v);
                memcpy(name, v.name, 10u);
                if (strcmp(name, "sig_unsign") == 0 || strcmp(name, "sig_badsig") == 0) {
                    assert_int_equal(v.value, 2);
                    ++found;
                }
            }
        }
        assert_int_equal(found, 2);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_param_set_is_answered_with_the_value_in_force),
        cmocka_unit_test(test_param_request_list_and_read),
        cmocka_unit_test(test_command_long_is_acknowledged),
        cmocka_unit_test(test_bytes_in_any_split_and_a_corrupt_message),
        cmocka_unit_test(test_stream_goes_out_in_whole_messages),
        cmocka_unit_test(test_init_checks_its_arguments),
        cmocka_unit_test(test_one_sequence_in_wire_order_across_replies_texts_and_telemetry),
        cmocka_unit_test(test_command_int_is_handled_like_command_long),
        cmocka_unit_test(test_long_statustext_goes_out_in_chunks),
        cmocka_unit_test(test_heartbeat_state_follows_the_firmware),
        cmocka_unit_test(test_mission_list_and_ftp_get_their_refusals),
        cmocka_unit_test(test_receive_says_what_the_bytes_held),
        cmocka_unit_test(test_key_from_text),
        cmocka_unit_test(test_signing_accepts_signed_and_rejects_unsigned_and_wrong_keys),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
