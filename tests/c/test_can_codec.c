/*
 * test_can_codec.c — the cannelloni v2 codec against datagrams written by
 * hand from the wire format (never produced by the encoder under test):
 * decoding, encoding, every malformed case, the tolerated oddities.
 */
#include "test_can_support.h"

#include <string.h>

#include "rins_can.h"

/* seq 7, three frames:
 *   classic 11-bit 0x123, data 01 02
 *   FD 29-bit 0x1ABCDEF with BRS, 12 bytes 00..0b
 *   RTR 0x7FF with DLC 5 (no data on the wire) */
static const uint8_t three_frames[] = {
    0x02, 0x00, 0x07, 0x00, 0x03,
    0x00, 0x00, 0x01, 0x23, 0x02, 0x01, 0x02,
    0x81, 0xab, 0xcd, 0xef, 0x8c, 0x01, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b,
    0x40, 0x00, 0x07, 0xff, 0x05};

/* The same without the RTR frame (the API cannot express RTR): count 2. */
static const uint8_t two_frames[] = {
    0x02, 0x00, 0x07, 0x00, 0x02,
    0x00, 0x00, 0x01, 0x23, 0x02, 0x01, 0x02,
    0x81, 0xab, 0xcd, 0xef, 0x8c, 0x01, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0b};

static rins_can_frame_t classic_0x123(void)
{
    rins_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = 0x123u;
    f.len = 2u;
    f.data[0] = 0x01u;
    f.data[1] = 0x02u;
    return f;
}

static rins_can_frame_t fd_0x1abcdef(void)
{
    rins_can_frame_t f;
    uint8_t i;
    memset(&f, 0, sizeof f);
    f.id = 0x1ABCDEFu;
    f.extended = 1u;
    f.fd = 1u;
    f.brs = 1u;
    f.len = 12u;
    for (i = 0u; i < 12u; ++i) {
        f.data[i] = i;
    }
    return f;
}

/* Parses a one-frame datagram and returns reader_next's result. */
static int decode_single(const uint8_t *bytes, size_t length, rins_can_frame_t *frame)
{
    rins_cannelloni_reader_t r;
    assert_int_equal(rins_cannelloni_reader_init(&r, bytes, length), RINS_CAN_OK);
    return rins_cannelloni_reader_next(&r, frame);
}

/* ------------------------------------------------------------------ decode */

static void test_decode_hand_written_datagram(void **state)
{
    rins_cannelloni_reader_t r;
    rins_can_frame_t f;
    const rins_can_frame_t want0 = classic_0x123();
    const rins_can_frame_t want1 = fd_0x1abcdef();
    (void)state;
    assert_int_equal(rins_cannelloni_reader_init(&r, three_frames, sizeof three_frames), RINS_CAN_OK);
    assert_int_equal(r.seq, 7);
    assert_int_equal(r.remaining, 3);

    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_FRAME);
    assert_frame_equal(&f, &want0);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_FRAME);
    assert_frame_equal(&f, &want1);

    /* RTR: parsed (5 bytes, no data), reported as skipped, *frame untouched */
    f.id = 0xDEADu;
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_SKIPPED);
    assert_int_equal(f.id, 0xDEADu);
    assert_int_equal(r.offset, sizeof three_frames);

    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);
}

static void test_decode_error_frame_is_skipped_with_its_data(void **state)
{
    /* ERR frame 0x20000004 with 8 data bytes, then classic 0x001 len 1 */
    static const uint8_t bytes[] = {
        0x02, 0x00, 0x00, 0x00, 0x02,
        0x20, 0x00, 0x00, 0x04, 0x08, 0x00, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x01, 0x01, 0x5a};
    rins_cannelloni_reader_t r;
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(rins_cannelloni_reader_init(&r, bytes, sizeof bytes), RINS_CAN_OK);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_SKIPPED);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_FRAME);
    assert_int_equal(f.id, 0x001u);
    assert_int_equal(f.len, 1u);
    assert_int_equal(f.data[0], 0x5a);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);
}

static void test_decode_fd_flags(void **state)
{
    /* FD 0x010, len 0x88 (FD, 8 bytes); flags FDF only, then BRS|ESI|FDF */
    static const uint8_t fdf_only[] = {
        0x02, 0x00, 0x00, 0x00, 0x01,
        0x00, 0x00, 0x00, 0x10, 0x88, 0x04, 1, 2, 3, 4, 5, 6, 7, 8};
    static const uint8_t all_flags[] = {
        0x02, 0x00, 0x00, 0x00, 0x01,
        0x00, 0x00, 0x00, 0x10, 0x88, 0x07, 1, 2, 3, 4, 5, 6, 7, 8};
    /* classic-length FD frame of 0 bytes, no flags */
    static const uint8_t fd_empty[] = {
        0x02, 0x00, 0x00, 0x00, 0x01,
        0x00, 0x00, 0x00, 0x10, 0x80, 0x00};
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(decode_single(fdf_only, sizeof fdf_only, &f), RINS_CANNELLONI_FRAME);
    assert_int_equal(f.fd, 1);
    assert_int_equal(f.brs, 0);
    assert_int_equal(f.len, 8);
    assert_int_equal(f.data[7], 8);
    assert_int_equal(decode_single(all_flags, sizeof all_flags, &f), RINS_CANNELLONI_FRAME);
    assert_int_equal(f.fd, 1);
    assert_int_equal(f.brs, 1);
    assert_int_equal(decode_single(fd_empty, sizeof fd_empty, &f), RINS_CANNELLONI_FRAME);
    assert_int_equal(f.fd, 1);
    assert_int_equal(f.len, 0);
}

static void test_decode_every_valid_fd_length(void **state)
{
    static const uint8_t lengths[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
    uint8_t bytes[5 + 6 + 64];
    size_t i;
    (void)state;
    memset(bytes, 0xA5, sizeof bytes);
    bytes[0] = 0x02;
    bytes[1] = 0x00;
    bytes[2] = 0x00;
    bytes[3] = 0x00;
    bytes[4] = 0x01;
    bytes[5] = 0x00;
    bytes[6] = 0x00;
    bytes[7] = 0x00;
    bytes[8] = 0x42;
    bytes[10] = 0x00;
    for (i = 0; i < sizeof lengths; ++i) {
        rins_can_frame_t f;
        bytes[9] = (uint8_t)(0x80u | lengths[i]);
        assert_int_equal(decode_single(bytes, 11u + lengths[i], &f), RINS_CANNELLONI_FRAME);
        assert_int_equal(f.len, lengths[i]);
    }
}

static void test_decode_empty_and_trailing_bytes(void **state)
{
    /* count 0: valid, nothing to read, even with junk after the header */
    static const uint8_t empty[] = {0x02, 0x00, 0x09, 0x00, 0x00, 0xff, 0xff};
    /* one classic frame, then 3 bytes the count does not cover */
    static const uint8_t trailing[] = {
        0x02, 0x00, 0x01, 0x00, 0x01,
        0x00, 0x00, 0x07, 0xff, 0x00,
        0xde, 0xad, 0xbe};
    rins_cannelloni_reader_t r;
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(rins_cannelloni_reader_init(&r, empty, sizeof empty), RINS_CAN_OK);
    assert_int_equal(r.seq, 9);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);

    assert_int_equal(rins_cannelloni_reader_init(&r, trailing, sizeof trailing), RINS_CAN_OK);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_FRAME);
    assert_int_equal(f.id, 0x7FFu);
    assert_int_equal(f.len, 0);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);
}

/* --------------------------------------------------------------- malformed */

static void test_malformed_headers(void **state)
{
    static const uint8_t wrong_version[] = {0x01, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x01, 0x23, 0x00};
    static const uint8_t wrong_version_3[] = {0x03, 0x00, 0x07, 0x00, 0x00};
    static const uint8_t wrong_op_code[] = {0x02, 0x01, 0x07, 0x00, 0x01, 0x00, 0x00, 0x01, 0x23, 0x00};
    static const uint8_t short_header[] = {0x02, 0x00, 0x07, 0x00};
    rins_cannelloni_reader_t r;
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(rins_cannelloni_reader_init(&r, wrong_version, sizeof wrong_version), RINS_CAN_ERR_VERSION);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);
    assert_int_equal(rins_cannelloni_reader_init(&r, wrong_version_3, sizeof wrong_version_3),
                     RINS_CAN_ERR_VERSION);
    assert_int_equal(rins_cannelloni_reader_init(&r, wrong_op_code, sizeof wrong_op_code), RINS_CAN_ERR_OP_CODE);
    assert_int_equal(rins_cannelloni_reader_init(&r, short_header, sizeof short_header), RINS_CAN_ERR_SHORT);
    assert_int_equal(rins_cannelloni_reader_init(&r, short_header, 0u), RINS_CAN_ERR_SHORT);
    assert_int_equal(rins_cannelloni_reader_init(NULL, short_header, 4u), RINS_CAN_ERR_NULL_ARGUMENT);
    assert_int_equal(rins_cannelloni_reader_init(&r, NULL, 4u), RINS_CAN_ERR_NULL_ARGUMENT);
}

static void test_malformed_truncated_frames(void **state)
{
    /* classic 0x123 len 2 with one data byte */
    static const uint8_t short_data[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x01, 0x23, 0x02, 0x01};
    /* the can_id cut after 3 bytes */
    static const uint8_t short_id[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x01};
    /* FD len byte, but the flags byte missing */
    static const uint8_t no_fd_flags[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x01, 0x23, 0x80};
    /* FD 12 bytes announced, 11 present */
    static const uint8_t short_fd_data[] = {
        0x02, 0x00, 0x07, 0x00, 0x01,
        0x81, 0xab, 0xcd, 0xef, 0x8c, 0x01, 0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a};
    /* count 2, one frame present */
    static const uint8_t missing_frame[] = {0x02, 0x00, 0x07, 0x00, 0x02, 0x00, 0x00, 0x01, 0x23, 0x00};
    rins_cannelloni_reader_t r;
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(decode_single(short_data, sizeof short_data, &f), RINS_CAN_ERR_TRUNCATED);
    assert_int_equal(decode_single(short_id, sizeof short_id, &f), RINS_CAN_ERR_TRUNCATED);
    assert_int_equal(decode_single(no_fd_flags, sizeof no_fd_flags, &f), RINS_CAN_ERR_TRUNCATED);
    assert_int_equal(decode_single(short_fd_data, sizeof short_fd_data, &f), RINS_CAN_ERR_TRUNCATED);

    assert_int_equal(rins_cannelloni_reader_init(&r, missing_frame, sizeof missing_frame), RINS_CAN_OK);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_FRAME);
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CAN_ERR_TRUNCATED);
    /* after an error the reader is spent */
    assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_DONE);
}

static void test_malformed_lengths_and_ids(void **state)
{
    /* FD len 13 (0x8d): not a CAN FD size */
    static const uint8_t fd_13[] = {
        0x02, 0x00, 0x07, 0x00, 0x01,
        0x00, 0x00, 0x01, 0x23, 0x8d, 0x00, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    /* FD len 65 (0xc1) */
    static const uint8_t fd_65[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x01, 0x23, 0xc1, 0x00};
    /* classic len 9 */
    static const uint8_t classic_9[] = {
        0x02, 0x00, 0x07, 0x00, 0x01,
        0x00, 0x00, 0x01, 0x23, 0x09, 1, 2, 3, 4, 5, 6, 7, 8, 9};
    /* classic len 12 (valid for FD only) */
    static const uint8_t classic_12[] = {
        0x02, 0x00, 0x07, 0x00, 0x01,
        0x00, 0x00, 0x01, 0x23, 0x0c, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    /* RTR with DLC 9: lengths are checked on skipped frames too */
    static const uint8_t rtr_9[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x40, 0x00, 0x07, 0xff, 0x09};
    /* FD len byte with the RTR flag: CAN FD has no remote frames */
    static const uint8_t fd_rtr[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x40, 0x00, 0x01, 0x23, 0x80, 0x00};
    /* base-format id 0x800 (bit 11 set without the EFF flag) */
    static const uint8_t sff_0x800[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x08, 0x00, 0x00};
    rins_can_frame_t f;
    (void)state;
    assert_int_equal(decode_single(fd_13, sizeof fd_13, &f), RINS_CAN_ERR_BAD_LENGTH);
    assert_int_equal(decode_single(fd_65, sizeof fd_65, &f), RINS_CAN_ERR_BAD_LENGTH);
    assert_int_equal(decode_single(classic_9, sizeof classic_9, &f), RINS_CAN_ERR_BAD_LENGTH);
    assert_int_equal(decode_single(classic_12, sizeof classic_12, &f), RINS_CAN_ERR_BAD_LENGTH);
    assert_int_equal(decode_single(rtr_9, sizeof rtr_9, &f), RINS_CAN_ERR_BAD_LENGTH);
    assert_int_equal(decode_single(fd_rtr, sizeof fd_rtr, &f), RINS_CAN_ERR_BAD_FLAGS);
    assert_int_equal(decode_single(sff_0x800, sizeof sff_0x800, &f), RINS_CAN_ERR_BAD_ID);
}

/* ------------------------------------------------------------------ encode */

static void test_encode_matches_hand_written_bytes(void **state)
{
    rins_can_frame_t frames[2];
    uint8_t out[RINS_CANNELLONI_MAX_DATAGRAM];
    (void)state;
    frames[0] = classic_0x123();
    frames[1] = fd_0x1abcdef();
    memset(out, 0xEE, sizeof out);
    assert_int_equal(rins_cannelloni_encode(7u, frames, 2u, out, sizeof out), (int)sizeof two_frames);
    assert_memory_equal(out, two_frames, sizeof two_frames);
    /* nothing written past the datagram */
    assert_int_equal(out[sizeof two_frames], 0xEE);
    /* an exactly large enough buffer suffices */
    assert_int_equal(rins_cannelloni_encode(7u, frames, 2u, out, sizeof two_frames), (int)sizeof two_frames);
    assert_memory_equal(out, two_frames, sizeof two_frames);
}

static void test_encode_header_and_empty(void **state)
{
    static const uint8_t want[] = {0x02, 0x00, 0xff, 0x01, 0x02};
    static const uint8_t want_empty[] = {0x02, 0x00, 0x00, 0x00, 0x00};
    uint8_t out[8];
    (void)state;
    assert_int_equal(rins_cannelloni_encode_header(0xffu, 0x0102u, out, sizeof out), 5);
    assert_memory_equal(out, want, sizeof want);
    assert_int_equal(rins_cannelloni_encode_header(0u, 0u, out, 4u), RINS_CAN_ERR_CAPACITY);
    assert_int_equal(rins_cannelloni_encode(0u, NULL, 0u, out, sizeof out), 5);
    assert_memory_equal(out, want_empty, sizeof want_empty);
    assert_int_equal(rins_cannelloni_encode(0u, NULL, 1u, out, sizeof out), RINS_CAN_ERR_NULL_ARGUMENT);
}

static void test_encode_extended_classic_and_fd_without_brs(void **state)
{
    /* 29-bit 0x00000001 classic, 3 bytes; FD 11-bit 0x7FF 0 bytes without BRS */
    static const uint8_t want[] = {
        0x02, 0x00, 0x80, 0x00, 0x02,
        0x80, 0x00, 0x00, 0x01, 0x03, 0xaa, 0xbb, 0xcc,
        0x00, 0x00, 0x07, 0xff, 0x80, 0x00};
    rins_can_frame_t frames[2];
    uint8_t out[64];
    (void)state;
    memset(frames, 0, sizeof frames);
    frames[0].id = 1u;
    frames[0].extended = 1u;
    frames[0].len = 3u;
    frames[0].data[0] = 0xaa;
    frames[0].data[1] = 0xbb;
    frames[0].data[2] = 0xcc;
    frames[1].id = 0x7FFu;
    frames[1].fd = 1u;
    assert_int_equal(rins_cannelloni_encode(0x80u, frames, 2u, out, sizeof out), (int)sizeof want);
    assert_memory_equal(out, want, sizeof want);
}

static void test_encode_rejects_invalid_frames_and_small_buffers(void **state)
{
    rins_can_frame_t f = classic_0x123();
    uint8_t out[RINS_CANNELLONI_MAX_DATAGRAM];
    (void)state;
    /* one byte short of the 7 the frame needs after the header */
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, 5u + 6u), RINS_CAN_ERR_CAPACITY);
    assert_int_equal(rins_cannelloni_encode_frame(&f, out, 6u), RINS_CAN_ERR_CAPACITY);
    assert_int_equal(rins_cannelloni_encode_frame(&f, out, 7u), 7);

    f.len = 9u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), RINS_CAN_ERR_BAD_LENGTH);
    f.fd = 1u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), RINS_CAN_ERR_BAD_LENGTH);
    f.len = 65u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), RINS_CAN_ERR_BAD_LENGTH);
    f.len = 64u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), 5 + 6 + 64);

    f = classic_0x123();
    f.brs = 1u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), RINS_CAN_ERR_BAD_FLAGS);
    f = classic_0x123();
    f.id = 0x800u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), RINS_CAN_ERR_BAD_ID);
    f.extended = 1u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), 12);
    f.id = 0x20000000u;
    assert_int_equal(rins_cannelloni_encode(0u, &f, 1u, out, sizeof out), RINS_CAN_ERR_BAD_ID);
    assert_int_equal(rins_can_frame_check(NULL), RINS_CAN_ERR_NULL_ARGUMENT);
}

static void test_frame_size(void **state)
{
    rins_can_frame_t f = classic_0x123();
    (void)state;
    assert_int_equal(rins_cannelloni_frame_size(&f), 7u);
    f = fd_0x1abcdef();
    assert_int_equal(rins_cannelloni_frame_size(&f), 18u);
    f.len = 64u;
    assert_int_equal(rins_cannelloni_frame_size(&f), 70u);
    f.len = 13u;
    assert_int_equal(rins_cannelloni_frame_size(&f), 0u);
    assert_int_equal(rins_cannelloni_frame_size(NULL), 0u);
}

/* Round trip over many shapes: the decoder inverts the encoder (the hand
 * bytes above pin both to the format; this pins them to each other). */
static void test_round_trip(void **state)
{
    static const uint8_t fd_lengths[] = {0, 1, 7, 8, 12, 16, 20, 24, 32, 48, 64};
    rins_can_frame_t frames[40];
    uint8_t out[RINS_CANNELLONI_MAX_DATAGRAM];
    rins_cannelloni_reader_t r;
    size_t n = 0;
    size_t i;
    int length;
    (void)state;
    memset(frames, 0, sizeof frames);
    for (i = 0; i < 9u; ++i, ++n) {
        frames[n].id = (uint32_t)(0x100u + i);
        frames[n].len = (uint8_t)i;
        frames[n].extended = (uint8_t)(i & 1u);
    }
    for (i = 0; i < sizeof fd_lengths; ++i, ++n) {
        size_t k;
        frames[n].id = (uint32_t)(0x1FFFFF00u + i);
        frames[n].extended = 1u;
        frames[n].fd = 1u;
        frames[n].brs = (uint8_t)(i & 1u);
        frames[n].len = fd_lengths[i];
        for (k = 0; k < fd_lengths[i]; ++k) {
            frames[n].data[k] = (uint8_t)(k * 7u + i);
        }
    }
    length = rins_cannelloni_encode(200u, frames, n, out, sizeof out);
    assert_true(length > 0);
    assert_int_equal(rins_cannelloni_reader_init(&r, out, (size_t)length), RINS_CAN_OK);
    assert_int_equal(r.seq, 200);
    for (i = 0; i < n; ++i) {
        rins_can_frame_t f;
        assert_int_equal(rins_cannelloni_reader_next(&r, &f), RINS_CANNELLONI_FRAME);
        assert_frame_equal(&f, &frames[i]);
    }
    assert_int_equal(rins_cannelloni_reader_next(&r, &frames[0]), RINS_CANNELLONI_DONE);
    assert_int_equal(r.offset, (size_t)length);
}

static void test_strerror_covers_codes(void **state)
{
    (void)state;
    assert_string_equal(rins_can_strerror(RINS_CAN_OK), "ok");
    assert_non_null(strstr(rins_can_strerror(RINS_CAN_ERR_NO_SOCKETCAN), "SocketCAN"));
    assert_non_null(strstr(rins_can_strerror(RINS_CAN_ERR_VERSION), "version"));
    assert_string_equal(rins_can_strerror(-1), "unknown CAN status code");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_decode_hand_written_datagram),
        cmocka_unit_test(test_decode_error_frame_is_skipped_with_its_data),
        cmocka_unit_test(test_decode_fd_flags),
        cmocka_unit_test(test_decode_every_valid_fd_length),
        cmocka_unit_test(test_decode_empty_and_trailing_bytes),
        cmocka_unit_test(test_malformed_headers),
        cmocka_unit_test(test_malformed_truncated_frames),
        cmocka_unit_test(test_malformed_lengths_and_ids),
        cmocka_unit_test(test_encode_matches_hand_written_bytes),
        cmocka_unit_test(test_encode_header_and_empty),
        cmocka_unit_test(test_encode_extended_classic_and_fd_without_brs),
        cmocka_unit_test(test_encode_rejects_invalid_frames_and_small_buffers),
        cmocka_unit_test(test_frame_size),
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_strerror_covers_codes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
