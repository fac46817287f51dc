/*
 * can_link.c — the CAN link on the Linux virtual target: backend selection
 * by spec, the socket handling both backends share, and the API (see
 * rins_can.h; the backends: can_link_udp.c, can_link_socketcan.c).
 *
 * Both sockets are non-blocking: every wait is an explicit poll() with a
 * bounded timeout, so a stuck peer or bus can never hang the firmware loop.
 */
#define _POSIX_C_SOURCE 200809L

#include "rins_can.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "can_link_backend.h"

/* Sleep between retries on ENOBUFS: the device queue, not the socket, is
 * full then, so poll() for POLLOUT would return at once and spin. */
#define ENOBUFS_BACKOFF_MS 1

/* ------------------------------------------------------------------ helpers */

static void link_reset(rins_can_link_t *link)
{
    memset(link, 0, sizeof *link);
    link->kind = RINS_CAN_KIND_NONE;
    link->fd = -1;
    link->tx_length = RINS_CANNELLONI_HEADER_SIZE;
}

int can_link_fail(rins_can_link_t *link, int code)
{
    if (link->fd >= 0) {
        (void)close(link->fd);
    }
    {
        /* keep the errno of the failure across the reset, for the caller */
        const int os_errno = link->os_errno;
        link_reset(link);
        link->os_errno = os_errno;
    }
    return code;
}

static int64_t now_ms(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + (int64_t)(ts.tv_nsec / 1000000);
}

static void sleep_ms(int ms)
{
    struct timespec ts;
    ts.tv_sec = ms / 1000;
    ts.tv_nsec = (long)(ms % 1000) * 1000000L;
    (void)nanosleep(&ts, NULL);
}

/* Milliseconds left before deadline, clamped to [0, INT_MAX-ish]. */
static int remaining_ms(int64_t deadline)
{
    const int64_t left = deadline - now_ms();
    if (left <= 0) {
        return 0;
    }
    return (left > 0x7FFFFFFF) ? 0x7FFFFFFF : (int)left;
}

/* POSIX allows EWOULDBLOCK to differ from EAGAIN; on Linux they are equal. */
int can_link_would_block(int err)
{
#if EAGAIN == EWOULDBLOCK
    return err == EAGAIN;
#else
    return err == EAGAIN || err == EWOULDBLOCK;
#endif
}

int can_link_read_failed(rins_can_link_t *link)
{
    if (errno == EINTR) {
        return RX_DROPPED;
    }
    if (can_link_would_block(errno)) {
        return RX_EMPTY;
    }
    link->os_errno = errno;
    return RINS_CAN_ERR_RX;
}

/* A full socket queue (EAGAIN) or device queue (ENOBUFS): worth a retry. */
static int is_transient_tx_error(int err)
{
    return can_link_would_block(err) || err == ENOBUFS;
}

/* Non-blocking and close-on-exec, so the firmware never blocks in a
 * syscall and a spawned helper does not inherit the socket. */
int can_link_socket_prepare(rins_can_link_t *link)
{
    const int flags = fcntl(link->fd, F_GETFL);
    if (flags < 0 || fcntl(link->fd, F_SETFL, flags | O_NONBLOCK) < 0 ||
        fcntl(link->fd, F_SETFD, FD_CLOEXEC) < 0) {
        link->os_errno = errno;
        return RINS_CAN_ERR_SOCKET;
    }
    {
        /* Best effort: the kernel caps it at net.core.rmem_max, and a
         * smaller buffer only means earlier drops, which the seq gaps show. */
        const int bytes = RINS_CAN_RCVBUF_BYTES;
        (void)setsockopt(link->fd, SOL_SOCKET, SO_RCVBUF, &bytes, (socklen_t)sizeof bytes);
    }
    return RINS_CAN_OK;
}

/*
 * Sends size bytes as one datagram / frame, waiting up to
 * RINS_CAN_TX_WAIT_MS while the queue is full.  to == NULL: write().
 */
int can_link_send_with_retry(rins_can_link_t *link, const void *bytes, size_t size, const struct sockaddr_in *to)
{
    const int64_t deadline = now_ms() + RINS_CAN_TX_WAIT_MS;
    for (;;) {
        const ssize_t n = (to != NULL)
                              ? sendto(link->fd, bytes, size, 0, (const struct sockaddr *)to, (socklen_t)sizeof *to)
                              : write(link->fd, bytes, size);
        int err;
        int wait;
        if (n >= 0) {
            if ((size_t)n != size) {
                /* datagram sockets never write partially; treat it as I/O trouble */
                link->os_errno = EIO;
                return RINS_CAN_ERR_TX;
            }
            return RINS_CAN_OK;
        }
        err = errno;
        if (err == EINTR) {
            continue;
        }
        link->os_errno = err;
        if (!is_transient_tx_error(err)) {
            return RINS_CAN_ERR_TX;
        }
        wait = remaining_ms(deadline);
        if (wait == 0) {
            link->stats.tx_busy++;
            return RINS_CAN_ERR_TX_BUSY;
        }
        link->stats.tx_retries++;
        if (err == ENOBUFS) {
            sleep_ms(ENOBUFS_BACKOFF_MS);
        } else {
            struct pollfd pfd;
            pfd.fd = link->fd;
            pfd.events = POLLOUT;
            pfd.revents = 0;
            /* EINTR or a timeout both just lead to the next attempt */
            (void)poll(&pfd, 1, wait);
        }
    }
}

/* 1: readable, 0: timeout, negative: error.  timeout_ms < 0 waits forever. */
static int wait_readable(rins_can_link_t *link, int timeout_ms)
{
    struct pollfd pfd;
    int rc;
    pfd.fd = link->fd;
    pfd.events = POLLIN;
    pfd.revents = 0;
    rc = poll(&pfd, 1, timeout_ms);
    if (rc < 0) {
        if (errno == EINTR) {
            return 1; /* let the caller re-read and recompute its time left */
        }
        link->os_errno = errno;
        return RINS_CAN_ERR_RX;
    }
    if (rc > 0 && (pfd.revents & (POLLERR | POLLNVAL)) != 0 && (pfd.revents & POLLIN) == 0) {
        link->os_errno = EIO;
        return RINS_CAN_ERR_RX;
    }
    return rc > 0 ? 1 : 0;
}

/* ------------------------------------------------------------------- API */

static int starts_with(const char *text, const char *prefix)
{
    return strncmp(text, prefix, strlen(prefix)) == 0;
}

int rins_can_open(rins_can_link_t *link, const char *spec)
{
    if (link == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    link_reset(link);
    if (spec == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (starts_with(spec, "socketcan:")) {
        return can_socketcan_open(link, spec + strlen("socketcan:"));
    }
    if (starts_with(spec, "udp-any:")) {
        return can_udp_open(link, spec + strlen("udp-any:"), 1);
    }
    if (starts_with(spec, "udp:")) {
        return can_udp_open(link, spec + strlen("udp:"), 0);
    }
    return RINS_CAN_ERR_SPEC;
}

int rins_can_local_port(const rins_can_link_t *link)
{
    if (link == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (link->kind == RINS_CAN_KIND_NONE) {
        return RINS_CAN_ERR_NOT_OPEN;
    }
    if (link->kind != RINS_CAN_KIND_UDP) {
        return RINS_CAN_ERR_WRONG_KIND;
    }
    return (int)link->local_port;
}

int rins_can_set_udp_peer(rins_can_link_t *link, uint16_t port)
{
    if (link == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (link->kind == RINS_CAN_KIND_NONE) {
        return RINS_CAN_ERR_NOT_OPEN;
    }
    if (link->kind != RINS_CAN_KIND_UDP) {
        return RINS_CAN_ERR_WRONG_KIND;
    }
    link->peer_port = port;
    /* a new peer has its own sequence */
    link->rx_have_seq = 0u;
    return RINS_CAN_OK;
}

int rins_can_send(rins_can_link_t *link, const rins_can_frame_t *frame)
{
    int rc;
    if (link == NULL || frame == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (link->kind == RINS_CAN_KIND_NONE) {
        return RINS_CAN_ERR_NOT_OPEN;
    }
    rc = rins_can_frame_check(frame);
    if (rc != RINS_CAN_OK) {
        return rc;
    }
    return (link->kind == RINS_CAN_KIND_UDP) ? can_udp_append(link, frame) : can_socketcan_send(link, frame);
}

int rins_can_flush(rins_can_link_t *link)
{
    if (link == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (link->kind == RINS_CAN_KIND_NONE) {
        return RINS_CAN_ERR_NOT_OPEN;
    }
    return (link->kind == RINS_CAN_KIND_UDP) ? can_udp_flush(link) : RINS_CAN_OK;
}

int rins_can_receive(rins_can_link_t *link, rins_can_frame_t *frame, int timeout_ms)
{
    const int forever = timeout_ms < 0;
    const int64_t deadline = now_ms() + (forever ? 0 : timeout_ms);
    if (link == NULL || frame == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (link->kind == RINS_CAN_KIND_NONE) {
        return RINS_CAN_ERR_NOT_OPEN;
    }
    for (;;) {
        int rc;
        int wait;
        if (link->kind == RINS_CAN_KIND_UDP) {
            if (can_udp_next_buffered(link, frame)) {
                return 1;
            }
            rc = can_udp_read_datagram(link);
        } else {
            rc = can_socketcan_read_frame(link, frame);
        }
        if (rc < 0) {
            return rc;
        }
        if (rc == RX_FRAME) {
            return 1;
        }
        if (rc != RX_EMPTY) {
            continue; /* loaded or dropped: look again before waiting */
        }
        wait = forever ? -1 : remaining_ms(deadline);
        if (wait == 0) {
            return 0;
        }
        rc = wait_readable(link, wait);
        if (rc <= 0) {
            return rc;
        }
    }
}

int rins_can_fileno(const rins_can_link_t *link)
{
    if (link == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (link->kind == RINS_CAN_KIND_NONE) {
        return RINS_CAN_ERR_NOT_OPEN;
    }
    return link->fd;
}

void rins_can_get_stats(const rins_can_link_t *link, rins_can_stats_t *stats)
{
    if (stats == NULL) {
        return;
    }
    if (link == NULL) {
        memset(stats, 0, sizeof *stats);
        return;
    }
    *stats = link->stats;
}

void rins_can_close(rins_can_link_t *link)
{
    rins_can_stats_t stats;
    if (link == NULL) {
        return;
    }
    if (link->kind != RINS_CAN_KIND_NONE && link->fd >= 0) {
        (void)close(link->fd);
    }
    /* the counters outlive the socket, for a final report */
    stats = link->stats;
    link_reset(link);
    link->stats = stats;
}
