"""CannelloniBus: the cannelloni link as a python-can Bus (send, send_batch,
the send_raw_batch hot path, receive with sequence and fault accounting)."""

from __future__ import annotations

import collections
import dataclasses
import ipaddress
import logging
import selectors
import threading
import time
from collections.abc import Iterable, Sequence
from typing import Any

import can
from can import CanProtocol

from .codec import (
    _FD_FRAME_HEAD,
    _HEADER,
    MAX_DATAGRAM,
    CannelloniFormatError,
    _assemble,
    decode_datagram,
    encode_frame,
    pack_frames,
)
from .udp import _RECV_BUFFER, Endpoint, _family, _format_endpoint, _open_socket, _resolve, parse_channel

# The package's logger, named as before the module became a package.
LOG = logging.getLogger("rins.link.cannelloni")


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
