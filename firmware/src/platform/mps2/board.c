/*
 * board.c — the board's state, interrupt handlers, clock, idle wait and
 * console (see board.h).
 */
#include "board.h"

#include <string.h>

#include "cm7.h"

static board_t the_board;

board_t *board_get(void)
{
    return &the_board;
}

/* ---------------------------------------------------------- interrupts */

void SysTick_Handler(void)
{
    const uint32_t ms = the_board.milliseconds + 1u;
    the_board.milliseconds = ms;
    if ((int32_t)(ms - the_board.wake_ms) >= 0) {
        the_board.events |= BOARD_EVENT_TIMER;
    }
}

void Uart0Rx_Handler(void)
{
    board_uart_rx_isr(&the_board.can);
}

void Uart0Tx_Handler(void)
{
    board_uart_tx_isr(&the_board.can);
}

void Uart1Rx_Handler(void)
{
    board_uart_rx_isr(&the_board.mavlink);
}

void Uart1Tx_Handler(void)
{
    board_uart_tx_isr(&the_board.mavlink);
}

void UartOverrun_Handler(void)
{
    board_uart_overrun_isr(&the_board.can);
    board_uart_overrun_isr(&the_board.mavlink);
}

/* --------------------------------------------------------------- set-up */

#define TICKS_PER_MS (BOARD_TICK_HZ / 1000u)

/* The free-running counter, counting up (the timer counts down). */
static uint32_t counter_now(void)
{
    return ~MPS2_TIMER1_VALUE;
}

int board_init(board_t *board)
{
    mps2_uart_regs_t *console = (mps2_uart_regs_t *)MPS2_UART2_BASE;
    memset(board, 0, sizeof *board);
    /* Console: polled, no interrupts. */
    console->ctrl = 0u;
    console->bauddiv = MPS2_SYSCLK_HZ / BOARD_UART2_BAUD;
    console->ctrl = MPS2_UART_CTRL_TXEN;
    board->console = console;
    /* Priorities (lower is more urgent): UART receive above transmit above
     * the tick, so a byte is taken before the next one can arrive. */
    CM7_NVIC_IPR[MPS2_IRQ_UART0_RX] = 0x20u;
    CM7_NVIC_IPR[MPS2_IRQ_UART1_RX] = 0x20u;
    CM7_NVIC_IPR[MPS2_IRQ_UART_OVERRUN] = 0x20u;
    CM7_NVIC_IPR[MPS2_IRQ_UART0_TX] = 0x40u;
    CM7_NVIC_IPR[MPS2_IRQ_UART1_TX] = 0x40u;
    CM7_SCB_SHPR3 = (CM7_SCB_SHPR3 & 0x00FFFFFFu) | (0x60u << 24);
    CM7_NVIC_ISER0 = 1u << MPS2_IRQ_UART_OVERRUN;
    if (board_uart_init(&board->can, MPS2_UART0_BASE, BOARD_UART0_BAUD, board->can_rx, sizeof board->can_rx,
                        board->can_tx, sizeof board->can_tx, MPS2_IRQ_UART0_RX, MPS2_IRQ_UART0_TX) != 0 ||
        board_uart_init(&board->mavlink, MPS2_UART1_BASE, BOARD_UART1_BAUD, board->mavlink_rx,
                        sizeof board->mavlink_rx, board->mavlink_tx, sizeof board->mavlink_tx, MPS2_IRQ_UART1_RX,
                        MPS2_IRQ_UART1_TX) != 0) {
        return -1;
    }
    board_uart_set_event(&board->mavlink, &board->events, BOARD_EVENT_MAVLINK, -1);
    /* The tick counter: timer 1, free-running, 32 bits, PCLK undivided. */
    MPS2_TIMER1_CONTROL = 0u;
    MPS2_TIMER1_LOAD = 0xFFFFFFFFu;
    MPS2_TIMER1_CONTROL = MPS2_TIMER_CONTROL_ENABLE | MPS2_TIMER_CONTROL_32BIT;
    board->clock_last = counter_now();
    /* SysTick: CPU clock, interrupt every millisecond. */
    CM7_SYST_CSR = 0u;
    CM7_SYST_RVR = TICKS_PER_MS - 1u;
    CM7_SYST_CVR = 0u;
    CM7_SYST_CSR = 0x7u;
    cm7_irq_enable();
    return 0;
}

/* ----------------------------------------------------------------- clock */

uint64_t board_ticks(board_t *board)
{
    const uint32_t primask = cm7_irq_save();
    const uint32_t now = counter_now();
    uint64_t ticks;
    if (now < board->clock_last) {
        ++board->clock_high;
    }
    board->clock_last = now;
    ticks = ((uint64_t)board->clock_high << 32) | now;
    cm7_irq_restore(primask);
    return ticks;
}

double board_seconds(board_t *board)
{
    return (double)board_ticks(board) / (double)BOARD_TICK_HZ;
}

uint32_t board_idle(board_t *board, uint32_t wake_ms)
{
    uint32_t events;
    cm7_irq_disable();
    board->wake_ms = wake_ms;
    if ((int32_t)(board->milliseconds - wake_ms) >= 0) {
        board->events |= BOARD_EVENT_TIMER;
    }
    while (board->events == 0u) {
        const uint32_t t0 = counter_now();
        cm7_wfi();
        board->idle_ticks += counter_now() - t0; /* one sleep is far shorter than the counter's 171 s */
        ++board->idle_waits;
        cm7_irq_enable(); /* the waking interrupt runs here, counted as work */
        cm7_irq_disable();
    }
    events = board->events;
    board->events = 0u;
    cm7_irq_enable();
    return events;
}

/* --------------------------------------------------------------- console */

void board_console(const board_t *board, const char *text)
{
    board_uart_write_polled(board->console, (const uint8_t *)text, strlen(text));
    board_uart_write_polled(board->console, (const uint8_t *)"\r\n", 2u);
}

void board_panic(const char *what)
{
    mps2_uart_regs_t *console = (mps2_uart_regs_t *)MPS2_UART2_BASE;
    cm7_irq_disable();
    /* The console may not be set up yet (a fault before board_init). */
    console->bauddiv = MPS2_SYSCLK_HZ / BOARD_UART2_BAUD;
    console->ctrl = MPS2_UART_CTRL_TXEN;
    board_uart_write_polled(console, (const uint8_t *)"PANIC ", 6u);
    board_uart_write_polled(console, (const uint8_t *)what, strlen(what));
    board_uart_write_polled(console, (const uint8_t *)"\r\n", 2u);
    for (;;) {
        cm7_wfi();
    }
}
