/*
 * rins_can.h — the firmware's CAN link layer on the Linux virtual target.
 *
 * One small API, two backends chosen by a spec string at open:
 *
 *   "socketcan:IFNAME"              a raw CAN socket on a (v)can interface,
 *                                   classic and CAN FD frames;
 *   "udp:ADDR:LOCALPORT:PEERPORT"   cannelloni v2 over UDP (the format the
 *                                   cannelloni tunnel speaks, so a host-side
 *                                   cannelloni can bridge it to a vcan); ADDR
 *                                   must be an IPv4 loopback address
 *                                   (127.0.0.0/8): the socket is bound to
 *                                   ADDR:LOCALPORT and talks to ADDR:PEERPORT;
 *   "udp-any:ADDR:LOCALPORT:PEERPORT"
 *                                   the same, but the socket is bound to all
 *                                   interfaces and ADDR (the peer) may be any
 *                                   unicast IPv4 address — a deliberate
 *                                   opt-in, since the link has no
 *                                   authentication.
 *
 * LOCALPORT 0 binds an ephemeral port (rins_can_local_port() tells which);
 * PEERPORT 0 leaves the peer unset until rins_can_set_udp_peer().
 *
 * The UDP backend batches: rins_can_send() appends the frame to a pending
 * datagram (sending the pending one first if the frame would not fit in
 * 1472 bytes, the largest UDP payload that fits a 1500-byte Ethernet MTU),
 * rins_can_flush() sends it.  The SocketCAN backend writes each frame at
 * once.  Neither backend drops a frame: a full transmit queue is waited on
 * (up to RINS_CAN_TX_WAIT_MS) and retried; when it stays full the call
 * returns RINS_CAN_ERR_TX_BUSY with the frame not taken (UDP: the pending
 * datagram kept), and the caller sends it again later (a lock-step link
 * must never lose a frame to a slow peer: platform/linux/can_tx_queue.h).
 *
 * No heap, no globals: all state lives in a rins_can_link_t the caller
 * owns.  A link is not thread-safe and must not be copied while open.
 *
 * Usage:
 *     rins_can_link_t link;
 *     int rc = rins_can_open(&link, "udp:127.0.0.1:0:20000");  // rc < 0: rins_can_strerror(rc)
 *     rins_can_send(&link, &frame);  ...  rins_can_flush(&link);
 *     while (rins_can_receive(&link, &frame, 10) == 1) { ... }
 *     rins_can_close(&link);
 *
 * The cannelloni codec at the end of this header is pure (no I/O) and is
 * what the UDP backend uses; it is exposed for tests and tools.
 */
#ifndef RINS_CAN_H
#define RINS_CAN_H

#include <stddef.h>
#include <stdint.h>

#include "rins_can_frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ------------------------------------------------------------ status codes */

/* The link's codes, next to the frame codes of rins_can_frame.h (RINS_CAN_OK,
 * RINS_CAN_ERR_NULL_ARGUMENT -101, RINS_CAN_ERR_BAD_ID / BAD_LENGTH /
 * BAD_FLAGS -130..-132) in the CAN range -100..-199, apart from the
 * navigation core's codes (rins_status.h), so a log line mixing both is never
 * ambiguous. */
typedef enum {
    /* usage */
    RINS_CAN_ERR_SPEC = -102,          /**< spec string not understood (kind, address, port, interface name) */
    RINS_CAN_ERR_NOT_LOOPBACK = -103,  /**< "udp:" with a non-loopback address; use "udp-any:" to mean it */
    RINS_CAN_ERR_NOT_OPEN = -104,      /**< the link is not open */
    RINS_CAN_ERR_WRONG_KIND = -105,    /**< a UDP-only call on a SocketCAN link */
    RINS_CAN_ERR_NO_PEER = -106,       /**< UDP send with no peer port set */
    /* opening */
    RINS_CAN_ERR_NO_SOCKETCAN = -110,  /**< the kernel has no SocketCAN (PF_CAN / CAN_RAW unsupported) */
    RINS_CAN_ERR_NO_CAN_FD = -111,     /**< the kernel refuses CAN_RAW_FD_FRAMES */
    RINS_CAN_ERR_NO_INTERFACE = -112,  /**< no such network interface */
    RINS_CAN_ERR_SOCKET = -113,        /**< socket(), fcntl() or setsockopt() failed (see os_errno) */
    RINS_CAN_ERR_BIND = -114,          /**< bind() failed, e.g. port in use (see os_errno) */
    /* I/O */
    RINS_CAN_ERR_TX = -120,            /**< send failed (not a full queue); counted in tx_errors */
    RINS_CAN_ERR_TX_BUSY = -122,       /**< the transmit queue stayed full for RINS_CAN_TX_WAIT_MS: the frame
                                            (UDP: the pending datagram) is kept, nothing lost; send again later */
    RINS_CAN_ERR_RX = -121,            /**< poll() or receive failed (see os_errno) */
    /* codec (the frame codes -130..-132 are rins_can_frame.h's) */
    RINS_CAN_ERR_CAPACITY = -133,      /**< output buffer too small, or more than 65535 frames */
    RINS_CAN_ERR_SHORT = -134,         /**< datagram shorter than the 5-byte header */
    RINS_CAN_ERR_VERSION = -135,       /**< cannelloni version is not 2 */
    RINS_CAN_ERR_OP_CODE = -136,       /**< cannelloni op code is not DATA (0) */
    RINS_CAN_ERR_TRUNCATED = -137      /**< a frame runs past the end of the datagram */
} rins_can_status_t;

/** A short description of a RINS_CAN_* code (the frame codes too); never NULL. */
const char *rins_can_strerror(int code);

/* ------------------------------------------------------------------- link */

/** Bytes of a UDP datagram the link sends at most (1500 MTU - IPv4 - UDP). */
#define RINS_CAN_UDP_TX_BUFFER 1472
/** Receive buffer: room for a full-MTU datagram from a less careful peer. */
#define RINS_CAN_UDP_RX_BUFFER 1500
/** How long a send waits for a full transmit queue before failing. */
#define RINS_CAN_TX_WAIT_MS 100
/** Receive buffer the link asks the kernel for (best effort, capped by net.core.rmem_max). */
#define RINS_CAN_RCVBUF_BYTES (4 * 1024 * 1024)

/**
 * Counters since open.  All monotonic.
 *   tx_frames     frames handed to the kernel (UDP: counted when their datagram is sent)
 *   tx_datagrams  UDP datagrams sent (0 on SocketCAN)
 *   tx_errors     sends that failed for good; UDP: per datagram, whose frames are dropped
 *   tx_retries    retries after a full queue (EAGAIN / ENOBUFS), one per retry
 *   tx_busy       sends given up after RINS_CAN_TX_WAIT_MS of a full queue, kept for a later try
 *   rx_frames     data frames returned by rins_can_receive()
 *   rx_datagrams  well-formed UDP datagrams from the peer, empty ones included (0 on SocketCAN)
 *   rx_malformed  UDP datagrams from the peer dropped whole as malformed; SocketCAN:
 *                 reads of unexpected size or with an invalid length
 *   rx_seq_gaps   UDP datagrams from the peer whose seq was not the previous one + 1
 *                 (mod 256); the first datagram after open / set_udp_peer sets the reference
 *   rx_foreign    UDP datagrams from another address or port than the peer, plus
 *                 received RTR and error frames (each), none of which is delivered
 */
typedef struct {
    uint64_t tx_frames;
    uint64_t tx_datagrams;
    uint64_t tx_errors;
    uint64_t tx_retries;
    uint64_t tx_busy;
    uint64_t rx_frames;
    uint64_t rx_datagrams;
    uint64_t rx_malformed;
    uint64_t rx_seq_gaps;
    uint64_t rx_foreign;
} rins_can_stats_t;

typedef enum {
    RINS_CAN_KIND_NONE = 0,
    RINS_CAN_KIND_UDP = 1,
    RINS_CAN_KIND_SOCKETCAN = 2
} rins_can_kind_t;

/** Incremental reader over one cannelloni datagram (see the codec below). */
typedef struct {
    const uint8_t *data;
    size_t length;
    size_t offset;       /**< next byte to parse */
    uint16_t remaining;  /**< frames the header announced that are not parsed yet */
    uint8_t seq;         /**< the datagram's sequence number */
} rins_cannelloni_reader_t;

/** Link state.  The fields are the link's: read them (stats through
 *  rins_can_get_stats()), never write them. */
typedef struct {
    rins_can_kind_t kind;                    /**< NONE when not open */
    int fd;                                  /**< the socket, -1 when not open */
    int os_errno;                            /**< errno of the last failed system call, 0 if none */
    /* UDP addressing, host byte order */
    uint32_t peer_addr;
    uint16_t peer_port;                      /**< 0: no peer yet */
    uint16_t local_port;
    /* UDP transmit: one pending datagram */
    uint8_t tx_seq;                          /**< seq of the next datagram sent */
    uint16_t tx_count;                       /**< frames in the pending datagram; 0: nothing pending */
    size_t tx_length;                        /**< bytes used in tx_buffer, the header's 5 included */
    uint8_t tx_buffer[RINS_CAN_UDP_TX_BUFFER];
    /* UDP receive: the last datagram, parsed one frame per receive call */
    uint8_t rx_buffer[RINS_CAN_UDP_RX_BUFFER];
    rins_cannelloni_reader_t rx_reader;      /**< over rx_buffer; remaining 0: nothing buffered */
    uint8_t rx_last_seq;
    uint8_t rx_have_seq;                     /**< rx_last_seq is valid */
    rins_can_stats_t stats;
} rins_can_link_t;

/**
 * Opens a link as the spec says (see the top of this header).  Returns
 * RINS_CAN_OK, or a negative code with *link left closed (safe to close
 * again).  On this host without SocketCAN, "socketcan:..." gives
 * RINS_CAN_ERR_NO_SOCKETCAN.
 */
int rins_can_open(rins_can_link_t *link, const char *spec);

/** The bound UDP port (useful with LOCALPORT 0), or a negative code. */
int rins_can_local_port(const rins_can_link_t *link);

/** Sets the UDP peer port (the peer address stays the spec's); 0 clears it.
 *  Restarts the receive seq tracking.  Returns 0 or a negative code. */
int rins_can_set_udp_peer(rins_can_link_t *link, uint16_t port);

/**
 * Sends a data frame.  UDP: appends it to the pending datagram, sending that
 * first if the frame would not fit (call rins_can_flush() to send the rest);
 * SocketCAN: writes it now.  Returns 0, RINS_CAN_ERR_BAD_* for an invalid
 * frame (nothing sent), RINS_CAN_ERR_NO_PEER, RINS_CAN_ERR_TX_BUSY when the
 * queue stayed full for RINS_CAN_TX_WAIT_MS (this frame not taken; UDP: the
 * pending datagram that had to go first is kept), or RINS_CAN_ERR_TX.
 */
int rins_can_send(rins_can_link_t *link, const rins_can_frame_t *frame);

/** UDP: sends the pending datagram, if any (kept when the queue stays full,
 *  RINS_CAN_ERR_TX_BUSY: flush again later; dropped and counted when the
 *  kernel refuses it otherwise, RINS_CAN_ERR_TX); SocketCAN: nothing to do.
 *  Returns 0 or a negative code. */
int rins_can_flush(rins_can_link_t *link);

/**
 * Waits up to timeout_ms (0: don't wait; negative: wait indefinitely) for a
 * data frame.  Returns 1 with *frame filled, 0 on timeout, or a negative
 * code on an I/O error.  Malformed datagrams, datagrams from others than the
 * peer, RTR and error frames are counted and skipped, never returned.
 */
int rins_can_receive(rins_can_link_t *link, rins_can_frame_t *frame, int timeout_ms);

/** The socket, for the caller's own poll(); or a negative code.  A readable
 *  socket does not guarantee a frame (it may be a foreign datagram), and a
 *  UDP link can hold buffered frames while the socket is not readable:
 *  call rins_can_receive(..., 0) until it returns 0 before polling. */
int rins_can_fileno(const rins_can_link_t *link);

/** Copies the counters into *stats (zeros if link is NULL). */
void rins_can_get_stats(const rins_can_link_t *link, rins_can_stats_t *stats);

/** Closes the socket.  A pending UDP datagram is discarded, not sent: flush
 *  first.  The counters stay readable until the next open.  Safe to call
 *  again, and after a failed open (not on a link never passed to open). */
void rins_can_close(rins_can_link_t *link);

/* ------------------------------------------------- cannelloni v2 codec (pure) */

/*
 * Wire format, big-endian:
 *   header  version u8 = 2, op_code u8 = 0 (DATA), seq u8, count u16
 *   frame   can_id u32 (Linux flags: EFF 0x80000000 for 29-bit ids,
 *           RTR 0x40000000, ERR 0x20000000), len u8 (0x80 marks CAN FD,
 *           the low 7 bits are the length), FD only: flags u8 (BRS 0x01,
 *           ESI 0x02, FDF 0x04; others ignored), then len data bytes (none
 *           for RTR)
 * Bytes after the count-th frame are ignored.  Malformed: a length not
 * valid for the frame's kind, a frame running past the end, RTR on an FD
 * frame (CAN FD has no remote frames), and a base-format id with bits above
 * the 11th set (it would otherwise alias another id).  RTR and error frames
 * are parsed (their lengths checked) and reported as skipped.
 */
#define RINS_CANNELLONI_VERSION 2u
#define RINS_CANNELLONI_OP_DATA 0u
#define RINS_CANNELLONI_HEADER_SIZE 5u
#define RINS_CANNELLONI_MAX_DATAGRAM 1472u

/** Positive results of rins_cannelloni_reader_next(). */
#define RINS_CANNELLONI_DONE 0     /**< all count frames parsed */
#define RINS_CANNELLONI_FRAME 1    /**< a data frame was written to *frame */
#define RINS_CANNELLONI_SKIPPED 2  /**< an RTR or error frame was parsed and skipped; *frame untouched */

/** Encoded size of a valid frame (5 or 6 + len), 0 if frame is NULL or invalid. */
size_t rins_cannelloni_frame_size(const rins_can_frame_t *frame);

/** Writes the 5-byte header.  Returns the bytes written or RINS_CAN_ERR_CAPACITY / NULL_ARGUMENT. */
int rins_cannelloni_encode_header(uint8_t seq, uint16_t count, uint8_t *out, size_t capacity);

/** Writes one frame.  Returns the bytes written or a negative code (invalid
 *  frame, too small a buffer: nothing is written then). */
int rins_cannelloni_encode_frame(const rins_can_frame_t *frame, uint8_t *out, size_t capacity);

/** Writes a whole datagram of n_frames frames (frames may be NULL when
 *  n_frames is 0).  Returns the bytes written or a negative code. */
int rins_cannelloni_encode(uint8_t seq, const rins_can_frame_t *frames, size_t n_frames, uint8_t *out,
                           size_t capacity);

/** Checks the header of data[0..length) and prepares to read its frames;
 *  the data must outlive the reader.  Returns 0 or RINS_CAN_ERR_SHORT /
 *  VERSION / OP_CODE / NULL_ARGUMENT. */
int rins_cannelloni_reader_init(rins_cannelloni_reader_t *reader, const uint8_t *data, size_t length);

/** Parses the next frame.  Returns RINS_CANNELLONI_FRAME, _SKIPPED or _DONE,
 *  or RINS_CAN_ERR_TRUNCATED / BAD_LENGTH / BAD_FLAGS / BAD_ID for a malformed frame,
 *  after which the reader returns _DONE (the datagram cannot be resynced). */
int rins_cannelloni_reader_next(rins_cannelloni_reader_t *reader, rins_can_frame_t *frame);

#ifdef __cplusplus
}
#endif

#endif /* RINS_CAN_H */
