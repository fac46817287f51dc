"""HIL targets other than the Linux process: the firmware on an emulated board.

    mcu   QEMU mps2-an500 (Cortex-M7) running build/mcu/rins-fw-m7.elf: SLCAN on
          UART0, MAVLink on UART1, the console on UART2 (docs/mcu.md)
"""
