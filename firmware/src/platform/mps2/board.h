/*
 * board.h — the board's services for the firmware on mps2-an500: three
 * UARTs (SLCAN, MAVLink, console), a clock, an idle wait that measures CPU
 * load, and the panic report.
 *
 * The board is the image's one piece of mutable static state (interrupt
 * handlers take no arguments, so what they share with the main loop must
 * live at a fixed address); board_get() hands it out once, and everything
 * else takes it by pointer.  The application and the core keep to the
 * rule of no mutable globals (tools/mcu-report.sh checks their objects).
 *
 * The clock: the dual timer's timer 1 runs free at PCLK (25 MHz), extended
 * to 64 bits in software: board_ticks() counts BOARD_TICK_HZ ticks and
 * never goes back (SysTick's counter cannot serve: in QEMU its reload is
 * visible in the counter before its pending bit, so a reading can jump back
 * a millisecond); SysTick gives the millisecond interrupt that wakes the
 * main loop for its timeouts.  Under QEMU with `-icount shift=0` the
 * emulated CPU runs one instruction per nanosecond of virtual time, so a
 * tick is exactly BOARD_INSTRUCTIONS_PER_TICK (40) instructions: the
 * instruction counts of docs/mcu.md come from there.
 */
#ifndef BOARD_H
#define BOARD_H

#include <stddef.h>
#include <stdint.h>

#include "board_uart.h"
#include "mps2_an500.h"

#define BOARD_TICK_HZ MPS2_SYSCLK_HZ
/* Instructions per tick under `qemu-system-arm -icount shift=0` (1 ns each). */
#define BOARD_INSTRUCTIONS_PER_TICK (1000000000u / BOARD_TICK_HZ)

/* Ring sizes.  UART0's receive ring bounds the HIL lock-step window: the
 * host never has more than window x (bytes of one sample's SLCAN lines) in
 * flight, so it reads this constant and sizes the window below it
 * (host/link/targets/mcu.py); an overrun would still be counted, never
 * silent. */
#define BOARD_UART0_RX_BYTES 16384u
#define BOARD_UART0_TX_BYTES 4096u
#define BOARD_UART1_RX_BYTES 1024u
#define BOARD_UART1_TX_BYTES 4096u

#define BOARD_UART0_BAUD 1000000u
#define BOARD_UART1_BAUD 921600u
#define BOARD_UART2_BAUD 115200u

/* What wakes the main loop (board_t.events, board_idle's return). */
#define BOARD_EVENT_CAN_LINE 0x1u /* UART0: a whole line is in (or its ring is half full) */
#define BOARD_EVENT_MAVLINK 0x2u  /* UART1: bytes */
#define BOARD_EVENT_TIMER 0x4u    /* the millisecond counter reached wake_ms */

typedef struct {
    board_uart_t can;     /* UART0: SLCAN */
    board_uart_t mavlink; /* UART1: MAVLink 2 */
    mps2_uart_regs_t *console; /* UART2: polled */
    volatile uint32_t milliseconds;
    volatile uint32_t events;  /* BOARD_EVENT_*, set by the interrupt handlers */
    volatile uint32_t wake_ms; /* BOARD_EVENT_TIMER when milliseconds gets here */
    uint32_t clock_last;  /* the tick counter's low word at the last reading */
    uint32_t clock_high;  /* its high word */
    uint64_t idle_ticks; /* time spent waiting in board_idle() */
    uint32_t idle_waits;
    uint8_t can_rx[BOARD_UART0_RX_BYTES];
    uint8_t can_tx[BOARD_UART0_TX_BYTES];
    uint8_t mavlink_rx[BOARD_UART1_RX_BYTES];
    uint8_t mavlink_tx[BOARD_UART1_TX_BYTES];
} board_t;

/** The board's state (the one instance). */
board_t *board_get(void);

/** Clock, UARTs, interrupt priorities; returns 0 or -1 (a UART setting). */
int board_init(board_t *board);

/** Ticks (BOARD_TICK_HZ) since board_init, monotonic; callable with
 *  interrupts masked; must be called at least every 171 s (the 32-bit
 *  counter's period; the main loop's poll is 10 ms). */
uint64_t board_ticks(board_t *board);

/** Seconds since board_init. */
double board_seconds(board_t *board);

/**
 * Sleeps (WFI) until an event (BOARD_EVENT_*; the timer at wake_ms), checked
 * with interrupts masked after every wake-up so that none is missed, the
 * waking interrupt running in between; returns the events and clears them
 * (at once if there were some).  Only the time asleep is added to
 * idle_ticks: the interrupt handlers run while it waits count as work.
 */
uint32_t board_idle(board_t *board, uint32_t wake_ms);

/** Writes a NUL-terminated line to the console (polled). */
void board_console(const board_t *board, const char *text);

/** The stack's lowest address never written since reset (the stack is
 *  painted at reset, startup.c); returns the bytes of stack used. */
uint32_t board_stack_used(void);

/** Reports `what` on the console and stops (interrupts masked, WFI forever). */
void board_panic(const char *what);

/* The board's interrupt handlers (board.c), for the vector table (startup.c). */
void SysTick_Handler(void);
void Uart0Rx_Handler(void);
void Uart0Tx_Handler(void);
void Uart1Rx_Handler(void);
void Uart1Tx_Handler(void);
void UartOverrun_Handler(void);

#endif /* BOARD_H */
