/* mps2_an500.ld — memory map of the firmware image on QEMU's mps2-an500
 * (Cortex-M7, board in mps2_an500.h).  The 4 MiB code SRAM at 0 stands in
 * for flash (QEMU loads the ELF there; .data is copied out of it by the
 * reset handler), minus the last 64 KiB: the configuration sector, written
 * apart from the image.  RAM is the 4 MiB data SRAM at 0x20000000: .data,
 * .bss and the stack, which is painted at reset so that its high-water
 * mark can be reported.  No heap (docs/mcu.md). */
ENTRY(Reset_Handler)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 0x003F0000
    CONFIG (r)  : ORIGIN = 0x003F0000, LENGTH = 0x00010000
    RAM (rwx)   : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 32K;

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
    .text : { *(.text*) *(.rodata*) *(.glue_7) *(.glue_7t) *(.eh_frame) } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    _data_load = LOADADDR(.data);
    .data : ALIGN(8) { _data_start = .; *(.data*) . = ALIGN(8); _data_end = .; } > RAM AT > FLASH
    .bss (NOLOAD) : ALIGN(8) { _bss_start = .; *(.bss*) *(COMMON) . = ALIGN(8); _bss_end = .; } > RAM
    .stack (NOLOAD) : ALIGN(8) { _stack_bottom = .; . += STACK_SIZE; _stack_top = .; } > RAM
    /DISCARD/ : { *(.ARM.attributes) }
}
