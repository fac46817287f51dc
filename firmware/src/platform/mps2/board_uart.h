/*
 * board_uart.h — the CMSDK APB UART driver: interrupt-driven receive and
 * transmit through ring buffers, and a polled path for the console and
 * panics.
 *
 * The CMSDK UART holds one byte each way.  Receive: the RX interrupt moves
 * every byte into the ring at once (board_uart_rx_isr); when the ring is
 * full the byte is dropped and counted (rx_dropped), as a real UART would
 * overrun; the ring is sized so that the HIL lock-step window can never fill
 * it (BOARD_UART0_RX_BYTES in board.h, docs/mcu.md).  Transmit: bytes are
 * queued in the ring and pumped into the data register while it has room,
 * from the caller and from the TX interrupt; a queue with no room either
 * waits (board_uart_write: nothing may be lost) or refuses the whole block
 * (board_uart_try_write: the caller counts it).
 *
 * Ring indices run free (uint32_t, wrapping) over power-of-two sizes; the
 * receive ring is written by the ISR only at its head and read by the main
 * loop only at its tail, the transmit ring the other way round, so neither
 * side needs to mask interrupts except to start transmitting.  No heap, no
 * globals: the board (board.h) owns the structs and the buffers.
 */
#ifndef BOARD_UART_H
#define BOARD_UART_H

#include <stddef.h>
#include <stdint.h>

#include "mps2_an500.h"

typedef struct {
    mps2_uart_regs_t *regs;
    uint8_t *rx;
    uint32_t rx_mask;          /* ring size - 1 */
    volatile uint32_t rx_head; /* written by the RX ISR */
    volatile uint32_t rx_tail; /* written by the main loop */
    uint8_t *tx;
    uint32_t tx_mask;
    volatile uint32_t tx_head; /* written by the main loop */
    volatile uint32_t tx_tail; /* written by whoever pumps (interrupts masked) */
    int delimiter;             /* the byte that ends a line, or -1: every byte is an event */
    volatile uint32_t *event_word; /* where the RX ISR sets event_bit (a line is in), or NULL */
    uint32_t event_bit;
    /* counters (read them; the driver writes them) */
    volatile uint32_t rx_bytes;
    volatile uint32_t rx_dropped;     /**< bytes lost: receive ring full */
    volatile uint32_t rx_hw_overruns; /**< the UART's own RX overrun flag seen */
    uint32_t rx_high_water;           /**< most bytes waiting in the receive ring (seen when read) */
    uint32_t tx_bytes;
    uint32_t tx_refused;              /**< blocks refused by board_uart_try_write */
    uint32_t tx_waits;                /**< times board_uart_write waited for room */
} board_uart_t;

/**
 * Sets up the UART at `base` for `baud` (8N1) with receive and transmit
 * rings (sizes powers of two, or 0 for none: no interrupt that way) and
 * enables its interrupts `irq_rx`, `irq_tx` in the NVIC when the rings are
 * there.  Returns 0, or -1 if a size is not a power of two or the divisor
 * is out of range.
 */
int board_uart_init(board_uart_t *uart, uint32_t base, uint32_t baud, uint8_t *rx, uint32_t rx_size, uint8_t *tx,
                    uint32_t tx_size, unsigned irq_rx, unsigned irq_tx);

/** From now on the RX ISR sets `bit` in *event_word when `delimiter`
 *  arrives (-1: any byte) or the ring is half full, so the main loop can
 *  sleep until a whole line is in instead of waking for every byte. */
void board_uart_set_event(board_uart_t *uart, volatile uint32_t *event_word, uint32_t bit, int delimiter);

/** Copies up to `max` received bytes out of the ring; returns how many. */
size_t board_uart_read(board_uart_t *uart, uint8_t *bytes, size_t max);

/** Bytes waiting in the receive ring. */
uint32_t board_uart_rx_pending(const board_uart_t *uart);

/** Queues all of bytes[0 .. length), waiting for room if need be. */
void board_uart_write(board_uart_t *uart, const uint8_t *bytes, size_t length);

/** Queues bytes[0 .. length) if the ring has room for all of them and
 *  returns 0; else queues nothing, counts tx_refused and returns -1. */
int board_uart_try_write(board_uart_t *uart, const uint8_t *bytes, size_t length);

/** Writes bytes straight to the data register, polling (console, panic;
 *  works with interrupts masked and without a ring). */
void board_uart_write_polled(mps2_uart_regs_t *regs, const uint8_t *bytes, size_t length);

/** 1 when nothing is queued or in the data register. */
int board_uart_tx_idle(const board_uart_t *uart);

/** Interrupt handlers' bodies. */
void board_uart_rx_isr(board_uart_t *uart);
void board_uart_tx_isr(board_uart_t *uart);
void board_uart_overrun_isr(board_uart_t *uart);

#endif /* BOARD_UART_H */
