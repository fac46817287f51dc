/*
 * can_frame_codec.c — the cannelloni v2 codec, the UDP link's wire format,
 * and the CAN status texts (see rins_can.h).  Pure: no I/O, no errno, no
 * allocation.  The status texts are here rather than in can_link.c because
 * they cover the codec's and the frame checks' codes too.
 */
#include "rins_can.h"

#include <string.h>

/* Linux can_id flag bits (<linux/can.h>), repeated here so that the codec
 * does not depend on Linux headers. */
#define CAN_ID_EFF_FLAG 0x80000000u
#define CAN_ID_RTR_FLAG 0x40000000u
#define CAN_ID_ERR_FLAG 0x20000000u

#define LEN_FD_FLAG 0x80u
#define LEN_MASK 0x7Fu
#define FD_FLAG_BRS 0x01u

/* Frame bytes before the payload: can_id and len. */
#define FRAME_BASE_SIZE 5u

/* ------------------------------------------------------------ big-endian */

static void put_u16(uint8_t *out, uint16_t value)
{
    out[0] = (uint8_t)(value >> 8);
    out[1] = (uint8_t)value;
}

static void put_u32(uint8_t *out, uint32_t value)
{
    out[0] = (uint8_t)(value >> 24);
    out[1] = (uint8_t)(value >> 16);
    out[2] = (uint8_t)(value >> 8);
    out[3] = (uint8_t)value;
}

static uint16_t get_u16(const uint8_t *in)
{
    return (uint16_t)(((unsigned)in[0] << 8) | (unsigned)in[1]);
}

static uint32_t get_u32(const uint8_t *in)
{
    return ((uint32_t)in[0] << 24) | ((uint32_t)in[1] << 16) | ((uint32_t)in[2] << 8) | (uint32_t)in[3];
}

/* ------------------------------------------------------------------ encode */

size_t rins_cannelloni_frame_size(const rins_can_frame_t *frame)
{
    if (frame == NULL || rins_can_frame_check(frame) != RINS_CAN_OK) {
        return 0u;
    }
    return FRAME_BASE_SIZE + (frame->fd ? 1u : 0u) + (size_t)frame->len;
}

int rins_cannelloni_encode_header(uint8_t seq, uint16_t count, uint8_t *out, size_t capacity)
{
    if (out == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (capacity < RINS_CANNELLONI_HEADER_SIZE) {
        return RINS_CAN_ERR_CAPACITY;
    }
    out[0] = (uint8_t)RINS_CANNELLONI_VERSION;
    out[1] = (uint8_t)RINS_CANNELLONI_OP_DATA;
    out[2] = seq;
    put_u16(&out[3], count);
    return (int)RINS_CANNELLONI_HEADER_SIZE;
}

int rins_cannelloni_encode_frame(const rins_can_frame_t *frame, uint8_t *out, size_t capacity)
{
    size_t size;
    size_t at;
    int rc;
    if (frame == NULL || out == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    rc = rins_can_frame_check(frame);
    if (rc != RINS_CAN_OK) {
        return rc;
    }
    size = rins_cannelloni_frame_size(frame);
    if (size > capacity) {
        return RINS_CAN_ERR_CAPACITY;
    }
    put_u32(out, frame->id | (frame->extended ? CAN_ID_EFF_FLAG : 0u));
    out[4] = (uint8_t)(frame->len | (frame->fd ? LEN_FD_FLAG : 0u));
    at = FRAME_BASE_SIZE;
    if (frame->fd) {
        /* ESI is the transmitting controller's business, FDF is implied by
         * the 0x80 in len: only BRS is ours to say. */
        out[at++] = (uint8_t)(frame->brs ? FD_FLAG_BRS : 0u);
    }
    memcpy(&out[at], frame->data, frame->len);
    return (int)size;
}

int rins_cannelloni_encode(uint8_t seq, const rins_can_frame_t *frames, size_t n_frames, uint8_t *out,
                           size_t capacity)
{
    size_t at;
    size_t i;
    int rc;
    if (out == NULL || (frames == NULL && n_frames > 0u)) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    /* The count field is 16 bits; the int result must hold the size too. */
    if (n_frames > 0xFFFFu || capacity > (size_t)0x7FFFFFFF) {
        return RINS_CAN_ERR_CAPACITY;
    }
    rc = rins_cannelloni_encode_header(seq, (uint16_t)n_frames, out, capacity);
    if (rc < 0) {
        return rc;
    }
    at = (size_t)rc;
    for (i = 0; i < n_frames; ++i) {
        rc = rins_cannelloni_encode_frame(&frames[i], &out[at], capacity - at);
        if (rc < 0) {
            return rc;
        }
        at += (size_t)rc;
    }
    return (int)at;
}

/* ------------------------------------------------------------------ decode */

int rins_cannelloni_reader_init(rins_cannelloni_reader_t *reader, const uint8_t *data, size_t length)
{
    if (reader == NULL || data == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    reader->data = data;
    reader->length = length;
    reader->offset = length;
    reader->remaining = 0u;
    reader->seq = 0u;
    if (length < RINS_CANNELLONI_HEADER_SIZE) {
        return RINS_CAN_ERR_SHORT;
    }
    if (data[0] != RINS_CANNELLONI_VERSION) {
        return RINS_CAN_ERR_VERSION;
    }
    if (data[1] != RINS_CANNELLONI_OP_DATA) {
        return RINS_CAN_ERR_OP_CODE;
    }
    reader->seq = data[2];
    reader->remaining = get_u16(&data[3]);
    reader->offset = RINS_CANNELLONI_HEADER_SIZE;
    return RINS_CAN_OK;
}

/* Stops the reader after a malformed frame: nothing after it can be trusted. */
static int reader_fail(rins_cannelloni_reader_t *reader, int code)
{
    reader->remaining = 0u;
    reader->offset = reader->length;
    return code;
}

int rins_cannelloni_reader_next(rins_cannelloni_reader_t *reader, rins_can_frame_t *frame)
{
    const uint8_t *p;
    uint32_t raw_id;
    unsigned len_byte;
    unsigned len;
    unsigned fd_flags = 0u;
    size_t at;
    size_t payload;
    int fd;
    int extended;
    int foreign;
    if (reader == NULL || frame == NULL || reader->data == NULL) {
        return RINS_CAN_ERR_NULL_ARGUMENT;
    }
    if (reader->remaining == 0u) {
        return RINS_CANNELLONI_DONE;
    }
    /* With offset <= length checked first, the differences below cannot wrap. */
    if (reader->offset > reader->length || reader->length - reader->offset < FRAME_BASE_SIZE) {
        return reader_fail(reader, RINS_CAN_ERR_TRUNCATED);
    }
    p = &reader->data[reader->offset];
    raw_id = get_u32(p);
    len_byte = p[4];
    at = FRAME_BASE_SIZE;
    fd = (len_byte & LEN_FD_FLAG) != 0u;
    len = len_byte & LEN_MASK;
    if (fd) {
        if (reader->length - reader->offset < at + 1u) {
            return reader_fail(reader, RINS_CAN_ERR_TRUNCATED);
        }
        /* BRS, ESI and FDF (newer kernels mark every FD frame with it) are
         * all fine; only BRS is kept, unknown bits are ignored. */
        fd_flags = p[at++];
    }
    if (!rins_can_length_valid(fd, len)) {
        return reader_fail(reader, RINS_CAN_ERR_BAD_LENGTH);
    }
    /* CAN FD has no remote frames: the two marks contradict each other, so
     * the frame is broken rather than merely one we do not use. */
    if (fd && (raw_id & CAN_ID_RTR_FLAG) != 0u) {
        return reader_fail(reader, RINS_CAN_ERR_BAD_FLAGS);
    }
    extended = (raw_id & CAN_ID_EFF_FLAG) != 0u;
    foreign = (raw_id & (CAN_ID_RTR_FLAG | CAN_ID_ERR_FLAG)) != 0u;
    /* The id bits without the three flags; a base id with bits above 11
     * set is a broken frame, not one to truncate into some other id. */
    if (!foreign && !rins_can_id_valid(extended, raw_id & RINS_CAN_EFF_MAX_ID)) {
        return reader_fail(reader, RINS_CAN_ERR_BAD_ID);
    }
    /* A remote frame's len is the requested DLC: it carries no data. */
    payload = (raw_id & CAN_ID_RTR_FLAG) ? 0u : (size_t)len;
    if (reader->length - reader->offset - at < payload) {
        return reader_fail(reader, RINS_CAN_ERR_TRUNCATED);
    }
    reader->offset += at + payload;
    reader->remaining--;
    if (foreign) {
        return RINS_CANNELLONI_SKIPPED;
    }
    frame->id = raw_id & RINS_CAN_EFF_MAX_ID;
    frame->extended = (uint8_t)extended;
    frame->fd = (uint8_t)fd;
    frame->brs = (uint8_t)((fd_flags & FD_FLAG_BRS) != 0u);
    frame->len = (uint8_t)len;
    memcpy(frame->data, &p[at], payload);
    return RINS_CANNELLONI_FRAME;
}

/* ------------------------------------------------------------------- texts */

typedef struct {
    int code;
    const char *text;
} can_status_text_t;

static const can_status_text_t can_status_texts[] = {
    {RINS_CAN_OK, "ok"},
    {RINS_CAN_ERR_NULL_ARGUMENT, "a required pointer was NULL"},
    {RINS_CAN_ERR_SPEC,
     "link spec not understood (socketcan:IFNAME, udp:ADDR:LOCALPORT:PEERPORT or udp-any:ADDR:LOCALPORT:PEERPORT)"},
    {RINS_CAN_ERR_NOT_LOOPBACK, "udp: needs a loopback address (127.0.0.0/8); use udp-any: for other addresses"},
    {RINS_CAN_ERR_NOT_OPEN, "the link is not open"},
    {RINS_CAN_ERR_WRONG_KIND, "operation only valid on a UDP link"},
    {RINS_CAN_ERR_NO_PEER, "UDP link has no peer port set"},
    {RINS_CAN_ERR_NO_SOCKETCAN, "this kernel has no SocketCAN (PF_CAN / CAN_RAW not supported)"},
    {RINS_CAN_ERR_NO_CAN_FD, "this kernel refuses CAN FD frames on raw CAN sockets"},
    {RINS_CAN_ERR_NO_INTERFACE, "no such network interface"},
    {RINS_CAN_ERR_SOCKET, "socket set-up failed"},
    {RINS_CAN_ERR_BIND, "bind failed (address or port in use or not local)"},
    {RINS_CAN_ERR_TX, "send failed (I/O error)"},
    {RINS_CAN_ERR_TX_BUSY, "transmit queue full: nothing lost, send again later"},
    {RINS_CAN_ERR_RX, "receive failed (I/O error)"},
    {RINS_CAN_ERR_BAD_ID, "CAN identifier out of range for its format"},
    {RINS_CAN_ERR_BAD_LENGTH, "CAN payload length invalid (classic <= 8; FD 0..8, 12, 16, 20, 24, 32, 48, 64)"},
    {RINS_CAN_ERR_BAD_FLAGS, "CAN flags contradict each other (BRS on a classic frame, RTR on a CAN FD frame)"},
    {RINS_CAN_ERR_CAPACITY, "output buffer too small (or more than 65535 frames)"},
    {RINS_CAN_ERR_SHORT, "cannelloni datagram shorter than its header"},
    {RINS_CAN_ERR_VERSION, "cannelloni version is not 2"},
    {RINS_CAN_ERR_OP_CODE, "cannelloni op code is not DATA"},
    {RINS_CAN_ERR_TRUNCATED, "cannelloni frame runs past the end of the datagram"},
};

const char *rins_can_strerror(int code)
{
    size_t i;
    for (i = 0; i < sizeof can_status_texts / sizeof can_status_texts[0]; ++i) {
        if (can_status_texts[i].code == code) {
            return can_status_texts[i].text;
        }
    }
    return "unknown CAN status code";
}
