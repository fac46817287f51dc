/*
 * can_link_udp.c — the CAN link's cannelloni-over-UDP backend: spec
 * parsing, batching frames into datagrams, reading and checking datagrams
 * (see rins_can.h).
 */
#define _POSIX_C_SOURCE 200809L

#include "rins_can.h"

#include <errno.h>
#include <string.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "can_link_backend.h"

/* "255.255.255.255" plus its terminator. */
#define SPEC_ADDR_MAX 16u

/* ------------------------------------------------------------- spec parsing */

/* A decimal port of 1..5 digits, 0..65535, nothing else. */
static int parse_port(const char *text, size_t n, uint16_t *port)
{
    uint32_t value = 0u;
    size_t i;
    if (n == 0u || n > 5u) {
        return RINS_CAN_ERR_SPEC;
    }
    for (i = 0; i < n; ++i) {
        if (text[i] < '0' || text[i] > '9') {
            return RINS_CAN_ERR_SPEC;
        }
        value = value * 10u + (uint32_t)(text[i] - '0');
    }
    if (value > 0xFFFFu) {
        return RINS_CAN_ERR_SPEC;
    }
    *port = (uint16_t)value;
    return RINS_CAN_OK;
}

/* "ADDR:LOCALPORT:PEERPORT", split at the last two colons. */
static int parse_udp_spec(const char *rest, uint32_t *addr, uint16_t *local_port, uint16_t *peer_port)
{
    const size_t n = strlen(rest);
    size_t last = n;
    size_t middle = n;
    size_t i;
    char address[SPEC_ADDR_MAX];
    struct in_addr in;
    for (i = n; i > 0u; --i) {
        if (rest[i - 1u] == ':') {
            if (last == n) {
                last = i - 1u;
            } else {
                middle = i - 1u;
                break;
            }
        }
    }
    if (last == n || middle == n || middle == 0u || middle >= SPEC_ADDR_MAX) {
        return RINS_CAN_ERR_SPEC;
    }
    if (parse_port(&rest[middle + 1u], last - middle - 1u, local_port) != RINS_CAN_OK ||
        parse_port(&rest[last + 1u], n - last - 1u, peer_port) != RINS_CAN_OK) {
        return RINS_CAN_ERR_SPEC;
    }
    memcpy(address, rest, middle);
    address[middle] = '\0';
    if (inet_pton(AF_INET, address, &in) != 1) {
        return RINS_CAN_ERR_SPEC;
    }
    *addr = ntohl(in.s_addr);
    return RINS_CAN_OK;
}

static int is_loopback(uint32_t addr)
{
    return (addr >> 24) == 127u;
}

/* A peer must be one host: not 0.0.0.0, broadcast or multicast. */
static int is_unicast(uint32_t addr)
{
    return addr != 0u && addr != 0xFFFFFFFFu && (addr >> 28) != 0xEu;
}

static void fill_sockaddr(struct sockaddr_in *sin, uint32_t addr, uint16_t port)
{
    memset(sin, 0, sizeof *sin);
    sin->sin_family = AF_INET;
    sin->sin_addr.s_addr = htonl(addr);
    sin->sin_port = htons(port);
}

/* -------------------------------------------------------------------- UDP */

int can_udp_open(rins_can_link_t *link, const char *rest, int any)
{
    uint32_t addr = 0u;
    uint16_t local_port = 0u;
    uint16_t peer_port = 0u;
    struct sockaddr_in sin;
    socklen_t sin_length = (socklen_t)sizeof sin;
    int rc = parse_udp_spec(rest, &addr, &local_port, &peer_port);
    if (rc != RINS_CAN_OK) {
        return can_link_fail(link, rc);
    }
    if (!is_unicast(addr)) {
        return can_link_fail(link, RINS_CAN_ERR_SPEC);
    }
    if (!any && !is_loopback(addr)) {
        return can_link_fail(link, RINS_CAN_ERR_NOT_LOOPBACK);
    }
    link->fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (link->fd < 0) {
        link->os_errno = errno;
        return can_link_fail(link, RINS_CAN_ERR_SOCKET);
    }
    rc = can_link_socket_prepare(link);
    if (rc != RINS_CAN_OK) {
        return can_link_fail(link, rc);
    }
    /* "udp:" stays on the loopback interface by binding there. */
    fill_sockaddr(&sin, any ? INADDR_ANY : addr, local_port);
    if (bind(link->fd, (const struct sockaddr *)&sin, (socklen_t)sizeof sin) < 0) {
        link->os_errno = errno;
        return can_link_fail(link, RINS_CAN_ERR_BIND);
    }
    if (getsockname(link->fd, (struct sockaddr *)&sin, &sin_length) < 0) {
        link->os_errno = errno;
        return can_link_fail(link, RINS_CAN_ERR_SOCKET);
    }
    link->kind = RINS_CAN_KIND_UDP;
    link->local_port = ntohs(sin.sin_port);
    link->peer_addr = addr;
    link->peer_port = peer_port;
    return RINS_CAN_OK;
}

static void udp_tx_reset(rins_can_link_t *link)
{
    link->tx_count = 0u;
    link->tx_length = RINS_CANNELLONI_HEADER_SIZE;
}

int can_udp_flush(rins_can_link_t *link)
{
    struct sockaddr_in to;
    int rc;
    if (link->tx_count == 0u) {
        return RINS_CAN_OK;
    }
    if (link->peer_port == 0u) {
        /* the peer was cleared after these frames were taken */
        link->stats.tx_errors++;
        udp_tx_reset(link);
        return RINS_CAN_ERR_NO_PEER;
    }
    (void)rins_cannelloni_encode_header(link->tx_seq, link->tx_count, link->tx_buffer, sizeof link->tx_buffer);
    fill_sockaddr(&to, link->peer_addr, link->peer_port);
    rc = can_link_send_with_retry(link, link->tx_buffer, link->tx_length, &to);
    if (rc == RINS_CAN_ERR_TX_BUSY) {
        /* Kept, not dropped: on a lock-step link a datagram that cannot go
         * now must go later (the caller flushes again). */
        return rc;
    }
    if (rc != RINS_CAN_OK) {
        /* A hard failure: dropped and counted.  The seq is not advanced,
         * since the peer never saw this one. */
        link->stats.tx_errors++;
        udp_tx_reset(link);
        return rc;
    }
    link->stats.tx_frames += link->tx_count;
    link->stats.tx_datagrams++;
    link->tx_seq = (uint8_t)(link->tx_seq + 1u);
    udp_tx_reset(link);
    return RINS_CAN_OK;
}

int can_udp_append(rins_can_link_t *link, const rins_can_frame_t *frame)
{
    int rc;
    if (link->peer_port == 0u) {
        return RINS_CAN_ERR_NO_PEER;
    }
    rc = rins_cannelloni_encode_frame(frame, &link->tx_buffer[link->tx_length],
                                      sizeof link->tx_buffer - link->tx_length);
    if (rc == RINS_CAN_ERR_CAPACITY && link->tx_count > 0u) {
        rc = can_udp_flush(link);
        if (rc != RINS_CAN_OK) {
            return rc;
        }
        /* An empty datagram holds any frame (70 bytes at most). */
        rc = rins_cannelloni_encode_frame(frame, &link->tx_buffer[link->tx_length],
                                          sizeof link->tx_buffer - link->tx_length);
    }
    if (rc < 0) {
        return rc;
    }
    link->tx_length += (size_t)rc;
    link->tx_count++;
    return RINS_CAN_OK;
}

/* Delivers the next data frame of the buffered datagram: 1, or 0 when none is left. */
int can_udp_next_buffered(rins_can_link_t *link, rins_can_frame_t *frame)
{
    /* re-pointed each time so that the reader never refers to a stale copy */
    link->rx_reader.data = link->rx_buffer;
    while (link->rx_reader.remaining > 0u) {
        const int rc = rins_cannelloni_reader_next(&link->rx_reader, frame);
        if (rc == RINS_CANNELLONI_FRAME) {
            link->stats.rx_frames++;
            return 1;
        }
        if (rc == RINS_CANNELLONI_SKIPPED) {
            link->stats.rx_foreign++;
            continue;
        }
        /* DONE, or an error the validation pass should have caught */
        if (rc < 0) {
            link->stats.rx_malformed++;
        }
        break;
    }
    link->rx_reader.remaining = 0u;
    return 0;
}

/* Whole-datagram check before any frame is delivered, so that a malformed
 * datagram is dropped entirely rather than half delivered. */
static int udp_validate(const uint8_t *data, size_t length, uint8_t *seq, uint16_t *count)
{
    rins_cannelloni_reader_t reader;
    rins_can_frame_t scratch;
    int rc = rins_cannelloni_reader_init(&reader, data, length);
    if (rc != RINS_CAN_OK) {
        return rc;
    }
    *seq = reader.seq;
    *count = reader.remaining;
    do {
        rc = rins_cannelloni_reader_next(&reader, &scratch);
    } while (rc > 0);
    return rc;
}

static int udp_from_peer(const rins_can_link_t *link, const struct sockaddr_in *from, socklen_t from_length)
{
    return link->peer_port != 0u && from_length >= (socklen_t)sizeof *from && from->sin_family == AF_INET &&
           ntohl(from->sin_addr.s_addr) == link->peer_addr && ntohs(from->sin_port) == link->peer_port;
}

static void udp_track_seq(rins_can_link_t *link, uint8_t seq)
{
    if (link->rx_have_seq && seq != (uint8_t)(link->rx_last_seq + 1u)) {
        link->stats.rx_seq_gaps++;
    }
    link->rx_last_seq = seq;
    link->rx_have_seq = 1u;
}

int can_udp_take_datagram(rins_can_link_t *link, size_t length, int truncated, int from_peer)
{
    uint8_t seq = 0u;
    uint16_t count = 0u;
    if (!from_peer) {
        link->stats.rx_foreign++;
        return RX_DROPPED;
    }
    /* Larger than any datagram a cannelloni peer may send: the cut-off
     * tail cannot be checked, so the whole datagram goes. */
    if (truncated || length > sizeof link->rx_buffer ||
        udp_validate(link->rx_buffer, length, &seq, &count) != RINS_CAN_OK) {
        link->stats.rx_malformed++;
        return RX_DROPPED;
    }
    link->stats.rx_datagrams++;
    if (count == 0u) {
        /* empty datagrams carry nothing, not even a seq worth tracking */
        return RX_DROPPED;
    }
    udp_track_seq(link, seq);
    (void)rins_cannelloni_reader_init(&link->rx_reader, link->rx_buffer, length);
    return RX_LOADED;
}

int can_udp_read_datagram(rins_can_link_t *link)
{
    struct sockaddr_in from;
    struct iovec iov;
    struct msghdr msg;
    ssize_t n;
    memset(&from, 0, sizeof from);
    memset(&msg, 0, sizeof msg);
    iov.iov_base = link->rx_buffer;
    iov.iov_len = sizeof link->rx_buffer;
    msg.msg_name = &from;
    msg.msg_namelen = (socklen_t)sizeof from;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    n = recvmsg(link->fd, &msg, 0);
    if (n < 0) {
        return can_link_read_failed(link);
    }
    return can_udp_take_datagram(link, (size_t)n, (msg.msg_flags & MSG_TRUNC) != 0,
                                 udp_from_peer(link, &from, msg.msg_namelen));
}
