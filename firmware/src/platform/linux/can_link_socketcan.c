/*
 * can_link_socketcan.c — the CAN link's SocketCAN backend: a raw CAN socket
 * with CAN FD frames on a (v)can interface (see rins_can.h).
 */
#define _POSIX_C_SOURCE 200809L

#include "rins_can.h"

#include <errno.h>
#include <string.h>
#include <unistd.h>

#include <net/if.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "can_link_backend.h"

/* SocketCAN is Linux-only; elsewhere the UDP backend still builds and
 * "socketcan:" reports RINS_CAN_ERR_NO_SOCKETCAN. */
#if defined(__linux__)
#include <linux/can.h>
#include <linux/can/raw.h>
#define RINS_HAVE_SOCKETCAN 1
#else
#define RINS_HAVE_SOCKETCAN 0
#endif

/* Interface names are at most IFNAMSIZ - 1 characters. */
#define SPEC_IFNAME_MAX 15u

/* -------------------------------------------------------------- SocketCAN */

#if RINS_HAVE_SOCKETCAN

int can_socketcan_open(rins_can_link_t *link, const char *ifname)
{
    const size_t n = strlen(ifname);
    struct sockaddr_can addr;
    unsigned index;
    int rc;
    const int enable = 1;
    if (n == 0u || n > SPEC_IFNAME_MAX || strchr(ifname, '/') != NULL || strchr(ifname, ':') != NULL) {
        return can_link_fail(link, RINS_CAN_ERR_SPEC);
    }
    link->fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (link->fd < 0) {
        link->os_errno = errno;
        /* No CAN in the kernel (or the can-raw module missing): say so
         * plainly, it is the usual case on hosts and containers. */
        if (errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT || errno == ESOCKTNOSUPPORT) {
            return can_link_fail(link, RINS_CAN_ERR_NO_SOCKETCAN);
        }
        return can_link_fail(link, RINS_CAN_ERR_SOCKET);
    }
    rc = can_link_socket_prepare(link);
    if (rc != RINS_CAN_OK) {
        return can_link_fail(link, rc);
    }
    if (setsockopt(link->fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &enable, (socklen_t)sizeof enable) < 0) {
        link->os_errno = errno;
        return can_link_fail(link, RINS_CAN_ERR_NO_CAN_FD);
    }
    index = if_nametoindex(ifname);
    if (index == 0u) {
        link->os_errno = errno;
        return can_link_fail(link, RINS_CAN_ERR_NO_INTERFACE);
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)index;
    if (bind(link->fd, (const struct sockaddr *)&addr, (socklen_t)sizeof addr) < 0) {
        link->os_errno = errno;
        return can_link_fail(link, (errno == ENODEV) ? RINS_CAN_ERR_NO_INTERFACE : RINS_CAN_ERR_BIND);
    }
    link->kind = RINS_CAN_KIND_SOCKETCAN;
    return RINS_CAN_OK;
}

int can_socketcan_send(rins_can_link_t *link, const rins_can_frame_t *frame)
{
    const canid_t can_id = (canid_t)(frame->id | (frame->extended ? CAN_EFF_FLAG : 0u));
    int rc;
    /* The MTU written tells the kernel which kind of frame it is. */
    if (frame->fd) {
        struct canfd_frame cfd;
        memset(&cfd, 0, sizeof cfd);
        cfd.can_id = can_id;
        cfd.len = frame->len;
        cfd.flags = (uint8_t)(frame->brs ? CANFD_BRS : 0u);
        memcpy(cfd.data, frame->data, frame->len);
        rc = can_link_send_with_retry(link, &cfd, CANFD_MTU, NULL);
    } else {
        struct can_frame cf;
        memset(&cf, 0, sizeof cf);
        cf.can_id = can_id;
        /* can_dlc, not len: the name every header version has */
        cf.can_dlc = frame->len;
        memcpy(cf.data, frame->data, frame->len);
        rc = can_link_send_with_retry(link, &cf, CAN_MTU, NULL);
    }
    if (rc == RINS_CAN_ERR_TX_BUSY) {
        return rc; /* not written: the caller sends it again */
    }
    if (rc != RINS_CAN_OK) {
        link->stats.tx_errors++;
        return rc;
    }
    link->stats.tx_frames++;
    return RINS_CAN_OK;
}

int can_socketcan_read_frame(rins_can_link_t *link, rins_can_frame_t *frame)
{
    /* a canfd_frame holds both: the two structs share their layout */
    struct canfd_frame cfd;
    ssize_t n;
    int fd;
    int extended;
    n = read(link->fd, &cfd, sizeof cfd);
    if (n < 0) {
        return can_link_read_failed(link);
    }
    if ((size_t)n != CANFD_MTU && (size_t)n != CAN_MTU) {
        link->stats.rx_malformed++;
        return RX_DROPPED;
    }
    if ((cfd.can_id & (CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0u) {
        link->stats.rx_foreign++;
        return RX_DROPPED;
    }
    fd = (size_t)n == CANFD_MTU;
    extended = (cfd.can_id & CAN_EFF_FLAG) != 0u;
    frame->id = (uint32_t)(cfd.can_id & CAN_EFF_MASK);
    frame->extended = (uint8_t)extended;
    frame->fd = (uint8_t)fd;
    frame->brs = (uint8_t)(fd && (cfd.flags & CANFD_BRS) != 0u);
    frame->len = cfd.len;
    if (rins_can_frame_check(frame) != RINS_CAN_OK) {
        link->stats.rx_malformed++;
        return RX_DROPPED;
    }
    memcpy(frame->data, cfd.data, frame->len);
    link->stats.rx_frames++;
    return RX_FRAME;
}

#else /* !RINS_HAVE_SOCKETCAN */

int can_socketcan_open(rins_can_link_t *link, const char *ifname)
{
    (void)ifname;
    return can_link_fail(link, RINS_CAN_ERR_NO_SOCKETCAN);
}

int can_socketcan_send(rins_can_link_t *link, const rins_can_frame_t *frame)
{
    (void)link;
    (void)frame;
    return RINS_CAN_ERR_NOT_OPEN;
}

int can_socketcan_read_frame(rins_can_link_t *link, rins_can_frame_t *frame)
{
    (void)link;
    (void)frame;
    return RINS_CAN_ERR_NOT_OPEN;
}

#endif /* RINS_HAVE_SOCKETCAN */
