/*
 * fuzz_cannelloni.c — the cannelloni v2 decoder (platform/linux/can_frame_codec.c)
 * on arbitrary datagrams.
 *
 * Contracts: the reader never reads past the datagram and returns at most
 * the header's count of frames; every frame it returns is a valid frame
 * (rins_can_frame_check) that the encoder writes back in the bytes it was
 * read from (flag bits the format ignores aside) and decodes again to the
 * same frame; after an error it only says DONE.
 */
#include "fuzz_support.h"

#include "rins_can.h"

static void same_frame(const rins_can_frame_t *a, const rins_can_frame_t *b)
{
    FUZZ_CONTRACT(a->id == b->id && a->extended == b->extended && a->fd == b->fd && a->brs == b->brs &&
                  a->len == b->len && memcmp(a->data, b->data, a->len) == 0);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    rins_cannelloni_reader_t reader;
    rins_can_frame_t frames[64];
    size_t n_frames = 0u;
    uint16_t announced;
    int rc = rins_cannelloni_reader_init(&reader, data, size);
    if (rc != RINS_CAN_OK) {
        FUZZ_CONTRACT(rc == RINS_CAN_ERR_SHORT || rc == RINS_CAN_ERR_VERSION || rc == RINS_CAN_ERR_OP_CODE);
        return 0;
    }
    announced = reader.remaining;
    for (;;) {
        rins_can_frame_t frame;
        const size_t before = reader.offset;
        memset(&frame, 0, sizeof frame);
        rc = rins_cannelloni_reader_next(&reader, &frame);
        FUZZ_CONTRACT(reader.offset <= size);
        if (rc == RINS_CANNELLONI_FRAME) {
            uint8_t encoded[80];
            const int n = rins_cannelloni_encode_frame(&frame, encoded, sizeof encoded);
            FUZZ_CONTRACT(rins_can_frame_check(&frame) == RINS_CAN_OK);
            FUZZ_CONTRACT(n > 0 && (size_t)n == reader.offset - before);
            /* the bytes read, with the ignored FD flag bits cleared */
            FUZZ_CONTRACT(memcmp(encoded, data + before, 5u) == 0);
            FUZZ_CONTRACT(memcmp(encoded + n - frame.len, data + before + (size_t)n - frame.len, frame.len) == 0);
            if (n_frames < sizeof frames / sizeof frames[0]) {
                frames[n_frames++] = frame;
            }
            continue;
        }
        if (rc == RINS_CANNELLONI_SKIPPED) {
            continue;
        }
        break;
    }
    FUZZ_CONTRACT(n_frames <= announced);
    if (rc < 0) {
        rins_can_frame_t scratch;
        FUZZ_CONTRACT(rc == RINS_CAN_ERR_TRUNCATED || rc == RINS_CAN_ERR_BAD_LENGTH || rc == RINS_CAN_ERR_BAD_FLAGS ||
                      rc == RINS_CAN_ERR_BAD_ID);
        FUZZ_CONTRACT(rins_cannelloni_reader_next(&reader, &scratch) == RINS_CANNELLONI_DONE);
    } else {
        FUZZ_CONTRACT(rc == RINS_CANNELLONI_DONE);
    }
    /* what was decoded encodes into a datagram that decodes to the same frames */
    if (n_frames > 0u) {
        uint8_t datagram[RINS_CANNELLONI_MAX_DATAGRAM * 4u];
        const int n = rins_cannelloni_encode(7u, frames, n_frames, datagram, sizeof datagram);
        size_t i;
        FUZZ_CONTRACT(n > 0);
        FUZZ_CONTRACT(rins_cannelloni_reader_init(&reader, datagram, (size_t)n) == RINS_CAN_OK);
        for (i = 0; i < n_frames; ++i) {
            rins_can_frame_t again;
            memset(&again, 0, sizeof again);
            FUZZ_CONTRACT(rins_cannelloni_reader_next(&reader, &again) == RINS_CANNELLONI_FRAME);
            same_frame(&again, &frames[i]);
        }
        FUZZ_CONTRACT(rins_cannelloni_reader_next(&reader, &frames[0]) == RINS_CANNELLONI_DONE);
    }
    return 0;
}
