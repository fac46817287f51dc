/*
 * cm7.h — the few Cortex-M7 instructions C cannot say (the CMSIS intrinsics
 * the board uses, written out: no vendored CMSIS).
 */
#ifndef CM7_H
#define CM7_H

#include <stdint.h>

/** Masks interrupts and returns the previous PRIMASK (for cm7_irq_restore). */
static inline uint32_t cm7_irq_save(void)
{
    uint32_t primask;
    __asm__ __volatile__("mrs %0, primask\n\tcpsid i" : "=r"(primask)::"memory");
    return primask;
}

static inline void cm7_irq_restore(uint32_t primask)
{
    __asm__ __volatile__("msr primask, %0" ::"r"(primask) : "memory");
}

static inline void cm7_irq_disable(void)
{
    __asm__ __volatile__("cpsid i" ::: "memory");
}

static inline void cm7_irq_enable(void)
{
    __asm__ __volatile__("cpsie i" ::: "memory");
}

/** Waits for an interrupt (wakes on a pending one even while masked). */
static inline void cm7_wfi(void)
{
    __asm__ __volatile__("dsb\n\twfi" ::: "memory");
}

static inline void cm7_barrier(void)
{
    __asm__ __volatile__("dsb\n\tisb" ::: "memory");
}

#endif /* CM7_H */
