#!/usr/bin/env python3
"""slcan_vectors.py OUT — golden SLCAN lines made by python-can's own `slcan`
interface (CANable 2.0 dialect), the second implementation the firmware's
codec (firmware/src/app/rins_slcan.h) is tested against by
tests/c/test_slcan.c.  Nothing here is the firmware's output.

python-can's Bus runs on pyserial's loop:// port: what its send() writes is
read back as the encoded line, and a line written into the loop is what its
recv() decodes.  Frames: every classic length 0..8 and every FD length
(0..8, 12, 16, 20, 24, 32, 48, 64), 11- and 29-bit identifiers (extremes
included), with and without bit rate switch, random payloads (fixed seed),
and the project's own DBC messages.

    E ext fd brs id len data line     python-can's encoding of a frame
    D line ext fd brs id len data     python-can's decoding of a line
(id in hex, data in hex or '-', line without its '\\r').
"""

from __future__ import annotations

import random
import sys
from pathlib import Path

import can

FD_LENGTHS = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64]


def frames(rng: random.Random):
    for extended in (False, True):
        top = 0x1FFFFFFF if extended else 0x7FF
        for length in range(9):
            for arbitration_id in (0, top, rng.randrange(top + 1)):
                yield can.Message(arbitration_id=arbitration_id, is_extended_id=extended, is_fd=False,
                                  data=bytes(rng.randrange(256) for _ in range(length)))
        for length in FD_LENGTHS:
            for brs in (False, True):
                for arbitration_id in (0, top, rng.randrange(top + 1)):
                    yield can.Message(arbitration_id=arbitration_id, is_extended_id=extended, is_fd=True,
                                      bitrate_switch=brs, data=bytes(rng.randrange(256) for _ in range(length)))
    # the project's messages, as the HIL run sends and receives them
    from rins.link import dbc

    codec = dbc.codec()
    for name in codec.names():
        yield can.Message(arbitration_id=codec.frame_id(name), is_extended_id=False, is_fd=True, bitrate_switch=True,
                          data=bytes(rng.randrange(256) for _ in range(codec.length(name))))


def fields(msg: can.Message) -> str:
    data = bytes(msg.data).hex().upper() or "-"
    flags = f"{int(msg.is_extended_id)} {int(msg.is_fd)} {int(msg.bitrate_switch)}"
    return f"{flags} {msg.arbitration_id:X} {len(msg.data)} {data}"


def main() -> int:
    if len(sys.argv) != 2:
        print("usage: slcan_vectors.py OUT", file=sys.stderr)
        return 2
    rng = random.Random(20240613)
    bus = can.Bus(interface="slcan", channel="loop://", sleep_after_open=0, ignore_config=True)
    port = bus.serialPortOrig
    port.reset_input_buffer()  # the "O\r" the Bus sent when it opened
    port.timeout = 1.0
    out = ["# made by tools/slcan_vectors.py with python-can " + can.__version__ + " (slcan interface)"]
    lines = []
    for msg in frames(rng):
        bus.send(msg)
        line = port.read_until(b"\r").decode()
        assert line.endswith("\r"), line
        out.append(f"E {fields(msg)} {line[:-1]}")
        lines.append(line[:-1])
    # python-can's decoder on its own lines and on their lower-case twins
    for line in lines + [line[0] + line[1:].lower() for line in lines]:
        port.write((line + "\r").encode())
        msg = bus.recv(1.0)
        assert msg is not None, line
        out.append(f"D {line} {fields(msg)}")
    bus.shutdown()
    Path(sys.argv[1]).write_text("\n".join(out) + "\n")
    print(f"slcan_vectors: {len(out) - 1} vectors ({len(lines)} frames) -> {sys.argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
