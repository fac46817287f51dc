"""cannelloni's wire format (version 2): frames and datagrams as bytes, without sockets.

Usable on its own (tests, log converters, the CAN proxy, fuzzing); bad input
raises :class:`CannelloniFormatError`.  Everything big-endian::

    datagram = header, frame * count
    header   = version:u8 (=2), op_code:u8 (=0 DATA), seq_no:u8, count:u16
    frame    = can_id:u32, len:u8, [flags:u8 if len & 0x80], data[len & 0x7F]

``can_id`` carries the Linux flags (CAN_EFF_FLAG 0x80000000, CAN_RTR_FLAG
0x40000000, CAN_ERR_FLAG 0x20000000).  Bit 0x80 of ``len`` marks a CAN FD
frame -- the flag, not the length, decides: an 8-byte FD frame still has it.
FD frames carry one flags byte (BRS 0x01, ESI 0x02; recent kernels also set
FDF 0x04, which is accepted and ignored).  RTR frames carry a DLC but no data
bytes.  ``seq_no`` counts datagrams (mod 256).  A datagram is at most 1472
bytes (1500 MTU - 20 IP - 8 UDP).  Receivers ignore count=0 datagrams and
trailing bytes after the last frame; a wrong version or op code rejects the
datagram, a truncated or corrupt frame rejects the rest of it (the frames
before it are still valid -- cannelloni delivers them too).
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence

import can

VERSION = 2
OP_DATA = 0
OP_ACK = 1  # defined by cannelloni, never sent over UDP
OP_NACK = 2  # defined by cannelloni, never sent over UDP

HEADER_SIZE = 5
MAX_DATAGRAM = 1472  # 1500 (Ethernet MTU) - 20 (IPv4) - 8 (UDP)

CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
CAN_EFF_MASK = 0x1FFFFFFF
CAN_SFF_MASK = 0x000007FF

LEN_FD_FLAG = 0x80
LEN_MASK = 0x7F
CANFD_BRS = 0x01
CANFD_ESI = 0x02
CANFD_FDF = 0x04  # set by Linux >= 5.14 on FD frames; carries no information here

CLASSIC_MAX_LEN = 8
FD_LENGTHS = frozenset((0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64))

# Precompiled Struct objects: the layout is stated once, and pack/unpack skip
# struct's format-cache lookup (0.064 vs 0.071 us per pack on CPython 3.11 --
# small; the cost of a frame is dominated by can.Message construction).
_HEADER = struct.Struct(">BBBH")
_FRAME_HEAD = struct.Struct(">IB")  # can_id, len
_FD_FRAME_HEAD = struct.Struct(">IBB")  # can_id, len | 0x80, flags


class CannelloniFormatError(ValueError):
    """A datagram (or a message to encode) does not fit cannelloni's format.

    Attributes, so that callers can react without parsing the text:

    ``kind``
        short machine-readable reason: ``truncated_header``, ``version``,
        ``op_code``, ``truncated_frame``, ``bad_length``, ``fd_rtr``,
        ``bad_id``, ``empty``, ``too_large``, ``bad_seq``.
    ``frame_index``
        0-based index of the offending frame, or None.
    ``seq``
        the datagram's sequence number if the header was valid, else None.
    ``partial``
        frames decoded before the error (cannelloni delivers those too).
    """

    def __init__(
        self,
        reason: str,
        *,
        kind: str,
        frame_index: int | None = None,
        seq: int | None = None,
        partial: list[can.Message] | None = None,
    ) -> None:
        super().__init__(reason)
        self.reason = reason
        self.kind = kind
        self.frame_index = frame_index
        self.seq = seq
        self.partial: list[can.Message] = partial if partial is not None else []


# --------------------------------------------------------------------------
# codec: encoding
# --------------------------------------------------------------------------


def _compose_can_id(msg: can.Message) -> int:
    """Linux can_id of a message: identifier plus EFF/RTR/ERR flags.

    Identifiers out of range are an error rather than silently masked: a
    truncated identifier would reach the far end as a different message.
    Error frames carry the error class in the 29 identifier bits whatever
    ``is_extended_id`` says, as in SocketCAN.
    """
    arb = msg.arbitration_id
    limit = CAN_EFF_MASK if (msg.is_extended_id or msg.is_error_frame) else CAN_SFF_MASK
    if not 0 <= arb <= limit:
        width = "29" if limit == CAN_EFF_MASK else "11"
        raise CannelloniFormatError(f"arbitration id 0x{arb:X} does not fit {width} bits", kind="bad_id")
    can_id = arb
    if msg.is_extended_id:
        can_id |= CAN_EFF_FLAG
    if msg.is_remote_frame:
        can_id |= CAN_RTR_FLAG
    if msg.is_error_frame:
        can_id |= CAN_ERR_FLAG
    return can_id


def _encode_fd_frame(msg: can.Message, can_id: int) -> bytes:
    """FD frame: head with len|0x80 and the flags byte, then the payload."""
    if msg.is_remote_frame:
        raise CannelloniFormatError("CAN FD has no remote frames", kind="fd_rtr")
    data = msg.data
    size = len(data)
    if size not in FD_LENGTHS:
        raise CannelloniFormatError(
            f"CAN FD payload of {size} bytes is not a valid FD length ({sorted(FD_LENGTHS)})",
            kind="bad_length",
        )
    flags = (CANFD_BRS if msg.bitrate_switch else 0) | (CANFD_ESI if msg.error_state_indicator else 0)
    # bytes + bytearray -> bytes, one copy
    return _FD_FRAME_HEAD.pack(can_id, size | LEN_FD_FLAG, flags) + data


def _encode_classic_frame(msg: can.Message, can_id: int) -> bytes:
    """Classic frame; an RTR frame sends its DLC and no data bytes."""
    if msg.is_remote_frame:
        dlc = msg.dlc
        if not 0 <= dlc <= CLASSIC_MAX_LEN:
            raise CannelloniFormatError(f"remote frame DLC {dlc} > {CLASSIC_MAX_LEN}", kind="bad_length")
        return _FRAME_HEAD.pack(can_id, dlc)
    data = msg.data
    size = len(data)
    if size > CLASSIC_MAX_LEN:
        raise CannelloniFormatError(f"classic CAN payload of {size} bytes > {CLASSIC_MAX_LEN}", kind="bad_length")
    return _FRAME_HEAD.pack(can_id, size) + data


def encode_frame(msg: can.Message) -> bytes:
    """One frame in wire format (no datagram header).

    The payload length is ``len(msg.data)``, not ``msg.dlc``: python-can does
    not force the two to agree, and the bytes are what the far end gets.
    """
    can_id = _compose_can_id(msg)
    if msg.is_fd:
        return _encode_fd_frame(msg, can_id)
    return _encode_classic_frame(msg, can_id)


def _check_seq(seq: int) -> None:
    """Sequence numbers are one byte; reject rather than wrap a caller's bug."""
    if not 0 <= seq <= 0xFF:
        raise CannelloniFormatError(f"sequence number {seq} not in 0..255", kind="bad_seq")


def _assemble(seq: int, frames: Sequence[bytes]) -> bytes:
    """Header + frames, refusing what cannelloni would never send."""
    if not frames:
        raise CannelloniFormatError("refusing to encode an empty datagram", kind="empty")
    body = frames[0] if len(frames) == 1 else b"".join(frames)
    if HEADER_SIZE + len(body) > MAX_DATAGRAM:
        raise CannelloniFormatError(
            f"datagram of {HEADER_SIZE + len(body)} bytes exceeds {MAX_DATAGRAM}; use pack_frames() to split",
            kind="too_large",
        )
    return _HEADER.pack(VERSION, OP_DATA, seq, len(frames)) + body


def encode_datagram(seq: int, messages: Sequence[can.Message]) -> bytes:
    """One DATA datagram with sequence number ``seq`` (0..255) holding ``messages``.

    Raises CannelloniFormatError if a message cannot be encoded, if there are
    no messages (cannelloni never sends count=0) or if the result would exceed
    MAX_DATAGRAM bytes.
    """
    _check_seq(seq)
    return _assemble(seq, [encode_frame(m) for m in messages])


def pack_frames(messages: Iterable[can.Message], first_seq: int) -> list[bytes]:
    """Split ``messages`` into as few datagrams of <= MAX_DATAGRAM bytes as possible.

    Order is kept, so filling each datagram greedily before starting the next
    is optimal.  Sequence numbers start at ``first_seq`` and wrap 255 -> 0;
    the caller's next sequence number is ``(first_seq + len(result)) % 256``.
    """
    _check_seq(first_seq)
    budget = MAX_DATAGRAM - HEADER_SIZE
    datagrams: list[bytes] = []
    pending: list[bytes] = []
    used = 0
    for msg in messages:
        frame = encode_frame(msg)
        if pending and used + len(frame) > budget:
            datagrams.append(_assemble((first_seq + len(datagrams)) & 0xFF, pending))
            pending, used = [], 0
        pending.append(frame)
        used += len(frame)
    if pending:
        datagrams.append(_assemble((first_seq + len(datagrams)) & 0xFF, pending))
    return datagrams


# --------------------------------------------------------------------------
# codec: decoding
# --------------------------------------------------------------------------


def _truncated(index: int, count: int, what: str, need: int, size: int) -> CannelloniFormatError:
    return CannelloniFormatError(
        f"truncated frame {index} (0-based) of {count}: {what} needs {need} bytes, datagram has {size}",
        kind="truncated_frame",
        frame_index=index,
    )


def _check_length(index: int, length: int, is_fd: bool) -> None:
    """Classic: 0..8; FD: the 16 lengths a DLC can encode."""
    if is_fd:
        if length not in FD_LENGTHS:
            raise CannelloniFormatError(
                f"frame {index}: bad length {length} for a CAN FD frame (allowed {sorted(FD_LENGTHS)})",
                kind="bad_length",
                frame_index=index,
            )
    elif length > CLASSIC_MAX_LEN:
        raise CannelloniFormatError(
            f"frame {index}: bad length {length} for a classic CAN frame (max 8)",
            kind="bad_length",
            frame_index=index,
        )


def _decode_frame(
    data: bytes | bytearray | memoryview,
    offset: int,
    index: int,
    count: int,
    timestamp: float,
    channel: str | None,
) -> tuple[can.Message, int]:
    """Decode the frame at ``offset``; return it and the offset after it."""
    size = len(data)
    if offset + _FRAME_HEAD.size > size:
        raise _truncated(index, count, "can_id+len", offset + _FRAME_HEAD.size, size)
    can_id, raw_len = _FRAME_HEAD.unpack_from(data, offset)
    offset += _FRAME_HEAD.size
    is_fd = bool(raw_len & LEN_FD_FLAG)
    length = raw_len & LEN_MASK
    flags = 0
    if is_fd:
        if offset >= size:
            raise _truncated(index, count, "FD flags byte", offset + 1, size)
        flags = data[offset]
        offset += 1
    _check_length(index, length, is_fd)
    is_remote = bool(can_id & CAN_RTR_FLAG)
    payload = None
    if is_remote:
        if is_fd:
            raise CannelloniFormatError(f"frame {index}: RTR flag on a CAN FD frame", kind="fd_rtr", frame_index=index)
    else:
        end = offset + length
        if end > size:
            raise _truncated(index, count, f"{length} data bytes", end, size)
        payload = data[offset:end]
        offset = end
    is_extended = bool(can_id & CAN_EFF_FLAG)
    is_error = bool(can_id & CAN_ERR_FLAG)
    mask = CAN_EFF_MASK if (is_extended or is_error) else CAN_SFF_MASK
    msg = can.Message(
        timestamp=timestamp,
        arbitration_id=can_id & mask,
        is_extended_id=is_extended,
        is_remote_frame=is_remote,
        is_error_frame=is_error,
        channel=channel,
        dlc=length,
        data=payload,
        is_fd=is_fd,
        is_rx=True,
        bitrate_switch=bool(flags & CANFD_BRS),
        error_state_indicator=bool(flags & CANFD_ESI),
    )
    return msg, offset


def _decode_header(data: bytes | bytearray | memoryview) -> tuple[int, int]:
    """Validate the 5-byte header; return (seq, count)."""
    if len(data) < HEADER_SIZE:
        raise CannelloniFormatError(f"truncated header: {len(data)} bytes, need {HEADER_SIZE}", kind="truncated_header")
    version, op_code, seq, count = _HEADER.unpack_from(data)
    if version != VERSION:
        raise CannelloniFormatError(f"wrong version {version} (expected {VERSION})", kind="version")
    if op_code != OP_DATA:
        raise CannelloniFormatError(f"wrong op code {op_code} (expected {OP_DATA} = DATA)", kind="op_code")
    return seq, count


def decode_datagram(
    data: bytes | bytearray | memoryview,
    *,
    timestamp: float = 0.0,
    channel: str | None = None,
) -> tuple[int, list[can.Message]]:
    """Decode one datagram into (seq, messages).

    A count=0 datagram decodes to (seq, []).  Bytes after the last frame are
    ignored, as cannelloni does.  On error raises CannelloniFormatError whose
    ``partial`` holds the frames before the bad one and ``seq`` the sequence
    number (if the header was valid).  ``timestamp`` and ``channel`` are put
    on every message (the transport knows them, the bytes do not).
    """
    seq, count = _decode_header(data)
    messages: list[can.Message] = []
    offset = HEADER_SIZE
    try:
        for index in range(count):
            msg, offset = _decode_frame(data, offset, index, count, timestamp, channel)
            messages.append(msg)
    except CannelloniFormatError as exc:
        exc.seq = seq
        exc.partial = messages
        raise
    return seq, messages
