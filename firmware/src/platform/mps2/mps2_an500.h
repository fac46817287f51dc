/*
 * mps2_an500.h — the board: ARM MPS2 with the AN500 FPGA image (Cortex-M7
 * r1p0 with a double-precision FPU, FPv5-D16), as QEMU models it
 * (`qemu-system-arm -M mps2-an500`).  Addresses, interrupt numbers and
 * register layouts, nothing else; the drivers are board_uart.h and
 * board_clock.h.
 *
 * Memory (QEMU's mps2-an500, `info mtree`):
 *   0x00000000  4 MiB  ZBT SSRAM1: the image (vector table at 0, VTOR reset
 *                      value); the linker script (mps2_an500.ld) treats it
 *                      as flash and keeps its last 64 KiB as the
 *                      configuration sector, written apart from the image
 *                      (QEMU: -device loader,file=CONF,addr=0x3F0000)
 *   0x20000000  4 MiB  ZBT SSRAM2/3: data, bss, stack
 *   0x60000000 16 MiB  PSRAM: the benchmark's sample block (board_bench.h)
 *
 * Peripherals used (CMSDK APB, PCLK = SYSCLK = 25 MHz):
 *   UART0 0x40004000  IRQ 0 RX, 1 TX   SLCAN (CAN over the serial line)
 *   UART1 0x40005000  IRQ 2 RX, 3 TX   MAVLink 2
 *   UART2 0x40006000  IRQ 4 RX, 5 TX   console: banner, run report, panics
 *   UART0..2 overrun  IRQ 12 (ORed)
 *   dual timer 0x40002000: timer 1 free-running, the board's tick counter
 *   SysTick on the CPU clock (25 MHz in QEMU): the millisecond interrupt
 */
#ifndef MPS2_AN500_H
#define MPS2_AN500_H

#include <stdint.h>

#define MPS2_SYSCLK_HZ 25000000u

/* -------------------------------------------------------------- memory */

#define MPS2_CONFIG_SECTOR_ADDR 0x003F0000u
#define MPS2_CONFIG_SECTOR_SIZE 0x00010000u
#define MPS2_PSRAM_ADDR 0x60000000u
#define MPS2_PSRAM_SIZE 0x01000000u

/* ------------------------------------------------- CMSDK APB UART (DDI0479) */

typedef struct {
    volatile uint32_t data;      /* 0x00 RX on read, TX on write */
    volatile uint32_t state;     /* 0x04 bit 0 TX full, 1 RX full, 2 TX overrun, 3 RX overrun (W1C) */
    volatile uint32_t ctrl;      /* 0x08 bit 0 TX en, 1 RX en, 2 TX int, 3 RX int, 4 TX ovr int, 5 RX ovr int */
    volatile uint32_t intstatus; /* 0x0C bit 0 TX, 1 RX, 2 TX overrun, 3 RX overrun; write 1 to clear */
    volatile uint32_t bauddiv;   /* 0x10 PCLK / baud, at least 16 */
} mps2_uart_regs_t;

#define MPS2_UART_STATE_TXFULL 0x01u
#define MPS2_UART_STATE_RXFULL 0x02u
#define MPS2_UART_STATE_TXOVR 0x04u
#define MPS2_UART_STATE_RXOVR 0x08u
#define MPS2_UART_CTRL_TXEN 0x01u
#define MPS2_UART_CTRL_RXEN 0x02u
#define MPS2_UART_CTRL_TXINT 0x04u
#define MPS2_UART_CTRL_RXINT 0x08u
#define MPS2_UART_CTRL_RXOVRINT 0x20u
#define MPS2_UART_INT_TX 0x01u
#define MPS2_UART_INT_RX 0x02u
#define MPS2_UART_INT_TXOVR 0x04u
#define MPS2_UART_INT_RXOVR 0x08u

#define MPS2_UART0_BASE 0x40004000u
#define MPS2_UART1_BASE 0x40005000u
#define MPS2_UART2_BASE 0x40006000u

#define MPS2_IRQ_UART0_RX 0u
#define MPS2_IRQ_UART0_TX 1u
#define MPS2_IRQ_UART1_RX 2u
#define MPS2_IRQ_UART1_TX 3u
#define MPS2_IRQ_UART2_RX 4u
#define MPS2_IRQ_UART2_TX 5u
#define MPS2_IRQ_UART_OVERRUN 12u
#define MPS2_IRQ_COUNT 32u

/* ------------------------------------------- CMSDK APB dual timer (DDI0479) */

#define MPS2_DUALTIMER_BASE 0x40002000u
#define MPS2_TIMER1_LOAD (*(volatile uint32_t *)(MPS2_DUALTIMER_BASE + 0x00u))
#define MPS2_TIMER1_VALUE (*(volatile uint32_t *)(MPS2_DUALTIMER_BASE + 0x04u))
#define MPS2_TIMER1_CONTROL (*(volatile uint32_t *)(MPS2_DUALTIMER_BASE + 0x08u))
#define MPS2_TIMER_CONTROL_ENABLE 0x80u
#define MPS2_TIMER_CONTROL_32BIT 0x02u

/* ------------------------------------------------ Cortex-M7 system space */

#define CM7_SYST_CSR (*(volatile uint32_t *)0xE000E010u) /* bit 0 enable, 1 tick int, 2 CPU clock, 16 COUNTFLAG */
#define CM7_SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define CM7_SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define CM7_NVIC_ISER0 (*(volatile uint32_t *)0xE000E100u)
#define CM7_NVIC_IPR ((volatile uint8_t *)0xE000E400u)
#define CM7_SCB_ICSR (*(volatile uint32_t *)0xE000ED04u) /* bit 26 PENDSTSET */
#define CM7_SCB_VTOR (*(volatile uint32_t *)0xE000ED08u)
#define CM7_SCB_AIRCR (*(volatile uint32_t *)0xE000ED0Cu)
#define CM7_SCB_CCR (*(volatile uint32_t *)0xE000ED14u)   /* bit 4 DIV_0_TRP */
#define CM7_SCB_SHPR3 (*(volatile uint32_t *)0xE000ED20u) /* SysTick priority in bits 31:24 */
#define CM7_SCB_SHCSR (*(volatile uint32_t *)0xE000ED24u) /* bits 16..18 enable MemManage, BusFault, UsageFault */
#define CM7_SCB_CFSR (*(volatile uint32_t *)0xE000ED28u)
#define CM7_SCB_HFSR (*(volatile uint32_t *)0xE000ED2Cu)
#define CM7_SCB_MMFAR (*(volatile uint32_t *)0xE000ED34u)
#define CM7_SCB_BFAR (*(volatile uint32_t *)0xE000ED38u)
#define CM7_SCB_CPACR (*(volatile uint32_t *)0xE000ED88u) /* CP10, CP11 in bits 20..23 */
#define CM7_FPU_FPCCR (*(volatile uint32_t *)0xE000EF34u)

#define CM7_ICSR_PENDSTSET (1u << 26)
#define CM7_CCR_DIV_0_TRP (1u << 4)
#define CM7_SHCSR_FAULTS_ENABLE (7u << 16)
#define CM7_AIRCR_SYSRESETREQ (0x05FA0004u)

#endif /* MPS2_AN500_H */
