/*
 * mcu_main.c — the navigation core linked into a bare Cortex-M7 image, to
 * prove it cross-builds and to measure its flash and RAM.  The state lives in
 * one statically allocated struct, the INS the application holds (rins_ins_t:
 * start-up, alignment and navigation; the core has no state of its own); the
 * loop feeds it samples of a vehicle at rest through a short self-alignment
 * so that the linker keeps every function the real firmware uses.  Not a
 * board support package.
 */
#include <stdint.h>

#include "rins/rins_ins.h"

void Reset_Handler(void);
int main(void);

/* The linker script's top-of-stack symbol, declared as a function so that its
 * address fits the vector table's type without a pointer conversion that ISO
 * C forbids; it is never called. */
extern void _stack_top(void);

/* Minimal vector table: initial stack pointer and reset handler. */
__attribute__((section(".isr_vector"), used)) static void (*const vector_table[2])(void) = {
    _stack_top, Reset_Handler};

/* The application's INS state (static RAM, reported by make mcu). */
static rins_ins_t navigation;

void Reset_Handler(void)
{
    /* Enable the FPU (CP10, CP11 full access) before any double arithmetic. */
    volatile uint32_t *const cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= (0xFu << 20);
    (void)main();
    for (;;) {
    }
}

int main(void)
{
    rins_ins_config_t config;
    rins_imu_sample_t sample = {{0.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, 0.0};
    rins_solution_t solution;
    rins_ins_status_t status;
    uint32_t k;

    rins_ins_config_default(&config);
    config.startup = RINS_STARTUP_SELF_ALIGN;
    config.alignment.coarse_time_s = 10.0;
    config.alignment.fine_time_s = 10.0;
    config.alignment.fine_min_time_s = 0.0;
    if (rins_ins_init(&navigation, &config) != RINS_OK) {
        return 1;
    }
    for (k = 0u; k < 2100u; ++k) {
        sample.accel_counts[1] = 9.79e7; /* roughly g * 10 ms / 1e-9 m/s on the up axis */
        (void)rins_ins_step(&navigation, &sample);
    }
    rins_ins_get_solution(&navigation, &solution);
    rins_ins_get_status(&navigation, &status);
    return (solution.steps == 2100u && status.phase == (uint32_t)RINS_PHASE_NAV) ? 0 : 1;
}
