/*
 * startup.c — reset and exceptions of the image: the vector table, the
 * reset handler (FPU on, .data copied, .bss zeroed, stack painted, then
 * main), and the fault handlers, which report over the console UART
 * (board_panic) and stop.
 */
#include <stdint.h>
#include <stdio.h>

#include "board.h"
#include "cm7.h"
#include "mps2_an500.h"

int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void HardFault_Handler(void);
void MemManage_Handler(void);
void BusFault_Handler(void);
void UsageFault_Handler(void);
void fault_report(const uint32_t *frame, uint32_t kind);

/* Linker script symbols (mps2_an500.ld), declared as functions or words so
 * that their addresses fit the vector table and the loops below without a
 * conversion ISO C forbids. */
extern void _stack_top(void);
extern uint32_t _data_load[], _data_start[], _data_end[], _bss_start[], _bss_end[], _stack_bottom[];

#define STACK_PAINT 0xDEADBEEFu

typedef void (*vector_t)(void);

__attribute__((section(".isr_vector"), used)) static const vector_t vector_table[16 + MPS2_IRQ_COUNT] = {
    _stack_top,
    Reset_Handler,
    Default_Handler, /* NMI */
    HardFault_Handler,
    MemManage_Handler,
    BusFault_Handler,
    UsageFault_Handler,
    0,
    0,
    0,
    0,
    Default_Handler, /* SVCall */
    Default_Handler, /* debug monitor */
    0,
    Default_Handler, /* PendSV */
    SysTick_Handler,
    /* external interrupts */
    [16 + MPS2_IRQ_UART0_RX] = Uart0Rx_Handler,
    [16 + MPS2_IRQ_UART0_TX] = Uart0Tx_Handler,
    [16 + MPS2_IRQ_UART1_RX] = Uart1Rx_Handler,
    [16 + MPS2_IRQ_UART1_TX] = Uart1Tx_Handler,
    [16 + MPS2_IRQ_UART2_RX] = Default_Handler,
    [16 + MPS2_IRQ_UART2_TX] = Default_Handler,
    [16 + 6] = Default_Handler,
    [16 + 7] = Default_Handler,
    [16 + 8] = Default_Handler,
    [16 + 9] = Default_Handler,
    [16 + 10] = Default_Handler,
    [16 + 11] = Default_Handler,
    [16 + MPS2_IRQ_UART_OVERRUN] = UartOverrun_Handler,
    [16 + 13] = Default_Handler,
    [16 + 14] = Default_Handler,
    [16 + 15] = Default_Handler,
    [16 + 16] = Default_Handler,
    [16 + 17] = Default_Handler,
    [16 + 18] = Default_Handler,
    [16 + 19] = Default_Handler,
    [16 + 20] = Default_Handler,
    [16 + 21] = Default_Handler,
    [16 + 22] = Default_Handler,
    [16 + 23] = Default_Handler,
    [16 + 24] = Default_Handler,
    [16 + 25] = Default_Handler,
    [16 + 26] = Default_Handler,
    [16 + 27] = Default_Handler,
    [16 + 28] = Default_Handler,
    [16 + 29] = Default_Handler,
    [16 + 30] = Default_Handler,
    [16 + 31] = Default_Handler,
};

void Reset_Handler(void)
{
    uint32_t *src = _data_load;
    uint32_t *dst = _data_start;
    volatile uint32_t *stack = _stack_bottom;
    uint32_t here;
    /* The FPU first (CP10 and CP11, full access): the C below may already
     * use it (memcpy can be vectorised into VLDM/VSTM); lazy stacking of
     * the FP context on exceptions stays on (its reset value). */
    CM7_SCB_CPACR |= 0xFu << 20;
    cm7_barrier();
    while (dst < _data_end) {
        *dst++ = *src++;
    }
    for (dst = _bss_start; dst < _bss_end; ++dst) {
        *dst = 0u;
    }
    /* Paint the stack below the current frame (board_stack_used reads it). */
    here = (uint32_t)(uintptr_t)&here;
    while ((uint32_t)(uintptr_t)stack + 64u < here) {
        *stack++ = STACK_PAINT;
    }
    /* Faults reported as what they are, integer division by zero trapped. */
    CM7_SCB_SHCSR |= CM7_SHCSR_FAULTS_ENABLE;
    CM7_SCB_CCR |= CM7_CCR_DIV_0_TRP;
    (void)main();
    board_panic("main returned");
}

uint32_t board_stack_used(void)
{
    const uint32_t *p = _stack_bottom;
    while (p < (const uint32_t *)(uintptr_t)_stack_top && *p == STACK_PAINT) {
        ++p;
    }
    return (uint32_t)((uintptr_t)_stack_top - (uintptr_t)p);
}

void Default_Handler(void)
{
    char text[48];
    uint32_t ipsr;
    __asm__ __volatile__("mrs %0, ipsr" : "=r"(ipsr));
    (void)snprintf(text, sizeof text, "unexpected exception %lu", (unsigned long)(ipsr & 0x1FFu));
    board_panic(text);
}

/* The four fault handlers hand the stacked frame (on the main stack: no
 * RTOS here) and their kind to fault_report. */
#define FAULT_ENTRY(name, kind)                        \
    __attribute__((naked)) void name(void)             \
    {                                                  \
        __asm__ __volatile__("tst lr, #4\n\t"          \
                             "ite eq\n\t"              \
                             "mrseq r0, msp\n\t"       \
                             "mrsne r0, psp\n\t"       \
                             "movs r1, #" #kind "\n\t" \
                             "b fault_report\n\t");    \
    }

FAULT_ENTRY(HardFault_Handler, 3)
FAULT_ENTRY(MemManage_Handler, 4)
FAULT_ENTRY(BusFault_Handler, 5)
FAULT_ENTRY(UsageFault_Handler, 6)

void fault_report(const uint32_t *frame, uint32_t kind)
{
    static const char *const names[] = {"HardFault", "MemManage", "BusFault", "UsageFault"};
    char text[200];
    (void)snprintf(text, sizeof text,
                   "%s pc=0x%08lx lr=0x%08lx psr=0x%08lx sp=0x%08lx cfsr=0x%08lx hfsr=0x%08lx mmfar=0x%08lx "
                   "bfar=0x%08lx r0=0x%08lx",
                   names[(kind - 3u) & 3u], (unsigned long)frame[6], (unsigned long)frame[5],
                   (unsigned long)frame[7], (unsigned long)(uintptr_t)frame, (unsigned long)CM7_SCB_CFSR,
                   (unsigned long)CM7_SCB_HFSR, (unsigned long)CM7_SCB_MMFAR, (unsigned long)CM7_SCB_BFAR,
                   (unsigned long)frame[0]);
    board_panic(text);
}
