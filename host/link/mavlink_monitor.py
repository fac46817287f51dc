"""MAVLink monitor (pymavlink): listens where the firmware sends its telemetry,
and routes between the firmware and a ground station.

Receiving and parsing are split on purpose: during a run a thread only
stores the datagrams (a recv per datagram, the GIL released while waiting),
so a fast-as-possible HIL run is never slowed by Python parsing; the
messages are decoded with pymavlink's parser when asked for.  A GCS-like
client can also talk to the firmware through `send()` (PARAM_*, COMMAND_*).

With `gcs` (udp:HOST:PORT, where a ground station listens: MAVProxy's
`--master=udpin:127.0.0.1:14550`, QGroundControl's UDP autoconnect on
14550) every datagram of the firmware is also forwarded there, from a
socket of the monitor's own, and what the ground station sends back to that
socket goes on to the firmware (from the monitor's address, the firmware's
telemetry target, so its replies come back here and are forwarded too).
Both directions are kept for the tlog (`write_tlog`).

With a key (host/link/signing.py) the monitor checks the firmware's
signatures (`ParsedStream.signatures`) and signs what it sends itself.
"""

from __future__ import annotations

import errno
import select
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from . import tlog
from .signing import signing_timestamp


class PortInUse(OSError):
    """The monitor's port is taken (another ground station, another run)."""

    def __init__(self, address: str, port: int):
        super().__init__(errno.EADDRINUSE, f"port {port} is in use", address)
        self.address = address
        self.port = port


@dataclass
class ParsedStream:
    messages: list = field(default_factory=list)  # pymavlink message objects, in arrival order
    bad_data: int = 0
    lost: int = 0  # messages missing, from the gaps in each sender's 8-bit sequence numbers
    out_of_order: int = 0  # messages whose sequence number went back (never, if the sender keeps one counter)
    signatures: dict = field(default_factory=dict)  # with a key: {"good": n, "bad": n, "unsigned": n}

    def of_type(self, name: str) -> list:
        return [m for m in self.messages if m.get_type() == name]

    def texts(self) -> list[str]:
        """STATUSTEXT lines, a chunked one (MAVLink 2 id / chunk_seq) joined as a GCS shows it."""
        out: list[str] = []
        pending: dict[tuple, list[str]] = {}
        for m in self.of_type("STATUSTEXT"):
            key = (m.get_srcSystem(), m.get_srcComponent(), m.id)
            if m.id == 0:
                out.append(m.text)
                continue
            pending.setdefault(key, []).append(m.text)
            if len(m.text) < 50:
                out.append("".join(pending.pop(key)))
        return out + ["".join(parts) for parts in pending.values()]

    def last_named_int(self, name: str) -> int | None:
        values = [m.value for m in self.of_type("NAMED_VALUE_INT") if m.name == name]
        return values[-1] if values else None


def parse_address(address: str) -> tuple[str, int]:
    """'udpin:HOST:PORT' (or 'HOST:PORT') -> (host, port)."""
    text = address[len("udpin:"):] if address.startswith("udpin:") else address
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"MAVLink address {address!r}: expected udpin:HOST:PORT")
    return host, int(port)


def parse_gcs_address(address: str) -> tuple[str, int]:
    """'udp:HOST:PORT' (where a ground station listens; HOST an IPv4 address) -> (host, port)."""
    kind, _, rest = address.partition(":")
    host, _, port = rest.rpartition(":")
    try:
        socket.inet_aton(host)
        valid = kind == "udp" and host.count(".") == 3 and port.isdigit() and 0 < int(port) <= 65535
    except OSError:
        valid = False
    if not valid:
        raise ValueError(f"ground station address {address!r}: expected udp:HOST:PORT, e.g. udp:127.0.0.1:14550")
    return host, int(port)


def _parser(key: bytes | None) -> mavlink2.MAVLink:
    parser = mavlink2.MAVLink(None)
    parser.robust_parsing = True
    if key is not None:
        parser.signing.secret_key = key
        parser.signing.timestamp = 0  # check signatures; take any stream's first timestamp
    return parser


class MavlinkMonitor:
    """Binds udpin:HOST:PORT and collects what arrives; forwards to and from a GCS if given."""

    def __init__(self, address: str = "udpin:127.0.0.1:0", source_system: int = 255, source_component: int = 190,
                 gcs: str | None = None, key: bytes | None = None):
        host, port = parse_address(address)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        try:
            self.sock.bind((host, port))
        except OSError as exc:  # name the address: "udpin:127.0.0.1:14550: port 14550 is in use"
            self.sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise PortInUse(f"udpin:{host}:{port}", port) from None
            raise OSError(exc.errno, exc.strerror, f"udpin:{host}:{port}") from None
        self.address = f"udpin:{host}:{self.sock.getsockname()[1]}"
        self.port = self.sock.getsockname()[1]
        self.key = key
        self.gcs = parse_gcs_address(gcs) if gcs else None
        self.gcs_sock: socket.socket | None = None
        if self.gcs is not None:
            self.gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.gcs_sock.bind(("127.0.0.1" if self.gcs[0].startswith("127.") else "0.0.0.0", 0))
            self._gcs_route = "udp:{}:{}".format(*self.gcs_sock.getsockname())
        self._raw: list[tuple[float, bytes, tuple]] = []  # (unix time, datagram, sender) from the firmware
        self._from_gcs: list[tuple[float, bytes]] = []
        self.forwarded = {"to_gcs": 0, "from_gcs": 0, "gcs_send_errors": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="rins-mavlink", daemon=True)
        self._encoder = mavlink2.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
        if key is not None:
            self._encoder.signing.secret_key = key
            self._encoder.signing.sign_outgoing = True
            self._encoder.signing.timestamp = signing_timestamp(time.time())
        self.last_sender: tuple | None = None
        self.firmware: tuple | None = None  # the firmware's MAVLink socket: the first sender heard
        self._thread.start()

    # ------------------------------------------------------------ receiving

    def _receive(self) -> None:
        socks = [self.sock] + ([self.gcs_sock] if self.gcs_sock is not None else [])
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select(socks, [], [], 0.1)
            except (OSError, ValueError):
                return
            for s in ready:
                try:
                    data, sender = s.recvfrom(65536)
                except OSError:
                    return
                if s is self.sock:
                    self._from_firmware(data, sender)
                else:
                    self._from_ground_station(data)

    def _from_firmware(self, data: bytes, sender: tuple) -> None:
        self._raw.append((time.time(), data, sender))
        self.last_sender = sender
        if self.firmware is None:
            self.firmware = sender
        if self.gcs_sock is not None and self.gcs is not None:
            try:
                self.gcs_sock.sendto(data, self.gcs)
                self.forwarded["to_gcs"] += 1
            except OSError:  # nobody listening yet (ICMP refused), a full queue: the next one goes
                self.forwarded["gcs_send_errors"] += 1

    def _from_ground_station(self, data: bytes) -> None:
        self._from_gcs.append((time.time(), data))
        if self.firmware is not None:
            self.sock.sendto(data, self.firmware)
            self.forwarded["from_gcs"] += 1

    def take(self) -> list[tuple[float, bytes, tuple]]:
        """Removes and returns the datagrams received so far, for a consumer
        that streams them (a long HIL run) instead of keeping them all."""
        n = len(self._raw)
        taken = self._raw[:n]
        del self._raw[:n]  # the receiving thread only appends: nothing after n is lost
        return taken

    def take_from_gcs(self) -> list[tuple[float, bytes]]:
        """Removes and returns what the ground station sent (forwarded to the firmware) so far."""
        n = len(self._from_gcs)
        taken = self._from_gcs[:n]
        del self._from_gcs[:n]
        return taken

    @property
    def datagrams(self) -> int:
        return len(self._raw)

    def wait_for_firmware(self, timeout: float = 5.0) -> tuple | None:
        """The firmware's MAVLink address, once it has sent something (None after timeout)."""
        deadline = time.monotonic() + timeout
        while self.firmware is None and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.firmware

    def addresses(self) -> dict:
        """Every MAVLink address in use: the firmware's socket, the monitor, the GCS route."""
        out = {"monitor": self.address}
        if self.firmware is not None:
            out["firmware"] = f"udp:{self.firmware[0]}:{self.firmware[1]}"
        if self.gcs is not None:
            out["gcs"] = f"udp:{self.gcs[0]}:{self.gcs[1]}"
            out["gcs_route"] = self._gcs_route  # the monitor's socket facing the GCS
        return out

    def parse(self) -> ParsedStream:
        """Decodes everything received from the firmware so far."""
        parser = _parser(self.key)
        out = ParsedStream()
        last_seq: dict[tuple[int, int], int] = {}
        for _, data, _ in list(self._raw):
            for msg in parser.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    out.bad_data += 1
                    continue
                out.messages.append(msg)
                source = (msg.get_srcSystem(), msg.get_srcComponent())
                seq = msg.get_seq()
                if source in last_seq:
                    gap = (seq - last_seq[source] - 1) % 256
                    if gap >= 128:  # went back: reordered, not lost
                        out.out_of_order += 1
                    else:
                        out.lost += gap
                last_seq[source] = seq
        if self.key is not None:
            s = parser.signing
            out.signatures = {"good": s.goodsig_count, "bad": s.badsig_count, "unsigned": s.unsigned_count}
        return out

    def write_tlog(self, path: Path) -> int:
        """Both directions (the firmware's messages, the GCS's to it) as a tlog; returns the messages written."""
        firmware = tlog.messages_of((t, d) for t, d, _ in list(self._raw))
        return tlog.write_tlog(path, firmware + tlog.messages_of(list(self._from_gcs)))

    def wait_for(self, kind: str, timeout: float = 5.0, predicate=None):
        """Waits for a message of a type (parsing as it goes); returns it or None."""
        deadline = time.monotonic() + timeout
        seen = 0
        parser = _parser(self.key)
        while time.monotonic() < deadline:
            raw = self._raw[seen:]
            seen += len(raw)
            for _, data, _ in raw:
                for msg in parser.parse_buffer(data) or []:
                    if msg.get_type() == kind and (predicate is None or predicate(msg)):
                        return msg
            time.sleep(0.01)
        return None

    def send(self, message, to: tuple[str, int]) -> None:
        """Sends a pymavlink message (e.g. mavlink2.MAVLink_command_long_message) to the firmware
        (signed, with a key)."""
        self.sock.sendto(message.pack(self._encoder), to)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()
        if self.gcs_sock is not None:
            self.gcs_sock.close()
