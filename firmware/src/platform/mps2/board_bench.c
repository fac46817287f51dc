/*
 * board_bench.c — the core's cost on the target, from a sample block in PSRAM (see board_bench.h).
 */
#include "board_bench.h"

#include <stdio.h>
#include <string.h>

#include "rins/rins_sil.h"

#define BENCH_MAGIC "RINSBNCH"
#define BENCH_VERSION 1u

typedef struct {
    char magic[8];
    uint32_t version;
    uint32_t n;
    uint32_t output_every;
    uint32_t reserved;
} bench_header_t;

static const bench_header_t *header(void)
{
    return (const bench_header_t *)MPS2_PSRAM_ADDR;
}

int board_bench_present(void)
{
    return memcmp(header()->magic, BENCH_MAGIC, 8u) == 0;
}

void board_bench_run(board_t *board, const rins_nav_config_t *config)
{
    const bench_header_t *h = header();
    /* the samples follow the header; the solutions follow the samples */
    const double *gyro = (const double *)(MPS2_PSRAM_ADDR + sizeof *h);
    const double *accel = gyro + 3u * (size_t)h->n;
    const double *encoder = accel + 3u * (size_t)h->n;
    rins_solution_t *outputs = (rins_solution_t *)(uintptr_t)(encoder + h->n);
    const size_t max_out = (h->output_every == 0u) ? 0u : h->n / h->output_every + 1u;
    const size_t needed = sizeof *h + 7u * sizeof(double) * (size_t)h->n + max_out * sizeof(rins_solution_t);
    rins_nav_t nav;
    rins_sil_tally_t tally;
    uint64_t t0;
    uint64_t ticks;
    int rc;
    char line[64 + 26 * 17];
    const double *d;
    size_t i;
    size_t n;
    if (h->version != BENCH_VERSION || h->output_every == 0u || needed > MPS2_PSRAM_SIZE) {
        board_console(board, "bench: FAIL: bad sample block (version, output_every or size)");
        return;
    }
    rc = rins_nav_init(&nav, config);
    if (rc != RINS_OK) {
        board_console(board, "bench: FAIL: rins_nav_init rejected the configuration");
        return;
    }
    /* Interrupts stay on: the millisecond tick must count (nothing else
     * runs; the tick's own handler is a few instructions a millisecond). */
    t0 = board_ticks(board);
    rc = rins_sil_run(&nav, gyro, accel, encoder, h->n, h->output_every, outputs, max_out, &tally);
    ticks = board_ticks(board) - t0;
    if (rc != RINS_OK || tally.outputs == 0u) {
        board_console(board, "bench: FAIL: rins_sil_run");
        return;
    }
    n = (size_t)snprintf(line, sizeof line, "bench: steps=%llu ticks=%llu solution=",
                         (unsigned long long)tally.steps, (unsigned long long)ticks);
    /* every double of the last solution, in struct order (26 of them) */
    d = (const double *)(const void *)&outputs[tally.outputs - 1u];
    for (i = 0u; i < 26u && n + 18u < sizeof line; ++i) {
        uint64_t bits;
        memcpy(&bits, &d[i], sizeof bits);
        n += (size_t)snprintf(line + n, sizeof line - n, (i == 0u) ? "%016llx" : ",%016llx",
                              (unsigned long long)bits);
    }
    board_console(board, line);
}
