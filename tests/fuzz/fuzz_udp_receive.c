/*
 * fuzz_udp_receive.c — the UDP link's receive path without a socket:
 * datagrams (with the kernel's truncation flag and whether they came from
 * the peer) into can_udp_take_datagram(), frames out of
 * can_udp_next_buffered(), as rins_can_receive() strings them together.
 *
 * Input: records of [u16 length][u8 flags: bit 0 truncated, bit 1 foreign]
 * [length bytes].  Contracts: every datagram is counted exactly once, in
 * rx_datagrams, rx_malformed or (from another sender) rx_foreign; a
 * malformed or foreign one delivers nothing; a good one delivers at most
 * its header's count, all valid frames, and nothing malformed is found
 * while delivering (the whole-datagram check comes first); rx_frames counts
 * what was delivered; sequence gaps only among datagrams with frames.
 */
#include "fuzz_support.h"

#include "can_link_backend.h"
#include "rins_can.h"

static rins_can_link_t link_storage;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader_t r = fuzz_reader(data, size);
    rins_can_link_t *link = &link_storage;
    uint64_t fed = 0u;
    uint64_t delivered = 0u;
    uint64_t good = 0u;
    memset(link, 0, sizeof *link);
    link->kind = RINS_CAN_KIND_UDP;
    link->fd = -1;
    link->peer_addr = 0x7F000001u;
    link->peer_port = 20000u;
    link->tx_length = RINS_CANNELLONI_HEADER_SIZE;
    while (fuzz_more(&r)) {
        const size_t length = fuzz_u16(&r) % (RINS_CAN_UDP_RX_BUFFER + 1u);
        const uint8_t flags = fuzz_u8(&r);
        const rins_can_stats_t before = link->stats;
        uint16_t announced;
        uint64_t frames = 0u;
        rins_can_frame_t frame;
        int rc;
        fuzz_bytes(&r, link->rx_buffer, length);
        announced = (length >= 5u) ? (uint16_t)((link->rx_buffer[3] << 8) | link->rx_buffer[4]) : 0u;
        rc = can_udp_take_datagram(link, length, (flags & 1u) != 0u, (flags & 2u) == 0u);
        FUZZ_CONTRACT(rc == RX_LOADED || rc == RX_DROPPED);
        /* counted once, in one place */
        FUZZ_CONTRACT(1u == (link->stats.rx_datagrams - before.rx_datagrams) +
                                (link->stats.rx_malformed - before.rx_malformed) +
                                (link->stats.rx_foreign - before.rx_foreign));
        FUZZ_CONTRACT((link->stats.rx_foreign - before.rx_foreign == 1u) == ((flags & 2u) != 0u));
        if (rc == RX_LOADED) {
            FUZZ_CONTRACT(announced > 0u && link->stats.rx_datagrams == before.rx_datagrams + 1u);
        } else {
            FUZZ_CONTRACT(link->rx_reader.remaining == 0u);
        }
        {
            const uint64_t malformed = link->stats.rx_malformed;
            while (can_udp_next_buffered(link, &frame) == 1) {
                FUZZ_CONTRACT(rins_can_frame_check(&frame) == RINS_CAN_OK);
                ++frames;
            }
            /* the whole-datagram check let nothing bad through */
            FUZZ_CONTRACT(link->stats.rx_malformed == malformed);
        }
        delivered += frames;
        FUZZ_CONTRACT(frames <= announced);
        FUZZ_CONTRACT(link->rx_reader.remaining == 0u);
        if (rc == RX_LOADED) {
            ++good;
        }
        ++fed;
    }
    FUZZ_CONTRACT(link->stats.rx_datagrams + link->stats.rx_malformed <= fed);
    FUZZ_CONTRACT(link->stats.rx_frames == delivered);
    FUZZ_CONTRACT(link->stats.rx_seq_gaps <= good);
    return 0;
}
