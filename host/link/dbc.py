"""The CAN contract (firmware/can/rins.dbc) on the host: cantools plus a fast path.

The DBC is the single definition of every frame.  The firmware's pack/unpack
code is generated from it by cantools at build time; the host loads it with
cantools (:func:`database`) and, for the per-sample traffic, uses
:class:`FastCodec`, which derives one precompiled :class:`struct.Struct` per
message *from the cantools message definitions at runtime* -- no frame
layout is written down here.

The fast path only covers messages whose signals are all byte-aligned
little-endian integers of 8/16/32/64 bits or IEEE float/double, with no
multiplexing and no overlap (every message of rins.dbc).  Anything else
makes :class:`FastCodec` raise :class:`UnsupportedMessage` at construction,
so it can never silently disagree with the DBC.

Raw values are the integers on the wire (floats for float signals).
Physical values follow cantools exactly: decode is ``raw * scale + offset``
(the raw value itself for unscaled signals, as cantools with
``decode_choices=False``), encode uses the signal's cantools conversion
(``round`` -- half to even -- for integer signals).  The firmware works on
raw counts.

Typical use::

    codec = FastCodec(database())
    data = codec.pack_raw("IMU_SAMPLE", seq, status, *dtheta, *dv)
    msg = codec.message("IMU_SAMPLE", data)          # can.Message, FD + BRS
    values = codec.decode(msg.arbitration_id, msg.data)
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import can
import cantools
from cantools.database.can import Database, Message, Signal

__all__ = [
    "DBC_PATH",
    "FastCodec",
    "MalformedFrame",
    "UnknownFrame",
    "UnsupportedMessage",
    "choices",
    "codec",
    "database",
    "message",
]

#: The DBC, relative to the repository root (host/link/dbc.py -> ../../).
DBC_PATH = Path(__file__).resolve().parents[2] / "firmware" / "can" / "rins.dbc"


class MalformedFrame(ValueError):
    """A frame with a known id but the wrong data length."""


class UnknownFrame(KeyError):
    """A frame id (or message name) that the DBC does not define."""


class UnsupportedMessage(ValueError):
    """A DBC message whose layout the struct-based fast path cannot express."""


@functools.cache
def database() -> Database:
    """The rins CAN database (firmware/can/rins.dbc), loaded once."""
    db = cantools.database.load_file(str(DBC_PATH), database_format="dbc")
    if not isinstance(db, Database):  # pragma: no cover - a .dbc is always a CAN database
        raise TypeError(f"{DBC_PATH} is not a CAN database")
    return db


_INT_CODES = {(8, False): "B", (8, True): "b", (16, False): "H", (16, True): "h",
              (32, False): "I", (32, True): "i", (64, False): "Q", (64, True): "q"}
_FLOAT_CODES = {32: "f", 64: "d"}


def _signal_code(msg: Message, sig: Signal) -> str:
    where = f"message {msg.name} (0x{msg.frame_id:x}) signal {sig.name}"
    if sig.byte_order != "little_endian":
        raise UnsupportedMessage(f"{where}: byte order {sig.byte_order}, fast path needs little_endian")
    if sig.start % 8:
        raise UnsupportedMessage(f"{where}: start bit {sig.start} is not byte-aligned")
    if sig.multiplexer_ids is not None or sig.is_multiplexer:
        raise UnsupportedMessage(f"{where}: multiplexed signals are not supported")
    if sig.conversion.is_float:
        code = _FLOAT_CODES.get(sig.length)
        if code is None:
            raise UnsupportedMessage(f"{where}: float of {sig.length} bits (need 32 or 64)")
        return code
    code = _INT_CODES.get((sig.length, bool(sig.is_signed)))
    if code is None:
        raise UnsupportedMessage(f"{where}: integer of {sig.length} bits (need 8, 16, 32 or 64)")
    return code


class _Layout:
    """Everything the fast path needs about one message, derived from cantools."""

    __slots__ = ("name", "frame_id", "length", "is_fd", "is_extended", "names", "struct",
                 "to_wire", "from_wire", "scaled", "encoders", "choices", "cantools_message")

    def __init__(self, msg: Message) -> None:
        if msg.is_container:
            raise UnsupportedMessage(f"message {msg.name} (0x{msg.frame_id:x}): container messages are not supported")
        if msg.is_multiplexed():
            raise UnsupportedMessage(f"message {msg.name} (0x{msg.frame_id:x}): multiplexed messages are not supported")
        signals = list(msg.signals)
        self.cantools_message = msg
        self.name: str = msg.name
        self.frame_id: int = msg.frame_id
        self.length: int = msg.length
        self.is_fd: bool = bool(msg.is_fd)
        self.is_extended: bool = bool(msg.is_extended_frame)
        self.names: tuple[str, ...] = tuple(s.name for s in signals)

        # struct format in start-bit order, 'x' for gaps and the tail.
        order = sorted(range(len(signals)), key=lambda i: signals[i].start)
        fmt = ["<"]
        pos = 0  # byte position
        for i in order:
            sig = signals[i]
            code = _signal_code(msg, sig)
            first = sig.start // 8
            if first < pos:
                raise UnsupportedMessage(f"message {msg.name} (0x{msg.frame_id:x}) signal {sig.name}: "
                                         "overlaps the previous signal")
            if first > pos:
                fmt.append(f"{first - pos}x")
            fmt.append(code)
            pos = first + sig.length // 8
        if pos > msg.length:
            raise UnsupportedMessage(f"message {msg.name} (0x{msg.frame_id:x}): signals end at byte {pos}, "
                                     f"beyond length {msg.length}")
        if pos < msg.length:
            fmt.append(f"{msg.length - pos}x")
        self.struct = struct.Struct("".join(fmt))
        assert self.struct.size == msg.length

        # Permutations between signal order (cantools' msg.signals, the API
        # order) and struct order; None when they are the same.
        identity = order == list(range(len(signals)))
        self.to_wire: tuple[int, ...] | None = None if identity else tuple(order)
        self.from_wire: tuple[int, ...] | None = (
            None if identity else tuple(order.index(i) for i in range(len(signals))))

        # Physical <-> raw.  Decode: raw * scale + offset exactly as cantools'
        # conversions compute it (unscaled signals are returned as they are).
        # Encode: the cantools conversion's own numeric_scaled_to_raw.
        self.scaled: tuple[tuple[int, str, Any, Any], ...] = tuple(
            (i, s.name, s.conversion.scale, s.conversion.offset)
            for i, s in enumerate(signals)
            if not (s.conversion.scale == 1 and s.conversion.offset == 0))
        self.encoders = tuple(s.conversion.numeric_scaled_to_raw for s in signals)
        self.choices = tuple(s.conversion if s.conversion.choices else None for s in signals)


class FastCodec:
    """Struct-based encoder/decoder for every message of a cantools database.

    Messages are addressed by name or frame id.  Raw values go in and come
    out in signal order (:meth:`signal_names`).
    """

    def __init__(self, db: Database) -> None:
        self._layouts: dict[str | int, _Layout] = {}
        self._by_id: dict[int, _Layout] = {}
        for msg in db.messages:
            layout = _Layout(msg)
            if layout.frame_id in self._by_id or layout.name in self._layouts:
                raise UnsupportedMessage(f"duplicate message {msg.name} / 0x{msg.frame_id:x}")
            self._by_id[layout.frame_id] = layout
            self._layouts[layout.frame_id] = layout
            self._layouts[layout.name] = layout

    # ------------------------------------------------------------- lookup

    def _layout(self, name_or_id: str | int) -> _Layout:
        try:
            return self._layouts[name_or_id]
        except KeyError:
            what = f"0x{name_or_id:x}" if isinstance(name_or_id, int) else repr(name_or_id)
            raise UnknownFrame(f"no message {what} in the DBC") from None

    def _layout_for(self, frame_id: int, data: bytes | bytearray | memoryview) -> _Layout:
        layout = self._by_id.get(frame_id)
        if layout is None:
            raise UnknownFrame(f"no message with frame id 0x{frame_id:x} in the DBC")
        if len(data) != layout.length:
            raise MalformedFrame(
                f"{layout.name} (0x{frame_id:x}): {len(data)} data bytes, the DBC says {layout.length}")
        return layout

    def names(self) -> tuple[str, ...]:
        """All message names, in DBC order."""
        return tuple(layout.name for layout in self._by_id.values())

    def frame_id(self, name: str | int) -> int:
        return self._layout(name).frame_id

    def name(self, name_or_id: str | int) -> str:
        return self._layout(name_or_id).name

    def signal_names(self, name: str | int) -> tuple[str, ...]:
        return self._layout(name).names

    def length(self, name: str | int) -> int:
        return self._layout(name).length

    def is_fd(self, name: str | int) -> bool:
        return self._layout(name).is_fd

    def is_extended(self, name: str | int) -> bool:
        return self._layout(name).is_extended

    def struct_format(self, name: str | int) -> str:
        """The derived struct format (for inspection and tests)."""
        return self._layout(name).struct.format

    # ---------------------------------------------------------------- raw

    def pack_raw(self, name_or_id: str | int, *values: Any) -> bytes:
        """Raw values in signal order (ints; floats for float signals) -> data bytes."""
        layout = self._layouts.get(name_or_id)
        if layout is None:
            layout = self._layout(name_or_id)
        try:
            if layout.to_wire is None:
                return layout.struct.pack(*values)
            return layout.struct.pack(*[values[i] for i in layout.to_wire])
        except (struct.error, IndexError) as e:
            raise ValueError(
                f"{layout.name}: cannot pack raw values {values!r} for signals {layout.names}: {e}") from None

    def unpack_raw(self, frame_id: int, data: bytes | bytearray | memoryview) -> tuple[Any, ...]:
        """Data bytes -> raw values in signal order."""
        layout = self._by_id.get(frame_id)
        if layout is None or len(data) != layout.length:
            layout = self._layout_for(frame_id, data)  # raises
        values = layout.struct.unpack(data)
        if layout.from_wire is None:
            return values
        return tuple(values[i] for i in layout.from_wire)

    # ----------------------------------------------------------- physical

    def decode(self, frame_id: int, data: bytes | bytearray | memoryview) -> dict[str, Any]:
        """Data bytes -> physical values by signal name (as cantools, decode_choices=False)."""
        layout = self._by_id.get(frame_id)
        if layout is None or len(data) != layout.length:
            layout = self._layout_for(frame_id, data)  # raises
        values = layout.struct.unpack(data)
        if layout.from_wire is not None:
            values = tuple(values[i] for i in layout.from_wire)
        out = dict(zip(layout.names, values))
        for i, name, scale, offset in layout.scaled:
            out[name] = values[i] * scale + offset
        return out

    def encode(self, name: str | int, values: Mapping[str, Any]) -> bytes:
        """Physical values by signal name -> data bytes (rounding as cantools does).

        Every signal must be given, and no others.  Choice names (strings)
        are accepted for signals with a value table, as in cantools.
        """
        layout = self._layout(name)
        if len(values) != len(layout.names) or not all(n in values for n in layout.names):
            missing = [n for n in layout.names if n not in values]
            extra = [n for n in values if n not in layout.names]
            raise ValueError(f"{layout.name}: missing signals {missing}, unknown signals {extra}")
        raw: list[int | float] = []  # ints; floats for float signals
        for n, enc, conv in zip(layout.names, layout.encoders, layout.choices):
            v = values[n]
            if isinstance(v, str):
                if conv is None:
                    raise ValueError(f"{layout.name}.{n}: {v!r} given, but the signal has no value table")
                try:
                    raw.append(conv.choice_to_number(v))
                except KeyError:
                    raise ValueError(f"{layout.name}.{n}: no choice {v!r}") from None
            else:
                raw.append(enc(v))
        return self.pack_raw(layout.name, *raw)

    # ---------------------------------------------------------- python-can

    def message(self, name: str | int, data: bytes | bytearray) -> can.Message:
        """A python-can Message for ``data`` with the message's id and frame format (FD + BRS)."""
        layout = self._layouts.get(name)
        if layout is None:
            layout = self._layout(name)
        if len(data) != layout.length:
            raise MalformedFrame(f"{layout.name}: {len(data)} data bytes, the DBC says {layout.length}")
        return can.Message(arbitration_id=layout.frame_id, data=data, is_fd=layout.is_fd,
                           bitrate_switch=layout.is_fd, is_extended_id=layout.is_extended)


@functools.cache
def choices(message: str, signal: str) -> dict[str, int]:
    """A signal's value table (the DBC's VAL_ line) as {name: raw value}, e.g.
    choices("HOST_CONTROL", "command")["run_start"]: the one place the
    command and mode numbers are written is the DBC (the C side uses the
    *_CHOICE macros cantools generates from the same lines)."""
    sig = database().get_message_by_name(message).get_signal_by_name(signal)
    if not sig.choices:
        raise UnsupportedMessage(f"{message}.{signal} has no value table in {DBC_PATH.name}")
    return {str(name): int(value) for value, name in sig.choices.items()}


@functools.cache
def codec() -> FastCodec:
    """The FastCodec of :func:`database`, built once."""
    return FastCodec(database())


def message(name: str | int, data: bytes | bytearray) -> can.Message:
    """A python-can Message for a rins DBC message (see :meth:`FastCodec.message`)."""
    return codec().message(name, data)
