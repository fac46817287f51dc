"""CAN over UDP in cannelloni's wire format (version 2), as a python-can interface.

cannelloni (github.com/mguentner/cannelloni) tunnels SocketCAN frames over
UDP.  Speaking its format lets the host side of the SIL/HIL link talk to a
real cannelloni daemon (and through it to vcan0/can0 on a target) as well as
to our own C implementation, with nothing but a UDP socket on the host.

Wire format (everything big-endian)::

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

The module has two layers:

* a pure codec -- :func:`encode_datagram`, :func:`decode_datagram`,
  :func:`pack_frames` -- usable without sockets (tests, log converters,
  fuzzing), raising :class:`CannelloniFormatError` on bad input;
* :class:`CannelloniBus`, a :class:`can.BusABC` registered under the
  interface name ``cannelloni`` through the ``can.interface`` entry point in
  pyproject.toml, so ``can.Bus(interface="cannelloni", ...)``,
  ``python -m can.logger`` and ``python -m can.viewer`` work on it.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import ipaddress
import logging
import re
import selectors
import socket
import struct
import threading
import time
from collections.abc import Iterable, Sequence
from typing import Any

import can
from can import CanProtocol

LOG = logging.getLogger(__name__)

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

_RECV_BUFFER = 65535  # a UDP datagram can be this large even if we never send one
_SOCKET_RCVBUF = 1 << 20  # absorb bursts (e.g. a 500-frame batch) while the reader is busy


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


# --------------------------------------------------------------------------
# addresses
# --------------------------------------------------------------------------

Endpoint = tuple[str, int]

_COMPACT_CHANNEL = re.compile(r"^(\d+):(\d+)$")
_BRACKETED = re.compile(r"^\[([^\]]+)\]:(\d+)$")
_LOOPBACK_V4 = "127.0.0.1"


def _parse_port(text: str | int, what: str, allow_zero: bool) -> int:
    try:
        port = int(text)
    except ValueError:
        raise ValueError(f"{what}: port {text!r} is not a number") from None
    low = 0 if allow_zero else 1
    if not low <= port <= 65535:
        raise ValueError(f"{what}: port {port} not in {low}..65535")
    return port


def _parse_endpoint(text: str | int, default_host: str, what: str, allow_zero: bool) -> Endpoint:
    """Parse "host:port", "[v6]:port", "port" (on default_host) or an int port."""
    if isinstance(text, int):
        return default_host, _parse_port(text, what, allow_zero)
    text = str(text).strip()
    if text.isdigit():
        return default_host, _parse_port(text, what, allow_zero)
    bracketed = _BRACKETED.match(text)
    if bracketed:
        return bracketed.group(1), _parse_port(bracketed.group(2), what, allow_zero)
    host, sep, port = text.rpartition(":")
    if not sep or not host or ":" in host:
        raise ValueError(
            f"{what}: {text!r} is not 'host:port', '[ipv6]:port' or 'port' "
            "(write IPv6 addresses in brackets, e.g. [::1]:20000)"
        )
    return host, _parse_port(port, what, allow_zero)


def parse_channel(channel: str | int, remote: str | int | None) -> tuple[Endpoint, Endpoint | None]:
    """Local and remote endpoints from the bus arguments (hosts unresolved).

    ``channel`` is the local address ("host:port", "[v6]:port", "port") or the
    compact form "LOCALPORT:REMOTEPORT" (both on 127.0.0.1), which keeps
    python-can's ``-c`` option self-contained.  ``remote`` may be omitted for
    a receive-only bus; a bare remote port means "on the local host".
    """
    compact = _COMPACT_CHANNEL.match(str(channel).strip()) if isinstance(channel, str) else None
    if compact:
        if remote is not None:
            raise ValueError(f"channel {channel!r} already names the remote port; do not also pass remote=")
        local = (_LOOPBACK_V4, _parse_port(compact.group(1), "channel", allow_zero=True))
        return local, (_LOOPBACK_V4, _parse_port(compact.group(2), "channel", allow_zero=False))
    local = _parse_endpoint(channel, _LOOPBACK_V4, "channel", allow_zero=True)
    if remote is None:
        return local, None
    return local, _parse_endpoint(remote, local[0], "remote", allow_zero=False)


def _resolve(host: str, family: int | None, allow_non_loopback: bool, what: str) -> str:
    """Numeric IP for ``host``; only loopback unless explicitly allowed.

    Loopback-only by default because the link carries unauthenticated frames
    that end up on a (possibly real) CAN bus: exposing it on a LAN must be a
    deliberate choice.  Names other than "localhost" are looked up only when
    non-loopback use was allowed, so the default never touches DNS.
    """
    if host == "localhost":
        host = "::1" if family == socket.AF_INET6 else _LOOPBACK_V4
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        if not allow_non_loopback:
            raise ValueError(
                f"{what}: {host!r} is not an IP address; only loopback (127.0.0.1, ::1) "
                "is allowed unless allow_non_loopback=True"
            ) from None
        infos = socket.getaddrinfo(host, None, family or socket.AF_UNSPEC, socket.SOCK_DGRAM)
        address = ipaddress.ip_address(infos[0][4][0])
    if not (address.is_loopback or allow_non_loopback):
        raise ValueError(
            f"{what}: {address} is not a loopback address; pass allow_non_loopback=True "
            "to use cannelloni over a real network"
        )
    if family is not None and _family(address) != family:
        raise ValueError(f"{what}: {address} is not of the same IP version as the local address")
    return str(address)


def _family(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> int:
    return socket.AF_INET6 if address.version == 6 else socket.AF_INET


def _format_endpoint(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


# --------------------------------------------------------------------------
# bus
# --------------------------------------------------------------------------


@dataclasses.dataclass
class CannelloniStats:
    """Counters of one CannelloniBus; read them, do not write them.

    datagrams_rx   datagrams read from the socket (including malformed,
                   empty and foreign ones)
    frames_rx      frames queued for the application
    datagrams_tx   datagrams sent
    frames_tx      frames sent
    malformed_rx   datagrams (partly) rejected by the decoder
    seq_gaps_rx    times a datagram's seq_no was not the previous one + 1
                   (mod 256): loss, reordering, duplication or a peer restart
    dropped_fd_rx  CAN FD frames dropped because the bus was opened with fd=False
    empty_rx       count=0 datagrams (ignored; cannelloni never sends them)
    foreign_rx     datagrams from an address other than ``remote`` (ignored)
    last_error     text of the most recent receive problem
    """

    datagrams_rx: int = 0
    frames_rx: int = 0
    datagrams_tx: int = 0
    frames_tx: int = 0
    malformed_rx: int = 0
    seq_gaps_rx: int = 0
    dropped_fd_rx: int = 0
    empty_rx: int = 0
    foreign_rx: int = 0
    last_error: str = ""


class CannelloniBus(can.BusABC):
    """CAN (FD) over UDP in cannelloni's v2 format.

    ::

        bus = can.Bus(interface="cannelloni", channel="127.0.0.1:20001",
                      remote="127.0.0.1:20000", fd=True)
        bus = can.Bus(interface="cannelloni", channel="20001:20000", fd=True)  # same

    ``channel`` is the local UDP address to bind ("host:port", "[::1]:port",
    "port"; port 0 picks a free port, see :attr:`local_port`), or the compact
    "LOCALPORT:REMOTEPORT" on 127.0.0.1.  ``remote`` is where frames are sent
    (and the only source address accepted); without it the bus is
    receive-only.  Only loopback addresses are allowed unless
    ``allow_non_loopback=True``.

    With python-can's tools::

        python -m can.logger -i cannelloni -c 127.0.0.1:20001 \\
            --bus-kwargs remote=127.0.0.1:20000 --fd -f log.log
        python -m can.viewer -i cannelloni -c 20001:20000 --fd

    ``send`` sends one datagram per message, so tools that send frame by frame
    behave as on a real bus; ``send_batch`` packs many frames per datagram
    (what cannelloni itself does with its buffer timeout).  A multi-frame
    datagram is returned by ``recv`` frame by frame, in order.

    Malformed input is never fatal: it is counted in :attr:`stats` and
    logged once per kind of problem.

    Note: can.Notifier with an asyncio loop reads one message per socket
    readiness event, so frames after the first of a multi-frame datagram
    wait there until the next datagram arrives; use the thread-based
    Notifier (no loop) with peers that batch.

    Note: the PyPI package ``can-cannelloni`` (a TCP-only client) registers
    the same interface name ``cannelloni``; do not install both, or which one
    ``interface="cannelloni"`` loads is up to entry-point ordering.
    """

    def __init__(
        self,
        channel: str | int,
        remote: str | int | None = None,
        fd: bool = False,
        *,
        allow_non_loopback: bool = False,
        can_filters: can.typechecking.CanFilters | None = None,
        **kwargs: Any,
    ) -> None:
        """Bind the socket; extra kwargs (bitrate, single_handle, ... from the
        python-can CLI or config files) mean nothing for UDP and are ignored."""
        if channel is None:
            raise ValueError("cannelloni needs a channel: 'host:port' or 'LOCALPORT:REMOTEPORT'")
        if kwargs:
            LOG.debug("cannelloni: ignoring bus arguments %s", sorted(kwargs))
        local, remote_ep = parse_channel(channel, remote)
        local_ip = _resolve(local[0], None, allow_non_loopback, "channel")
        family = _family(ipaddress.ip_address(local_ip))
        self._remote: Endpoint | None = None
        if remote_ep is not None:
            self._remote = (_resolve(remote_ep[0], family, allow_non_loopback, "remote"), remote_ep[1])
        self._fd = bool(fd)
        self._can_protocol = CanProtocol.CAN_FD if self._fd else CanProtocol.CAN_20
        self._sock = _open_socket(family, (local_ip, local[1]))
        self.local_port: int = self._sock.getsockname()[1]
        self._local: Endpoint = (local_ip, self.local_port)
        self._read_selector = selectors.DefaultSelector()
        self._read_selector.register(self._sock, selectors.EVENT_READ)
        self._write_selector = selectors.DefaultSelector()
        self._write_selector.register(self._sock, selectors.EVENT_WRITE)
        self._rx_queue: collections.deque[can.Message] = collections.deque()
        self._rx_channel = f"cannelloni:{self.local_port}"
        self._last_rx_seq: int | None = None
        self._tx_seq = 0
        self._tx_lock = threading.Lock()  # seq order == wire order with several senders
        self._warned: set[str] = set()
        self.stats = CannelloniStats()
        self.channel = self._rx_channel
        self.channel_info = self._describe()
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    # -- info ---------------------------------------------------------------

    def _describe(self) -> str:
        remote = _format_endpoint(*self._remote) if self._remote else "(receive only)"
        mode = "CAN FD" if self._fd else "CAN 2.0"
        return f"cannelloni UDP {_format_endpoint(*self._local)} -> {remote}, {mode}"

    @staticmethod
    def _detect_available_configs() -> list[can.typechecking.AutoDetectedConfig]:
        """Nothing to detect: any free UDP port is a channel."""
        return []

    def fileno(self) -> int:
        return self._sock.fileno()

    # -- send ---------------------------------------------------------------

    def _require_sendable(self, msg: can.Message) -> None:
        if self._remote is None:
            raise can.CanOperationError("cannelloni bus has no remote= to send to")
        if msg.is_fd and not self._fd:
            raise can.CanOperationError("CAN FD frame on a bus opened with fd=False")

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send ``msg`` as a datagram of its own.

        ``timeout`` bounds the wait for socket buffer space (rarely needed
        for UDP); None waits indefinitely.  Messages that cannot be encoded
        raise CannelloniFormatError (a ValueError); neither they nor a failed
        send use up a sequence number.
        """
        self._require_sendable(msg)
        frame = encode_frame(msg)
        with self._tx_lock:
            self._send_datagram(_assemble(self._tx_seq, [frame]), timeout)
            self._tx_seq = (self._tx_seq + 1) & 0xFF
        self.stats.datagrams_tx += 1
        self.stats.frames_tx += 1

    def send_batch(self, msgs: Iterable[can.Message], timeout: float | None = None) -> int:
        """Send ``msgs`` packed into as few datagrams as possible; return how many.

        All messages are encoded before anything is sent, so an invalid one
        sends nothing.  ``timeout`` applies to each datagram.  A sequence
        number is used up only by a datagram actually sent, so a failed send
        does not show up as a gap at the receiver.
        """
        msgs = list(msgs)
        for msg in msgs:
            self._require_sendable(msg)
        with self._tx_lock:
            datagrams = pack_frames(msgs, self._tx_seq)
            for datagram in datagrams:
                self._send_datagram(datagram, timeout)
                _, _, seq, count = _HEADER.unpack_from(datagram)
                self._tx_seq = (seq + 1) & 0xFF
                self.stats.datagrams_tx += 1
                self.stats.frames_tx += count
        return len(datagrams)

    def send_raw_batch(self, frames: Sequence[tuple[int, bytes]], timeout: float | None = None) -> int:
        """The hot path: standard-id CAN FD frames with bit rate switch, given as
        (identifier, payload) with valid FD lengths, packed straight into as
        few datagrams as possible without building can.Message objects.
        Returns the number of datagrams.  (send_batch() is the general form.)"""
        if not self._fd:
            raise can.CanOperationError("CAN FD disabled on this bus")
        head = _FD_FRAME_HEAD
        parts: list[bytes] = []
        size = _HEADER.size
        sent = 0
        with self._tx_lock:
            for arbitration_id, data in frames:
                frame = head.pack(arbitration_id, 0x80 | len(data), 0x01) + data
                if size + len(frame) > MAX_DATAGRAM:
                    self._send_raw_parts(parts, timeout)
                    sent += 1
                    parts = []
                    size = _HEADER.size
                parts.append(frame)
                size += len(frame)
            if parts:
                self._send_raw_parts(parts, timeout)
                sent += 1
        return sent

    def _send_raw_parts(self, parts: list[bytes], timeout: float | None) -> None:
        datagram = _HEADER.pack(2, 0, self._tx_seq, len(parts)) + b"".join(parts)
        self._send_datagram(datagram, timeout)
        self._tx_seq = (self._tx_seq + 1) & 0xFF
        self.stats.datagrams_tx += 1
        self.stats.frames_tx += len(parts)

    def _send_datagram(self, datagram: bytes, timeout: float | None) -> None:
        """sendto on the non-blocking socket, waiting for buffer space if needed."""
        assert self._remote is not None
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                self._sock.sendto(datagram, self._remote)
                return
            except BlockingIOError:
                remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
                if not self._write_selector.select(remaining):
                    raise can.CanOperationError("cannelloni send timed out") from None
            except OSError as exc:
                raise can.CanOperationError(f"cannelloni sendto failed: {exc}") from exc

    # -- receive ------------------------------------------------------------

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        """Next queued frame, else wait for one datagram and queue its frames.

        Returns (None, False) if the wait timed out or the datagram yielded
        no frame; BusABC.recv then keeps waiting for the rest of its timeout.
        """
        if self._rx_queue:
            return self._rx_queue.popleft(), False
        try:
            if not self._read_selector.select(timeout):
                return None, False
            self._read_datagram()
        except (OSError, ValueError) as exc:  # ValueError: closed selector/socket
            raise can.CanOperationError(f"cannelloni receive failed: {exc}") from exc
        if self._rx_queue:
            return self._rx_queue.popleft(), False
        return None, False

    def _read_datagram(self) -> None:
        try:
            data, source = self._sock.recvfrom(_RECV_BUFFER)
        except (BlockingIOError, ConnectionResetError):
            return  # spurious wakeup / Windows reporting an ICMP error
        self.stats.datagrams_rx += 1
        if self._remote is not None and source[0] != self._remote[0]:
            self.stats.foreign_rx += 1
            self._problem("foreign", f"ignored datagram from {source[0]} (remote is {self._remote[0]})")
            return
        self._accept(data, time.time())

    def _accept(self, data: bytes, now: float) -> None:
        """Decode, account and queue one datagram's frames."""
        try:
            seq, messages = decode_datagram(data, timestamp=now, channel=self._rx_channel)
        except CannelloniFormatError as exc:
            self.stats.malformed_rx += 1
            self._problem(exc.kind, f"malformed datagram: {exc.reason}")
            if exc.seq is None:
                return  # header rejected: nothing in it can be trusted
            seq, messages = exc.seq, exc.partial
        else:
            if not messages:
                self.stats.empty_rx += 1
                return
        self._track_seq(seq)
        self._queue(messages)

    def _track_seq(self, seq: int) -> None:
        last = self._last_rx_seq
        if last is not None and seq != (last + 1) & 0xFF:
            self.stats.seq_gaps_rx += 1
            self._problem("seq_gap", f"sequence gap: {last} -> {seq}")
        self._last_rx_seq = seq

    def _queue(self, messages: list[can.Message]) -> None:
        if not self._fd:
            kept = [m for m in messages if not m.is_fd]
            dropped = len(messages) - len(kept)
            if dropped:
                self.stats.dropped_fd_rx += dropped
                self._problem("fd_dropped", f"dropped {dropped} CAN FD frame(s): bus opened with fd=False")
            messages = kept
        self.stats.frames_rx += len(messages)
        self._rx_queue.extend(messages)

    def _problem(self, kind: str, text: str) -> None:
        """Record a receive problem; warn once per kind so a flood cannot spam the log."""
        self.stats.last_error = text
        if kind not in self._warned:
            self._warned.add(kind)
            LOG.warning("%s: %s (further ones of this kind only counted in .stats)", self, text)

    # -- lifetime -----------------------------------------------------------

    def shutdown(self) -> None:
        """Stop periodic tasks and close the socket; safe to call twice."""
        super().shutdown()
        self._read_selector.close()
        self._write_selector.close()
        self._sock.close()


def _open_socket(family: int, local: Endpoint) -> socket.socket:
    """Non-blocking UDP socket bound to ``local``.

    Non-blocking because receiving waits in a selector (so ``recv`` can time
    out without socket.settimeout, which would also change sending for other
    threads) and sending must be able to honour a timeout.
    """
    sock = socket.socket(family, socket.SOCK_DGRAM)
    try:
        with contextlib.suppress(OSError):  # best effort; capped at net.core.rmem_max
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _SOCKET_RCVBUF)
        sock.bind(local)
        sock.setblocking(False)
    except OSError as exc:
        sock.close()
        raise can.CanInitializationError(f"cannelloni: cannot bind UDP {_format_endpoint(*local)}: {exc}") from exc
    return sock
