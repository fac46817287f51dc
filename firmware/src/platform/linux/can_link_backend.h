/*
 * can_link_backend.h — inside the Linux CAN link (not its API, rins_can.h):
 * the socket handling can_link.c shares with the two backends, and what
 * each backend gives the API.  Every function takes the open link it works
 * on; results are RINS_CAN_* codes unless said otherwise.
 */
#ifndef CAN_LINK_BACKEND_H
#define CAN_LINK_BACKEND_H

#include <stddef.h>

#include <netinet/in.h>

#include "rins_can.h"

/* Receive-side results of one non-blocking read (or a negative code). */
#define RX_EMPTY 0   /* nothing to read */
#define RX_FRAME 1   /* a frame was written to *frame (SocketCAN) */
#define RX_LOADED 2  /* a datagram with frames is buffered (UDP) */
#define RX_DROPPED 3 /* something was read and counted, nothing to deliver */

/* ------------------------------------------------ shared (can_link.c) */

/** Closes the socket, resets the link (keeping os_errno) and returns code. */
int can_link_fail(rins_can_link_t *link, int code);

/** Non-blocking, close-on-exec, a large receive buffer (best effort). */
int can_link_socket_prepare(rins_can_link_t *link);

/** Sends size bytes as one datagram (to) or frame (to == NULL: write()),
 *  waiting up to RINS_CAN_TX_WAIT_MS while the queue is full (then
 *  RINS_CAN_ERR_TX_BUSY: nothing sent, try again later). */
int can_link_send_with_retry(rins_can_link_t *link, const void *bytes, size_t size, const struct sockaddr_in *to);

/** 1 if err means "would block" (EAGAIN, EWOULDBLOCK). */
int can_link_would_block(int err);

/** What a failed non-blocking read (errno set) means: RX_DROPPED when
 *  interrupted (read again), RX_EMPTY when there is nothing, else
 *  RINS_CAN_ERR_RX with os_errno kept. */
int can_link_read_failed(rins_can_link_t *link);

/* ------------------------------------------------- UDP (can_link_udp.c) */

/** Opens "ADDR:LOCALPORT:PEERPORT" (the spec after "udp:" / "udp-any:"). */
int can_udp_open(rins_can_link_t *link, const char *rest, int any);

/** Sends the pending datagram, if any. */
int can_udp_flush(rins_can_link_t *link);

/** Appends a valid frame to the pending datagram (sending that first if full). */
int can_udp_append(rins_can_link_t *link, const rins_can_frame_t *frame);

/** The next data frame of the buffered datagram: 1, or 0 when none is left. */
int can_udp_next_buffered(rins_can_link_t *link, rins_can_frame_t *frame);

/** Reads one datagram without waiting: RX_EMPTY, RX_LOADED, RX_DROPPED or a negative code. */
int can_udp_read_datagram(rins_can_link_t *link);

/** What a received datagram becomes, without the socket: length bytes in
 *  link->rx_buffer (truncated: the kernel cut it; from_peer: it came from
 *  the peer's address and port), checked whole, counted and, if it holds
 *  frames, buffered for can_udp_next_buffered().  RX_LOADED or RX_DROPPED.
 *  (can_udp_read_datagram's second half; the fuzz target drives it.) */
int can_udp_take_datagram(rins_can_link_t *link, size_t length, int truncated, int from_peer);

/* ------------------------------------ SocketCAN (can_link_socketcan.c) */

/** Opens a raw CAN socket with CAN FD frames on interface ifname. */
int can_socketcan_open(rins_can_link_t *link, const char *ifname);

/** Writes a valid frame now. */
int can_socketcan_send(rins_can_link_t *link, const rins_can_frame_t *frame);

/** Reads one frame without waiting: RX_EMPTY, RX_FRAME, RX_DROPPED or a negative code. */
int can_socketcan_read_frame(rins_can_link_t *link, rins_can_frame_t *frame);

#endif /* CAN_LINK_BACKEND_H */
