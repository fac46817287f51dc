"""CAN over a serial line, SLCAN in the CANable 2.0 dialect, through
python-can's `slcan` interface: opening the Bus on a pyserial URL (QEMU's
UARTs are TCP sockets: socket://127.0.0.1:PORT), and the line lengths the
lock-step window of a board is sized with.

The firmware's side is firmware/src/app/fw_slcan.h (commands, replies) and
rins_slcan.h (the frame lines); its receive buffer is BOARD_UART0_RX_BYTES
in firmware/src/platform/mps2/board.h, read here rather than repeated.
"""

from __future__ import annotations

import re
from pathlib import Path

import can
from can.interfaces.slcan import slcanBus

from . import dbc

REPO = Path(__file__).resolve().parents[2]
BOARD_HEADER = REPO / "firmware" / "src" / "platform" / "mps2" / "board.h"

# Nominal 500 kbit/s, data 2 Mbit/s: a CANable 2.0's S6 and Y2 (the rates
# mean nothing on a UART in QEMU, but the adapter is configured as a real
# one would be).
NOMINAL_BITRATE = 500_000
DATA_BITRATE = 2_000_000


def line_bytes(length: int, extended: bool = False) -> int:
    """Bytes of the SLCAN line of an FD frame with `length` payload bytes:
    kind, 3 or 8 id digits, the DLC digit, two digits a byte, '\\r'."""
    return 1 + (8 if extended else 3) + 1 + 2 * length + 1


def sample_line_bytes() -> int:
    """One lock-step sample on the wire: TT_ENCODER and IMU_SAMPLE lines."""
    codec = dbc.codec()
    return sum(line_bytes(codec.length(name)) for name in ("TT_ENCODER", "IMU_SAMPLE"))


def board_rx_bytes(header: Path = BOARD_HEADER) -> int:
    """The board's UART0 receive ring (BOARD_UART0_RX_BYTES in board.h)."""
    m = re.search(r"#define\s+BOARD_UART0_RX_BYTES\s+(\d+)u?", header.read_text())
    if m is None:
        raise RuntimeError(f"{header}: BOARD_UART0_RX_BYTES not found")
    return int(m.group(1))


def max_window(rx_bytes: int | None = None, reserve_lines: int = 16) -> int:
    """The largest lock-step window whose unacknowledged samples always fit
    the board's receive ring, with room for `reserve_lines` extra IMU lines
    (injected duplicates, unknown frames, HOST_CONTROL)."""
    rx = board_rx_bytes() if rx_bytes is None else rx_bytes
    reserve = reserve_lines * line_bytes(64)
    return max(1, (rx - reserve) // sample_line_bytes())


class SerialLineBus(slcanBus):
    """python-can's slcan Bus whose send() writes each line whole, without a
    write timeout.  With one, pyserial's socket:// port raises
    SerialTimeoutException after a send() that did go through when the
    timer ran out meanwhile (a descheduled process on a loaded machine), and
    a caller that retries on the error (hil.bus.Sender does, for SocketCAN's
    full queues) sends the frame twice: a duplicate sample, counted by the
    firmware.  A serial line is a byte stream: a write completes or the link
    is broken, so there is nothing to retry."""

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        super().send(msg, timeout=None)


def open_slcan_bus(url: str) -> can.BusABC:
    """python-can's slcan Bus (SerialLineBus) on a pyserial URL, configured
    as for a CANable 2.0 (C, S6, Y2, O), without python-can's 2 s wait after
    opening a port (a socket has no bootloader to wait for)."""
    timing = can.BitTimingFd.from_sample_point(f_clock=80_000_000, nom_bitrate=NOMINAL_BITRATE, nom_sample_point=80.0,
                                               data_bitrate=DATA_BITRATE, data_sample_point=80.0)
    return SerialLineBus(channel=url, fd=True, timing=timing, sleep_after_open=0)


__all__ = ["SerialLineBus", "line_bytes", "sample_line_bytes", "board_rx_bytes", "max_window", "open_slcan_bus"]
