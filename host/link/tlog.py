"""MAVLink telemetry logs (.tlog), the format MAVProxy writes and
mavlogdump.py / MAVExplorer read: each message as an 8-byte big-endian
timestamp (microseconds since the Unix epoch) followed by the message's
bytes exactly as they were on the wire (signature included)."""

from __future__ import annotations

import struct
from collections.abc import Iterable
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

_STAMP = struct.Struct(">Q")


def messages_of(datagrams: Iterable[tuple[float, bytes]]) -> list[tuple[float, bytes]]:
    """(unix time s, one message's bytes) for every valid message in the
    datagrams (time, bytes); a datagram's messages share its time."""
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    out = []
    for t, data in datagrams:
        for msg in parser.parse_buffer(data) or []:
            if msg.get_type() != "BAD_DATA":
                out.append((t, bytes(msg.get_msgbuf())))
    return out


def write_tlog(path: Path, messages: Iterable[tuple[float, bytes]]) -> int:
    """Writes the messages (unix time s, bytes), in time order, as a tlog; returns how many."""
    ordered = sorted(messages, key=lambda m: m[0])
    with open(path, "wb") as f:
        for t, raw in ordered:
            f.write(_STAMP.pack(int(t * 1e6)))
            f.write(raw)
    return len(ordered)


class TlogWriter:
    """A tlog written as the datagrams come (a telemetry sink of the HIL
    run: write(), then close()), one parser for the whole stream, so a
    message split over two reads of a serial line is kept too; add() appends
    messages (time, bytes) of the other direction at the end."""

    def __init__(self, path: Path):
        self.path = path
        self._file = open(path, "wb")
        self._parser = mavlink2.MAVLink(None)
        self._parser.robust_parsing = True
        self.count = 0

    def write(self, timestamp_s: float, datagram: bytes) -> None:
        stamp = _STAMP.pack(int(timestamp_s * 1e6))
        for msg in self._parser.parse_buffer(datagram) or []:
            if msg.get_type() != "BAD_DATA":
                self._file.write(stamp + bytes(msg.get_msgbuf()))
                self.count += 1

    def add(self, datagrams: Iterable[tuple[float, bytes]]) -> None:
        for t, raw in messages_of(datagrams):
            self._file.write(_STAMP.pack(int(t * 1e6)) + raw)
            self.count += 1

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()
