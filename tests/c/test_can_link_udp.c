/*
 * test_can_link_udp.c — the CAN link's UDP (cannelloni) backend over the
 * loopback: two links in one process on ephemeral ports, plus a raw UDP
 * socket that plays a misbehaving peer or a stranger.  Also the spec
 * parser, and SocketCAN where the kernel has it (skipped here otherwise).
 */
#define _POSIX_C_SOURCE 200809L

#include "test_can_support.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include "rins_can.h"

#define RECEIVE_TIMEOUT_MS 1000

/* ------------------------------------------------------------------ helpers */

/* A at 127.0.0.1:ephemeral, B at 127.0.0.1:ephemeral, each the other's peer. */
static void open_pair(rins_can_link_t *a, rins_can_link_t *b)
{
    char spec[64];
    int port_a;
    int port_b;
    assert_int_equal(rins_can_open(a, "udp:127.0.0.1:0:0"), RINS_CAN_OK);
    port_a = rins_can_local_port(a);
    assert_true(port_a > 0 && port_a <= 65535);
    (void)snprintf(spec, sizeof spec, "udp:127.0.0.1:0:%d", port_a);
    assert_int_equal(rins_can_open(b, spec), RINS_CAN_OK);
    port_b = rins_can_local_port(b);
    assert_true(port_b > 0 && port_b <= 65535 && port_b != port_a);
    assert_int_equal(rins_can_set_udp_peer(a, (uint16_t)port_b), RINS_CAN_OK);
}

/* A plain UDP socket on 127.0.0.1:ephemeral; its port in *port. */
static int raw_socket(uint16_t *port)
{
    struct sockaddr_in sin;
    socklen_t length = (socklen_t)sizeof sin;
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    assert_true(fd >= 0);
    memset(&sin, 0, sizeof sin);
    sin.sin_family = AF_INET;
    sin.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    sin.sin_port = 0;
    assert_int_equal(bind(fd, (const struct sockaddr *)&sin, (socklen_t)sizeof sin), 0);
    assert_int_equal(getsockname(fd, (struct sockaddr *)&sin, &length), 0);
    *port = ntohs(sin.sin_port);
    return fd;
}

static void raw_send(int fd, int port, const uint8_t *bytes, size_t length)
{
    struct sockaddr_in to;
    memset(&to, 0, sizeof to);
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    to.sin_port = htons((uint16_t)port);
    assert_int_equal(sendto(fd, bytes, length, 0, (const struct sockaddr *)&to, (socklen_t)sizeof to),
                     (ssize_t)length);
}

/* One datagram on the raw socket, waiting up to a second; its length. */
static size_t raw_receive(int fd, uint8_t *buffer, size_t capacity)
{
    struct pollfd pfd;
    ssize_t n;
    pfd.fd = fd;
    pfd.events = POLLIN;
    pfd.revents = 0;
    assert_int_equal(poll(&pfd, 1, RECEIVE_TIMEOUT_MS), 1);
    n = recv(fd, buffer, capacity, 0);
    assert_true(n >= 0);
    return (size_t)n;
}

static rins_can_frame_t numbered_fd_frame(uint32_t k, uint8_t len)
{
    rins_can_frame_t f;
    uint8_t i;
    memset(&f, 0, sizeof f);
    f.id = 0x10000u + k;
    f.extended = 1u;
    f.fd = 1u;
    f.brs = (uint8_t)(k & 1u);
    f.len = len;
    for (i = 0u; i < len; ++i) {
        f.data[i] = (uint8_t)(k * 31u + i);
    }
    return f;
}

static rins_can_frame_t classic_frame(uint32_t id, uint8_t len)
{
    rins_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    memset(f.data, (int)(id & 0xFFu), len);
    return f;
}

static void receive_expect(rins_can_link_t *link, const rins_can_frame_t *expected)
{
    rins_can_frame_t f;
    assert_int_equal(rins_can_receive(link, &f, RECEIVE_TIMEOUT_MS), 1);
    assert_frame_equal(&f, expected);
}

static void receive_expect_nothing(rins_can_link_t *link)
{
    rins_can_frame_t f;
    assert_int_equal(rins_can_receive(link, &f, 20), 0);
}

static double elapsed_ms(const struct timespec *since)
{
    struct timespec now;
    (void)clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - since->tv_sec) * 1e3 + (double)(now.tv_nsec - since->tv_nsec) * 1e-6;
}

/* -------------------------------------------------------------------- open */

static void test_open_rejects_bad_specs(void **state)
{
    static const char *const bad[] = {
        "",
        "tcp:127.0.0.1:0:1",
        "udp:",
        "udp:127.0.0.1",
        "udp:127.0.0.1:0",
        "udp:127.0.0.1::1",
        "udp:127.0.0.1:0:",
        "udp:127.0.0.1:x:1",
        "udp:127.0.0.1:70000:1",
        "udp:127.0.0.1:-1:1",
        "udp:127.0.0.1:0:123456",
        "udp::0:1",
        "udp:localhost:0:1",
        "udp:127.0.0.1.1:0:1",
        "udp:0.0.0.0:0:1",
        "udp-any:0.0.0.0:0:1",
        "udp-any:255.255.255.255:0:1",
        "udp-any:224.0.0.1:0:1",
        "socketcan:",
        "socketcan:an_interface_name_too_long",
        "UDP:127.0.0.1:0:1",
    };
    rins_can_link_t link;
    rins_can_frame_t f = classic_frame(1u, 0u);
    size_t i;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        const int rc = rins_can_open(&link, bad[i]);
        if (rc != RINS_CAN_ERR_SPEC) {
            fail_msg("spec \"%s\" gave %d (%s), expected RINS_CAN_ERR_SPEC", bad[i], rc, rins_can_strerror(rc));
        }
        /* a failed open leaves a closed link: every call says so */
        assert_int_equal(rins_can_fileno(&link), RINS_CAN_ERR_NOT_OPEN);
        assert_int_equal(rins_can_send(&link, &f), RINS_CAN_ERR_NOT_OPEN);
        assert_int_equal(rins_can_flush(&link), RINS_CAN_ERR_NOT_OPEN);
        assert_int_equal(rins_can_receive(&link, &f, 0), RINS_CAN_ERR_NOT_OPEN);
        assert_int_equal(rins_can_local_port(&link), RINS_CAN_ERR_NOT_OPEN);
        rins_can_close(&link);
    }
    assert_int_equal(rins_can_open(&link, NULL), RINS_CAN_ERR_NULL_ARGUMENT);
    assert_int_equal(rins_can_open(NULL, "udp:127.0.0.1:0:1"), RINS_CAN_ERR_NULL_ARGUMENT);
    rins_can_close(NULL);
}

static void test_open_refuses_non_loopback_unless_asked(void **state)
{
    rins_can_link_t link;
    (void)state;
    assert_int_equal(rins_can_open(&link, "udp:10.0.0.1:0:5000"), RINS_CAN_ERR_NOT_LOOPBACK);
    assert_int_equal(rins_can_open(&link, "udp:192.168.1.20:0:5000"), RINS_CAN_ERR_NOT_LOOPBACK);
    /* any 127/8 address is loopback */
    assert_int_equal(rins_can_open(&link, "udp:127.0.0.1:0:5000"), RINS_CAN_OK);
    rins_can_close(&link);
    /* udp-any binds all interfaces and may name a remote peer */
    assert_int_equal(rins_can_open(&link, "udp-any:10.0.0.1:0:5000"), RINS_CAN_OK);
    assert_true(rins_can_local_port(&link) > 0);
    assert_true(rins_can_fileno(&link) >= 0);
    rins_can_close(&link);
    rins_can_close(&link); /* twice is fine */
}

static void test_open_reports_port_in_use(void **state)
{
    rins_can_link_t a;
    rins_can_link_t b;
    char spec[64];
    (void)state;
    assert_int_equal(rins_can_open(&a, "udp:127.0.0.1:0:1"), RINS_CAN_OK);
    (void)snprintf(spec, sizeof spec, "udp:127.0.0.1:%d:1", rins_can_local_port(&a));
    assert_int_equal(rins_can_open(&b, spec), RINS_CAN_ERR_BIND);
    assert_int_equal(b.os_errno, EADDRINUSE);
    rins_can_close(&a);
    /* free again once A is gone */
    assert_int_equal(rins_can_open(&b, spec), RINS_CAN_OK);
    rins_can_close(&b);
}

static void test_socketcan_absent_is_reported_clearly(void **state)
{
    rins_can_link_t link;
    const int rc = rins_can_open(&link, "socketcan:rinsnosuchif");
    (void)state;
    /* no SocketCAN in the kernel (this host), or SocketCAN but no such interface */
    if (rc != RINS_CAN_ERR_NO_SOCKETCAN && rc != RINS_CAN_ERR_NO_INTERFACE) {
        fail_msg("socketcan:rinsnosuchif gave %d (%s)", rc, rins_can_strerror(rc));
    }
    assert_int_equal(rins_can_fileno(&link), RINS_CAN_ERR_NOT_OPEN);
    rins_can_close(&link);
}

/* -------------------------------------------------------------------- UDP */

static void test_udp_thousand_fd_frames_in_order(void **state)
{
    rins_can_link_t a;
    rins_can_link_t b;
    rins_can_stats_t sa;
    rins_can_stats_t sb;
    uint32_t k;
    (void)state;
    open_pair(&a, &b);
    /* All 1000 sent before any is read: 100 datagrams of 385 bytes sit in
     * B's receive buffer at once. */
    for (k = 0; k < 1000u; ++k) {
        const rins_can_frame_t f = numbered_fd_frame(k, 32u);
        assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
        if (k % 10u == 9u) {
            assert_int_equal(rins_can_flush(&a), RINS_CAN_OK);
        }
    }
    for (k = 0; k < 1000u; ++k) {
        const rins_can_frame_t want = numbered_fd_frame(k, 32u);
        receive_expect(&b, &want);
    }
    receive_expect_nothing(&b);
    rins_can_get_stats(&a, &sa);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sa.tx_frames, 1000);
    assert_int_equal(sa.tx_datagrams, 100);
    assert_int_equal(sa.tx_errors, 0);
    assert_int_equal(sa.rx_frames, 0);
    assert_int_equal(sb.rx_frames, 1000);
    assert_int_equal(sb.rx_datagrams, 100);
    assert_int_equal(sb.rx_malformed, 0);
    assert_int_equal(sb.rx_seq_gaps, 0);
    assert_int_equal(sb.rx_foreign, 0);
    assert_int_equal(sb.tx_frames, 0);
    /* the way back works too */
    {
        const rins_can_frame_t f = classic_frame(0x55u, 8u);
        assert_int_equal(rins_can_send(&b, &f), RINS_CAN_OK);
        assert_int_equal(rins_can_flush(&b), RINS_CAN_OK);
        receive_expect(&a, &f);
    }
    rins_can_close(&a);
    rins_can_close(&b);
    /* counters survive close */
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sb.rx_frames, 1000);
}

/* 20 FD64 (70 bytes each) + FD48 (54) + classic 8 (13) fill 1467 bytes after
 * the header: exactly 1472.  The next frame must go into a new datagram. */
static void test_udp_datagram_is_filled_to_1472_and_no_further(void **state)
{
    rins_can_link_t a;
    rins_can_link_t b;
    uint16_t raw_port;
    const int raw = raw_socket(&raw_port);
    uint8_t buffer[2048];
    rins_can_frame_t f;
    rins_can_stats_t sa;
    rins_cannelloni_reader_t r;
    uint32_t k;
    int count = 0;
    (void)state;
    open_pair(&a, &b);
    assert_int_equal(rins_can_set_udp_peer(&a, raw_port), RINS_CAN_OK);
    for (k = 0; k < 20u; ++k) {
        f = numbered_fd_frame(k, 64u);
        assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
    }
    f = numbered_fd_frame(20u, 48u);
    assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
    f = classic_frame(0x321u, 8u);
    assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
    rins_can_get_stats(&a, &sa);
    assert_int_equal(sa.tx_datagrams, 0);
    /* does not fit: the full one goes first */
    f = classic_frame(0x322u, 0u);
    assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
    rins_can_get_stats(&a, &sa);
    assert_int_equal(sa.tx_datagrams, 1);
    assert_int_equal(sa.tx_frames, 22);
    assert_int_equal(raw_receive(raw, buffer, sizeof buffer), 1472u);
    assert_int_equal(rins_cannelloni_reader_init(&r, buffer, 1472u), RINS_CAN_OK);
    assert_int_equal(r.seq, 0);
    assert_int_equal(r.remaining, 22);
    while (rins_cannelloni_reader_next(&r, &f) == RINS_CANNELLONI_FRAME) {
        ++count;
    }
    assert_int_equal(count, 22);
    assert_int_equal(r.offset, 1472u);
    /* the leftover frame on flush, seq 1 */
    assert_int_equal(rins_can_flush(&a), RINS_CAN_OK);
    assert_int_equal(raw_receive(raw, buffer, sizeof buffer), 5u + 5u);
    assert_int_equal(buffer[2], 1);
    assert_int_equal(rins_can_flush(&a), RINS_CAN_OK); /* nothing pending: no datagram */
    rins_can_get_stats(&a, &sa);
    assert_int_equal(sa.tx_datagrams, 2);
    assert_int_equal(sa.tx_frames, 23);
    (void)close(raw);
    rins_can_close(&a);
    rins_can_close(&b);
}

static void test_udp_seq_wrap_is_not_a_gap(void **state)
{
    rins_can_link_t a;
    rins_can_link_t b;
    rins_can_stats_t sb;
    uint32_t k;
    (void)state;
    open_pair(&a, &b);
    /* 300 one-frame datagrams: seq runs 0..255, 0..43 */
    for (k = 0; k < 300u; ++k) {
        const rins_can_frame_t f = numbered_fd_frame(k, 8u);
        assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
        assert_int_equal(rins_can_flush(&a), RINS_CAN_OK);
        receive_expect(&b, &f);
    }
    assert_int_equal(a.tx_seq, 300 % 256);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sb.rx_datagrams, 300);
    assert_int_equal(sb.rx_seq_gaps, 0);
    rins_can_close(&a);
    rins_can_close(&b);
}

/* B's peer is a raw socket sending hand-written datagrams: bad ones are
 * counted and skipped, the good ones after them still arrive. */
static void test_udp_malformed_from_peer_is_skipped(void **state)
{
    static const uint8_t good_seq5[] = {0x02, 0x00, 0x05, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x01, 0x01};
    /* seq 6: a good frame then classic len 9: dropped whole, the good frame too */
    static const uint8_t bad_len_seq6[] = {
        0x02, 0x00, 0x06, 0x00, 0x02,
        0x00, 0x00, 0x00, 0x09, 0x00,
        0x00, 0x00, 0x01, 0x23, 0x09, 1, 2, 3, 4, 5, 6, 7, 8, 9};
    static const uint8_t good_seq7[] = {0x02, 0x00, 0x07, 0x00, 0x01, 0x00, 0x00, 0x00, 0x02, 0x01, 0x02};
    static const uint8_t bad_version[] = {0x01, 0x00, 0x08, 0x00, 0x01, 0x00, 0x00, 0x00, 0x03, 0x00};
    static const uint8_t bad_op_code[] = {0x02, 0x05, 0x08, 0x00, 0x00};
    static const uint8_t bad_short[] = {0x02, 0x00, 0x08};
    static const uint8_t truncated[] = {0x02, 0x00, 0x08, 0x00, 0x01, 0x00, 0x00, 0x00, 0x04, 0x02, 0xff};
    static const uint8_t empty_seq_200[] = {0x02, 0x00, 0xc8, 0x00, 0x00};
    static const uint8_t good_seq8[] = {0x02, 0x00, 0x08, 0x00, 0x01, 0x00, 0x00, 0x00, 0x03, 0x01, 0x03};
    static const uint8_t good_seq255[] = {0x02, 0x00, 0xff, 0x00, 0x01, 0x00, 0x00, 0x00, 0x04, 0x01, 0x04};
    /* seq 0: an RTR 0x7FF DLC 5, then a data frame 0x005 */
    static const uint8_t rtr_and_data_seq0[] = {
        0x02, 0x00, 0x00, 0x00, 0x02,
        0x40, 0x00, 0x07, 0xff, 0x05,
        0x00, 0x00, 0x00, 0x05, 0x01, 0x05};
    uint8_t oversized[1600];
    rins_can_link_t a;
    rins_can_link_t b;
    rins_can_stats_t sb;
    uint16_t raw_port;
    const int raw = raw_socket(&raw_port);
    rins_can_frame_t want;
    (void)state;
    open_pair(&a, &b);
    assert_int_equal(rins_can_set_udp_peer(&b, raw_port), RINS_CAN_OK);

    raw_send(raw, rins_can_local_port(&b), good_seq5, sizeof good_seq5);
    raw_send(raw, rins_can_local_port(&b), bad_len_seq6, sizeof bad_len_seq6);
    raw_send(raw, rins_can_local_port(&b), good_seq7, sizeof good_seq7);
    want = classic_frame(0x001u, 1u);
    want.data[0] = 0x01u;
    receive_expect(&b, &want);
    want = classic_frame(0x002u, 1u);
    want.data[0] = 0x02u;
    receive_expect(&b, &want);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sb.rx_malformed, 1);
    assert_int_equal(sb.rx_datagrams, 2);
    assert_int_equal(sb.rx_frames, 2);
    assert_int_equal(sb.rx_seq_gaps, 1); /* 5 -> 7: seq 6 never counted as received */

    memcpy(oversized, good_seq8, sizeof good_seq8);
    memset(&oversized[sizeof good_seq8], 0, sizeof oversized - sizeof good_seq8);
    raw_send(raw, rins_can_local_port(&b), bad_version, sizeof bad_version);
    raw_send(raw, rins_can_local_port(&b), bad_op_code, sizeof bad_op_code);
    raw_send(raw, rins_can_local_port(&b), bad_short, sizeof bad_short);
    raw_send(raw, rins_can_local_port(&b), truncated, sizeof truncated);
    raw_send(raw, rins_can_local_port(&b), oversized, sizeof oversized);
    raw_send(raw, rins_can_local_port(&b), empty_seq_200, sizeof empty_seq_200);
    raw_send(raw, rins_can_local_port(&b), good_seq8, sizeof good_seq8);
    want = classic_frame(0x003u, 1u);
    want.data[0] = 0x03u;
    receive_expect(&b, &want);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sb.rx_malformed, 1 + 5);
    assert_int_equal(sb.rx_datagrams, 2 + 2); /* the empty one is well-formed */
    assert_int_equal(sb.rx_seq_gaps, 1);      /* 7 -> 8; the empty seq 200 is not tracked */

    /* 8 -> 255 is a gap; 255 -> 0 is not */
    raw_send(raw, rins_can_local_port(&b), good_seq255, sizeof good_seq255);
    raw_send(raw, rins_can_local_port(&b), rtr_and_data_seq0, sizeof rtr_and_data_seq0);
    want = classic_frame(0x004u, 1u);
    want.data[0] = 0x04u;
    receive_expect(&b, &want);
    want = classic_frame(0x005u, 1u);
    want.data[0] = 0x05u;
    receive_expect(&b, &want);
    receive_expect_nothing(&b);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sb.rx_seq_gaps, 2);
    assert_int_equal(sb.rx_foreign, 1); /* the RTR frame */
    assert_int_equal(sb.rx_frames, 5);
    assert_int_equal(sb.rx_malformed, 6);
    (void)close(raw);
    rins_can_close(&a);
    rins_can_close(&b);
}

/* A datagram from someone other than the peer — even a valid one — is
 * counted and dropped; the peer's next frame arrives. */
static void test_udp_foreign_source_is_ignored(void **state)
{
    static const uint8_t valid[] = {0x02, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x06, 0x66, 0x01, 0x66};
    static const uint8_t garbage[] = {0xde, 0xad, 0xbe, 0xef};
    rins_can_link_t a;
    rins_can_link_t b;
    rins_can_stats_t sb;
    uint16_t raw_port;
    const int raw = raw_socket(&raw_port);
    const rins_can_frame_t f = numbered_fd_frame(1u, 32u);
    (void)state;
    open_pair(&a, &b);
    raw_send(raw, rins_can_local_port(&b), valid, sizeof valid);
    raw_send(raw, rins_can_local_port(&b), garbage, sizeof garbage);
    assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
    assert_int_equal(rins_can_flush(&a), RINS_CAN_OK);
    receive_expect(&b, &f);
    receive_expect_nothing(&b);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sb.rx_foreign, 2);
    assert_int_equal(sb.rx_malformed, 0);
    assert_int_equal(sb.rx_frames, 1);
    assert_int_equal(sb.rx_datagrams, 1);
    (void)close(raw);
    rins_can_close(&a);
    rins_can_close(&b);
}

static void test_udp_receive_times_out(void **state)
{
    rins_can_link_t a;
    rins_can_link_t b;
    rins_can_frame_t f;
    struct timespec start;
    double ms;
    (void)state;
    open_pair(&a, &b);
    (void)clock_gettime(CLOCK_MONOTONIC, &start);
    assert_int_equal(rins_can_receive(&b, &f, 0), 0);
    assert_at_most(elapsed_ms(&start), 20.0);
    (void)clock_gettime(CLOCK_MONOTONIC, &start);
    assert_int_equal(rins_can_receive(&b, &f, 50), 0);
    ms = elapsed_ms(&start);
    assert_true(ms >= 45.0);
    assert_at_most(ms, 1000.0);
    /* a frame in flight is waited for, via the caller's poll() too */
    f = classic_frame(0x7u, 1u);
    assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
    assert_int_equal(rins_can_flush(&a), RINS_CAN_OK);
    {
        struct pollfd pfd;
        pfd.fd = rins_can_fileno(&b);
        pfd.events = POLLIN;
        pfd.revents = 0;
        assert_int_equal(poll(&pfd, 1, RECEIVE_TIMEOUT_MS), 1);
    }
    receive_expect(&b, &f);
    rins_can_close(&a);
    rins_can_close(&b);
}

static void test_udp_send_argument_errors(void **state)
{
    rins_can_link_t link;
    rins_can_stats_t s;
    rins_can_frame_t f = classic_frame(0x10u, 2u);
    (void)state;
    assert_int_equal(rins_can_open(&link, "udp:127.0.0.1:0:0"), RINS_CAN_OK);
    assert_int_equal(rins_can_send(&link, &f), RINS_CAN_ERR_NO_PEER);
    assert_int_equal(rins_can_flush(&link), RINS_CAN_OK); /* nothing was taken */
    assert_int_equal(rins_can_set_udp_peer(&link, 9u), RINS_CAN_OK);
    f.len = 9u;
    assert_int_equal(rins_can_send(&link, &f), RINS_CAN_ERR_BAD_LENGTH);
    f.len = 2u;
    f.brs = 1u;
    assert_int_equal(rins_can_send(&link, &f), RINS_CAN_ERR_BAD_FLAGS);
    f.brs = 0u;
    f.id = 0x800u;
    assert_int_equal(rins_can_send(&link, &f), RINS_CAN_ERR_BAD_ID);
    assert_int_equal(rins_can_send(&link, NULL), RINS_CAN_ERR_NULL_ARGUMENT);
    assert_int_equal(rins_can_send(NULL, &f), RINS_CAN_ERR_NULL_ARGUMENT);
    assert_int_equal(rins_can_receive(&link, NULL, 0), RINS_CAN_ERR_NULL_ARGUMENT);
    /* a frame taken, then the peer cleared: the flush drops and counts it */
    f.id = 0x10u;
    assert_int_equal(rins_can_send(&link, &f), RINS_CAN_OK);
    assert_int_equal(rins_can_set_udp_peer(&link, 0u), RINS_CAN_OK);
    assert_int_equal(rins_can_flush(&link), RINS_CAN_ERR_NO_PEER);
    rins_can_get_stats(&link, &s);
    assert_int_equal(s.tx_errors, 1);
    assert_int_equal(s.tx_frames, 0);
    assert_int_equal(rins_can_flush(&link), RINS_CAN_OK);
    rins_can_close(&link);
}

/* ---------------------------------------------------------------- SocketCAN */

/* Runs only where the kernel has SocketCAN and a vcan0 is up
 * (ip link add dev vcan0 type vcan && ip link set up vcan0); skipped here. */
static void test_socketcan_vcan0_loopback(void **state)
{
    rins_can_link_t a;
    rins_can_link_t b;
    rins_can_stats_t sa;
    rins_can_stats_t sb;
    uint32_t k;
    int rc = rins_can_open(&a, "socketcan:vcan0");
    (void)state;
    if (rc == RINS_CAN_ERR_NO_SOCKETCAN || rc == RINS_CAN_ERR_NO_INTERFACE) {
        print_message("socketcan:vcan0 not available (%s); skipped\n", rins_can_strerror(rc));
        skip();
    }
    assert_int_equal(rc, RINS_CAN_OK);
    assert_int_equal(rins_can_open(&b, "socketcan:vcan0"), RINS_CAN_OK);
    assert_int_equal(rins_can_local_port(&a), RINS_CAN_ERR_WRONG_KIND);
    assert_int_equal(rins_can_set_udp_peer(&a, 1u), RINS_CAN_ERR_WRONG_KIND);
    /* in windows of 50, since vcan drops what does not fit B's queue */
    for (k = 0; k < 1000u; k += 50u) {
        uint32_t j;
        for (j = k; j < k + 50u; ++j) {
            const rins_can_frame_t f = (j % 3u == 0u) ? classic_frame(j & 0x7FFu, (uint8_t)(j % 9u))
                                                      : numbered_fd_frame(j, 32u);
            assert_int_equal(rins_can_send(&a, &f), RINS_CAN_OK);
        }
        assert_int_equal(rins_can_flush(&a), RINS_CAN_OK);
        for (j = k; j < k + 50u; ++j) {
            const rins_can_frame_t f = (j % 3u == 0u) ? classic_frame(j & 0x7FFu, (uint8_t)(j % 9u))
                                                      : numbered_fd_frame(j, 32u);
            receive_expect(&b, &f);
        }
    }
    rins_can_get_stats(&a, &sa);
    rins_can_get_stats(&b, &sb);
    assert_int_equal(sa.tx_frames, 1000);
    assert_int_equal(sa.tx_errors, 0);
    assert_int_equal(sb.rx_frames, 1000);
    assert_int_equal(sb.rx_malformed, 0);
    rins_can_close(&a);
    rins_can_close(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_open_rejects_bad_specs),
        cmocka_unit_test(test_open_refuses_non_loopback_unless_asked),
        cmocka_unit_test(test_open_reports_port_in_use),
        cmocka_unit_test(test_socketcan_absent_is_reported_clearly),
        cmocka_unit_test(test_udp_thousand_fd_frames_in_order),
        cmocka_unit_test(test_udp_datagram_is_filled_to_1472_and_no_further),
        cmocka_unit_test(test_udp_seq_wrap_is_not_a_gap),
        cmocka_unit_test(test_udp_malformed_from_peer_is_skipped),
        cmocka_unit_test(test_udp_foreign_source_is_ignored),
        cmocka_unit_test(test_udp_receive_times_out),
        cmocka_unit_test(test_udp_send_argument_errors),
        cmocka_unit_test(test_socketcan_vcan0_loopback),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
