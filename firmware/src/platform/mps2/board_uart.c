/*
 * board_uart.c — the CMSDK APB UART driver (see board_uart.h).
 */
#include "board_uart.h"

#include <string.h>

#include "cm7.h"

static int power_of_two(uint32_t n)
{
    return n != 0u && (n & (n - 1u)) == 0u;
}

int board_uart_init(board_uart_t *uart, uint32_t base, uint32_t baud, uint8_t *rx, uint32_t rx_size, uint8_t *tx,
                    uint32_t tx_size, unsigned irq_rx, unsigned irq_tx)
{
    const uint32_t divisor = (baud == 0u) ? 0u : MPS2_SYSCLK_HZ / baud;
    uint32_t ctrl = MPS2_UART_CTRL_TXEN | MPS2_UART_CTRL_RXEN;
    if ((rx != NULL && !power_of_two(rx_size)) || (tx != NULL && !power_of_two(tx_size)) || divisor < 16u ||
        divisor > 0xFFFFFu) {
        return -1;
    }
    uart->regs = (mps2_uart_regs_t *)base;
    uart->rx = rx;
    uart->rx_mask = (rx != NULL) ? rx_size - 1u : 0u;
    uart->rx_head = uart->rx_tail = 0u;
    uart->tx = tx;
    uart->tx_mask = (tx != NULL) ? tx_size - 1u : 0u;
    uart->tx_head = uart->tx_tail = 0u;
    uart->delimiter = -1;
    uart->event_word = NULL;
    uart->event_bit = 0u;
    uart->rx_bytes = uart->rx_dropped = uart->rx_hw_overruns = 0u;
    uart->rx_high_water = 0u;
    uart->tx_bytes = uart->tx_refused = uart->tx_waits = 0u;
    uart->regs->ctrl = 0u;
    uart->regs->bauddiv = divisor;
    uart->regs->state = MPS2_UART_STATE_TXOVR | MPS2_UART_STATE_RXOVR;
    uart->regs->intstatus = MPS2_UART_INT_TX | MPS2_UART_INT_RX | MPS2_UART_INT_TXOVR | MPS2_UART_INT_RXOVR;
    if (rx != NULL) {
        ctrl |= MPS2_UART_CTRL_RXINT | MPS2_UART_CTRL_RXOVRINT;
        CM7_NVIC_ISER0 = 1u << irq_rx;
    }
    if (tx != NULL) {
        ctrl |= MPS2_UART_CTRL_TXINT;
        CM7_NVIC_ISER0 = 1u << irq_tx;
    }
    uart->regs->ctrl = ctrl;
    return 0;
}

void board_uart_set_event(board_uart_t *uart, volatile uint32_t *event_word, uint32_t bit, int delimiter)
{
    uart->delimiter = delimiter;
    uart->event_bit = bit;
    uart->event_word = event_word;
}

uint32_t board_uart_rx_pending(const board_uart_t *uart)
{
    return uart->rx_head - uart->rx_tail;
}

size_t board_uart_read(board_uart_t *uart, uint8_t *bytes, size_t max)
{
    const uint32_t head = uart->rx_head;
    const uint32_t tail = uart->rx_tail;
    const uint32_t waiting = head - tail;
    const size_t n = (waiting < max) ? waiting : max;
    const size_t at = tail & uart->rx_mask;
    const size_t first = (n < uart->rx_mask + 1u - at) ? n : uart->rx_mask + 1u - at;
    if (waiting > uart->rx_high_water) {
        uart->rx_high_water = waiting;
    }
    /* at most two pieces: up to the end of the ring, then from its start */
    memcpy(bytes, uart->rx + at, first);
    memcpy(bytes + first, uart->rx, n - first);
    uart->rx_tail = tail + (uint32_t)n;
    return n;
}

/* Moves queued bytes into the data register while it has room (interrupts
 * masked by the caller: the main loop and the TX ISR both pump). */
static void pump(board_uart_t *uart)
{
    uint32_t tail = uart->tx_tail;
    while (tail != uart->tx_head && (uart->regs->state & MPS2_UART_STATE_TXFULL) == 0u) {
        uart->regs->data = uart->tx[tail & uart->tx_mask];
        ++tail;
    }
    uart->tx_tail = tail;
}

static uint32_t tx_room(const board_uart_t *uart)
{
    return (uart->tx_mask + 1u) - (uart->tx_head - uart->tx_tail);
}

static void enqueue(board_uart_t *uart, const uint8_t *bytes, size_t length)
{
    uint32_t head = uart->tx_head;
    uint32_t primask;
    size_t i;
    for (i = 0u; i < length; ++i) {
        uart->tx[head & uart->tx_mask] = bytes[i];
        ++head;
    }
    uart->tx_head = head;
    uart->tx_bytes += (uint32_t)length;
    primask = cm7_irq_save();
    pump(uart);
    cm7_irq_restore(primask);
}

void board_uart_write(board_uart_t *uart, const uint8_t *bytes, size_t length)
{
    while (length > 0u) {
        uint32_t room = tx_room(uart);
        size_t chunk;
        if (room == 0u) {
            /* The TX interrupt frees room; a pending one wakes the WFI. */
            ++uart->tx_waits;
            cm7_wfi();
            continue;
        }
        chunk = (length < room) ? length : (size_t)room;
        enqueue(uart, bytes, chunk);
        bytes += chunk;
        length -= chunk;
    }
}

int board_uart_try_write(board_uart_t *uart, const uint8_t *bytes, size_t length)
{
    if (length > tx_room(uart)) {
        ++uart->tx_refused;
        return -1;
    }
    enqueue(uart, bytes, length);
    return 0;
}

int board_uart_tx_idle(const board_uart_t *uart)
{
    return uart->tx_head == uart->tx_tail && (uart->regs->state & MPS2_UART_STATE_TXFULL) == 0u;
}

void board_uart_write_polled(mps2_uart_regs_t *regs, const uint8_t *bytes, size_t length)
{
    size_t i;
    for (i = 0u; i < length; ++i) {
        while ((regs->state & MPS2_UART_STATE_TXFULL) != 0u) {
        }
        regs->data = bytes[i];
    }
}

void board_uart_rx_isr(board_uart_t *uart)
{
    mps2_uart_regs_t *const regs = uart->regs;
    uint32_t head = uart->rx_head;
    int event = 0;
    /* Clear first, then drain: a byte arriving after the last look raises
     * the interrupt again instead of being left behind. */
    regs->intstatus = MPS2_UART_INT_RX;
    while ((regs->state & MPS2_UART_STATE_RXFULL) != 0u) {
        const uint8_t byte = (uint8_t)regs->data;
        ++uart->rx_bytes;
        if (head - uart->rx_tail <= uart->rx_mask) {
            uart->rx[head & uart->rx_mask] = byte;
            ++head;
            event |= (uart->delimiter < 0 || (int)byte == uart->delimiter);
        } else {
            ++uart->rx_dropped;
            event = 1;
        }
    }
    uart->rx_head = head;
    if (uart->event_word != NULL && (event || head - uart->rx_tail > (uart->rx_mask >> 1))) {
        *uart->event_word |= uart->event_bit;
    }
}

void board_uart_tx_isr(board_uart_t *uart)
{
    uart->regs->intstatus = MPS2_UART_INT_TX;
    pump(uart);
}

void board_uart_overrun_isr(board_uart_t *uart)
{
    if ((uart->regs->state & MPS2_UART_STATE_RXOVR) != 0u) {
        ++uart->rx_hw_overruns;
    }
    uart->regs->intstatus = MPS2_UART_INT_RXOVR | MPS2_UART_INT_TXOVR;
}
