/*
 * board_bench.h — the navigation core's cost on the target, measured by the
 * firmware image itself: if PSRAM holds a sample block at boot (the host
 * puts it there: QEMU -device loader,file=BLOCK,addr=0x60000000), the image
 * steps the core over it with rins_sil_run, interrupts masked, times it on
 * the CPU clock, prints one line on the console and stops:
 *
 *   bench: steps=N ticks=T solution=HEX,HEX,...
 *
 * T is in BOARD_TICK_HZ ticks (x BOARD_INSTRUCTIONS_PER_TICK = instructions
 * under -icount shift=0); the solution is the last one rins_sil_run gave,
 * every double of rins_solution_t in order as 16 hex digits of its bits, so
 * the host can check it against the SIL library bit for bit.  The same
 * loop and samples as the x86 figure core_instructions_per_step
 * (tools/core_instructions.c), so the two compare.
 *
 * The block (little endian): "RINSBNCH", uint32 version (1), uint32 n,
 * uint32 output_every, uint32 0, then n x 3 gyro counts, n x 3 accelerometer
 * counts, n encoder angles (doubles); the solutions are written after them.
 */
#ifndef BOARD_BENCH_H
#define BOARD_BENCH_H

#include "board.h"
#include "rins/rins_nav.h"

/** 1 if PSRAM holds a sample block. */
int board_bench_present(void);

/** Runs the block with `config` and reports on the console (see above). */
void board_bench_run(board_t *board, const rins_nav_config_t *config);

#endif /* BOARD_BENCH_H */
