/*
 * test_slcan.c — the SLCAN codec (rins_slcan.h) against python-can's own
 * `slcan` interface as the second implementation: build/gen/vectors/
 * slcan_vectors.txt holds lines python-can encoded and decoded
 * (tools/slcan_vectors.py, made by the build, never by this code); and the
 * adapter (fw_slcan.h) against the CANable 2.0 firmware's documented
 * replies (\r, \a, z\r, V, N, F) and the line rules.
 */
#include "test_can_support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fw_slcan.h"
#include "rins_slcan.h"

#define VECTORS "build/gen/vectors/slcan_vectors.txt"

static int hex_bytes(const char *text, uint8_t *out, size_t max)
{
    size_t n = 0u;
    if (strcmp(text, "-") == 0) {
        return 0;
    }
    while (text[0] != '\0' && text[1] != '\0' && n < max) {
        unsigned v;
        if (sscanf(text, "%2x", &v) != 1) {
            return -1;
        }
        out[n++] = (uint8_t)v;
        text += 2;
    }
    return (int)n;
}

/* "ext fd brs id len data" -> a frame */
static void parse_fields(const char *ext, const char *fd, const char *brs, const char *id, const char *len,
                         const char *data, rins_can_frame_t *f)
{
    memset(f, 0, sizeof *f);
    f->extended = (uint8_t)atoi(ext);
    f->fd = (uint8_t)atoi(fd);
    f->brs = (uint8_t)atoi(brs);
    f->id = (uint32_t)strtoul(id, NULL, 16);
    f->len = (uint8_t)atoi(len);
    assert_int_equal(hex_bytes(data, f->data, sizeof f->data), f->len);
}

static void test_python_can_vectors(void **state)
{
    FILE *file = fopen(VECTORS, "r");
    char buffer[512];
    int encoded = 0;
    int decoded = 0;
    (void)state;
    if (file == NULL) {
        fail_msg(VECTORS " not found (make test-c makes it with python-can; run from the repository root)");
    }
    while (fgets(buffer, sizeof buffer, file) != NULL) {
        char *tok[9];
        int n = 0;
        char *p = strtok(buffer, " \n");
        rins_can_frame_t expected;
        rins_can_frame_t actual;
        while (p != NULL && n < 9) {
            tok[n++] = p;
            p = strtok(NULL, " \n");
        }
        if (n == 0 || tok[0][0] == '#') {
            continue;
        }
        if (strcmp(tok[0], "E") == 0 && n == 8) {
            char line[RINS_SLCAN_MAX_LINE + 2];
            int len;
            parse_fields(tok[1], tok[2], tok[3], tok[4], tok[5], tok[6], &expected);
            len = rins_slcan_encode(&expected, line, sizeof line);
            assert_true(len > 0);
            assert_int_equal(line[len - 1], '\r');
            line[len - 1] = '\0';
            assert_string_equal(line, tok[7]);
            ++encoded;
        } else if (strcmp(tok[0], "D") == 0 && n == 8) {
            parse_fields(tok[2], tok[3], tok[4], tok[5], tok[6], tok[7], &expected);
            assert_int_equal(rins_slcan_decode(tok[1], strlen(tok[1]), &actual), RINS_SLCAN_OK);
            assert_frame_equal(&actual, &expected);
            ++decoded;
        } else {
            fail_msg("unexpected vector line starting '%s'", tok[0]);
        }
    }
    fclose(file);
    print_message("vectors: %d encoded, %d decoded as python-can does\n", encoded, decoded);
    assert_true(encoded > 200 && decoded > 400);
}

static int decode(const char *line, rins_can_frame_t *f)
{
    return rins_slcan_decode(line, strlen(line), f);
}

static void test_decoder_rejects_what_canable_rejects(void **state)
{
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(decode("t123111", &f), RINS_SLCAN_OK);
    assert_int_equal(decode("", &f), RINS_SLCAN_ERR_NOT_A_FRAME);
    assert_int_equal(decode("O", &f), RINS_SLCAN_ERR_NOT_A_FRAME);
    assert_int_equal(decode("t12G11", &f), RINS_SLCAN_ERR_SYNTAX);     /* not a hex digit in the id */
    assert_int_equal(decode("t12311Z", &f), RINS_SLCAN_ERR_SYNTAX);     /* ... in the data */
    assert_int_equal(decode("t123211", &f), RINS_SLCAN_ERR_SYNTAX);    /* a byte short */
    assert_int_equal(decode("t123111FF", &f), RINS_SLCAN_ERR_SYNTAX);   /* a byte too many */
    assert_int_equal(decode("t12", &f), RINS_SLCAN_ERR_SYNTAX);        /* no length */
    assert_int_equal(decode("t8000", &f), RINS_SLCAN_ERR_ID);          /* 11-bit id above 0x7FF */
    assert_int_equal(decode("T200000000", &f), RINS_SLCAN_ERR_ID);     /* 29-bit id above 0x1FFFFFFF */
    assert_int_equal(decode("t1239000000000000000000000000", &f), RINS_SLCAN_ERR_DLC); /* classic length 9 */
    assert_int_equal(decode("d1239000000000000000000000000", &f), RINS_SLCAN_OK);      /* FD code 9: 12 bytes */
    assert_int_equal(f.len, 12);
    assert_int_equal(decode("r1238", &f), RINS_SLCAN_ERR_REMOTE);
    assert_int_equal(f.id, 0x123u);
    assert_int_equal(decode("R1ABCDEF05", &f), RINS_SLCAN_ERR_REMOTE);
    assert_int_equal(f.extended, 1);
}

static void test_encoder_refuses_invalid_frames_and_short_buffers(void **state)
{
    rins_can_frame_t f;
    char line[8];
    (void)state;
    memset(&f, 0, sizeof f);
    f.id = 0x800u; /* too big for 11 bits */
    assert_int_equal(rins_slcan_encode(&f, line, sizeof line), RINS_SLCAN_ERR_FRAME);
    f.id = 0x123u;
    f.len = 9u; /* classic */
    assert_int_equal(rins_slcan_encode(&f, line, sizeof line), RINS_SLCAN_ERR_FRAME);
    f.len = 2u;
    assert_int_equal(rins_slcan_encode(&f, line, 9u), RINS_SLCAN_ERR_CAPACITY); /* "t1232AABB\r" is 10 */
    assert_int_equal(rins_slcan_encode(&f, line, 8u), RINS_SLCAN_ERR_CAPACITY);
    assert_int_equal(rins_slcan_dlc_of_length(13u), -1);
    assert_int_equal(rins_slcan_length_of_dlc(16u), -1);
}

/* ------------------------------------------------------------ the adapter */

/* Feeds text and returns the replies, concatenated; *frames counts delivered frames. */
static const char *exchange(fw_slcan_t *s, const char *text, int *frames, rins_can_frame_t *last)
{
    static char replies[512];
    size_t at = 0u;
    size_t n = strlen(text);
    const uint8_t *bytes = (const uint8_t *)text;
    replies[0] = '\0';
    *frames = 0;
    while (n > 0u) {
        fw_slcan_event_t ev;
        const size_t used = fw_slcan_feed(s, bytes, n, &ev);
        assert_true(used > 0u && used <= n);
        bytes += used;
        n -= used;
        if (ev.reply_len > 0u) {
            assert_true(at + ev.reply_len < sizeof replies);
            memcpy(replies + at, ev.reply, ev.reply_len);
            at += ev.reply_len;
            replies[at] = '\0';
        }
        if (ev.has_frame) {
            ++*frames;
            if (last != NULL) {
                *last = ev.frame;
            }
        }
    }
    return replies;
}

static void test_adapter_answers_commands_as_canable(void **state)
{
    fw_slcan_t s;
    int frames;
    (void)state;
    fw_slcan_init(&s, 0xBEEFu);
    assert_string_equal(exchange(&s, "\r", &frames, NULL), "\r");        /* blank line: OK */
    assert_string_equal(exchange(&s, "V\r", &frames, NULL), "V0100\r");  /* hw 01, sw 00 */
    assert_string_equal(exchange(&s, "N\r", &frames, NULL), "NBEEF\r");
    /* python-can's open sequence with a BitTimingFd: C, S6, Y2, O, then O again */
    assert_string_equal(exchange(&s, "C\rS6\rY2\rO\rO\r", &frames, NULL), "\r\r\r\r\a");
    assert_int_equal(s.open, 1);
    assert_string_equal(exchange(&s, "S6\r", &frames, NULL), "\a");      /* no bit rate change while open */
    assert_string_equal(exchange(&s, "F\r", &frames, NULL), "F00\r");
    s.status_flags = FW_SLCAN_FLAG_DATA_OVERRUN;
    assert_string_equal(exchange(&s, "F\r", &frames, NULL), "F08\r");
    assert_string_equal(exchange(&s, "C\r", &frames, NULL), "\r");
    assert_string_equal(exchange(&s, "F\r", &frames, NULL), "\a");       /* flags only while open */
    assert_string_equal(exchange(&s, "S9\rSA\rS\rY3\rY5\rZ0\rZ1\r", &frames, NULL), "\r\a\a\a\r\r\a");
    assert_string_equal(exchange(&s, "Q\rVX\r\n\r", &frames, NULL), "\a\a\a"); /* unknown; non-hex; a stray LF */
    assert_int_equal(s.counters.errors, 2u + 1u + 4u + 3u); /* O twice, S6 open, F closed, SA S Y3 Z1, the last three */
}

static void test_adapter_delivers_frames_only_while_open(void **state)
{
    fw_slcan_t s;
    int frames;
    rins_can_frame_t f;
    (void)state;
    fw_slcan_init(&s, 1u);
    assert_string_equal(exchange(&s, "t1232AABB\r", &frames, NULL), "\a"); /* closed */
    assert_int_equal(frames, 0);
    assert_int_equal(s.counters.closed_frames, 1u);
    assert_string_equal(exchange(&s, "O\r", &frames, NULL), "\r");
    assert_string_equal(exchange(&s, "t1232AABB\rB1ABCDEF09000102030405060708090A0B\r", &frames, &f), "z\rZ\r");
    assert_int_equal(frames, 2);
    assert_int_equal(f.extended, 1);
    assert_int_equal(f.brs, 1);
    assert_int_equal(f.len, 12);
    assert_int_equal(f.data[11], 0x0B);
    assert_string_equal(exchange(&s, "r1232\r", &frames, NULL), "z\r"); /* remote: on the bus, not delivered */
    assert_int_equal(frames, 0);
    assert_int_equal(s.counters.remote_frames, 1u);
    assert_string_equal(exchange(&s, "t12321\r", &frames, NULL), "\a"); /* malformed */
    assert_int_equal(s.counters.frames_in, 2u);
}

static void test_adapter_reassembles_lines_split_anywhere(void **state)
{
    const char *text = "t1232AABB\rd7FFD000102030405060708090A0B0C0D0E0F101112131415161718191A1B1C1D1E1F\r";
    size_t cut;
    (void)state;
    for (cut = 0u; cut <= strlen(text); ++cut) {
        fw_slcan_t s;
        int frames = 0;
        int total = 0;
        char first[128];
        fw_slcan_init(&s, 1u);
        s.open = 1;
        memcpy(first, text, cut);
        first[cut] = '\0';
        (void)exchange(&s, first, &frames, NULL);
        total += frames;
        (void)exchange(&s, text + cut, &frames, NULL);
        total += frames;
        assert_int_equal(total, 2);
        assert_int_equal(s.counters.errors, 0u);
    }
}

static void test_adapter_rejects_overlong_lines_and_recovers(void **state)
{
    fw_slcan_t s;
    int frames;
    char text[400];
    (void)state;
    fw_slcan_init(&s, 1u);
    s.open = 1;
    memset(text, 'A', 300);
    memcpy(text + 300, "\rt1232AABB\r", 12);
    assert_string_equal(exchange(&s, text, &frames, NULL), "\az\r");
    assert_int_equal(frames, 1);
    assert_int_equal(s.counters.overlong, 1u);
}

static void test_adapter_drops_outgoing_frames_while_closed_or_listening(void **state)
{
    fw_slcan_t s;
    rins_can_frame_t f;
    char line[RINS_SLCAN_MAX_LINE + 1];
    int frames;
    (void)state;
    memset(&f, 0, sizeof f);
    f.id = 0x300u;
    f.fd = 1u;
    f.brs = 1u;
    f.len = 8u;
    fw_slcan_init(&s, 1u);
    assert_int_equal(fw_slcan_frame_line(&s, &f, line, sizeof line), 0);
    (void)exchange(&s, "L\r", &frames, NULL);
    assert_int_equal(fw_slcan_frame_line(&s, &f, line, sizeof line), 0);
    assert_int_equal(s.counters.dropped_out, 2u);
    (void)exchange(&s, "C\rO\r", &frames, NULL);
    assert_int_equal(fw_slcan_frame_line(&s, &f, line, sizeof line), 22);
    assert_memory_equal(line, "b3008000000000000", 17);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_python_can_vectors),
        cmocka_unit_test(test_decoder_rejects_what_canable_rejects),
        cmocka_unit_test(test_encoder_refuses_invalid_frames_and_short_buffers),
        cmocka_unit_test(test_adapter_answers_commands_as_canable),
        cmocka_unit_test(test_adapter_delivers_frames_only_while_open),
        cmocka_unit_test(test_adapter_reassembles_lines_split_anywhere),
        cmocka_unit_test(test_adapter_rejects_overlong_lines_and_recovers),
        cmocka_unit_test(test_adapter_drops_outgoing_frames_while_closed_or_listening),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
