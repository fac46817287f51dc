"""The host's side of the HIL CAN bus: which transport (`--can`), whether this
machine has it, the python-can Bus, and a sender that batches frames into
datagrams where the transport can."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import can

from ..cannelloni.bus import CannelloniBus
from .errors import BusUnavailable, HilError
from .frames import ID, message

CAN_SPECS = "'udp' or 'socketcan:IFNAME'"


def parse_can_spec(spec: str) -> tuple[str, str | None]:
    """'udp' -> ("udp", None); 'socketcan:vcan0' -> ("socketcan", "vcan0")."""
    if spec == "udp":
        return "udp", None
    kind, _, channel = spec.partition(":")
    # Linux interface names: 1 to 15 characters, no '/' and no white space
    if kind == "socketcan" and 0 < len(channel) < 16 and not any(c in channel for c in "/: \t\n"):
        return "socketcan", channel
    raise ValueError(f"--can {spec!r}: expected {CAN_SPECS}")


def check_can_transport(spec: str) -> None:
    """Raises ValueError for a malformed spec and BusUnavailable when this
    machine lacks the transport (the kernel has no SocketCAN; no interface)."""
    kind, channel = parse_can_spec(spec)
    if kind != "socketcan" or channel is None:
        return
    udp_instead = "use --can udp (CAN over UDP on 127.0.0.1), or run where vcan0 exists, e.g. the VM of docs/hil.md"
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except (AttributeError, OSError) as exc:
        reason = getattr(exc, "strerror", None) or "no AF_CAN in this Python"
        raise BusUnavailable(f"--can {spec}: this kernel has no SocketCAN: {reason}", udp_instead) from None
    if not Path("/sys/class/net", channel).exists():
        raise BusUnavailable(f"--can {spec}: no network interface {channel!r}",
                             f"create it: ip link add dev {channel} type vcan && ip link set {channel} mtu 72 up; "
                             f"or {udp_instead}")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_bus(spec: str, firmware_port: int | None = None) -> tuple[can.BusABC, str]:
    """The host's python-can Bus and the firmware's --can spec for it."""
    check_can_transport(spec)
    kind, channel = parse_can_spec(spec)
    if kind == "udp":
        bus = can.Bus(interface="cannelloni", channel="127.0.0.1:0", remote=f"127.0.0.1:{firmware_port}", fd=True,
                      ignore_config=True)
        assert isinstance(bus, CannelloniBus)  # the interface pyproject.toml registers under that name
        return bus, f"udp:127.0.0.1:{firmware_port}:{bus.local_port}"
    return can.Bus(interface="socketcan", channel=channel, fd=True, ignore_config=True), spec


class Sender:
    """Frames to the bus, batched into datagrams where the transport can.

    Frames are kept as (identifier, payload) and handed to the cannelloni
    Bus's raw batch path in one go; can.Message objects are only made for a
    transport without it (SocketCAN) and for the CAN log."""

    def __init__(self, bus: can.BusABC, logger: can.Listener | None):
        self.bus = bus
        self.logger = logger
        self.batch: list[tuple[int, bytes]] = []
        self.sent: dict[int, int] = {}
        self.raw_bus = bus if isinstance(bus, CannelloniBus) else None  # the raw batch path

    def add(self, name: str | None, data: bytes, arbitration_id: int | None = None) -> None:
        """A frame of the DBC by name, or any identifier (name None: fault injection)."""
        if arbitration_id is None:
            assert name is not None
            arbitration_id = ID[name]
        fid = arbitration_id
        self.batch.append((fid, data))

    @property
    def frames_sent(self) -> int:
        return sum(self.sent.values())

    def flush(self) -> None:
        if not self.batch:
            return
        for fid, _ in self.batch:
            self.sent[fid] = self.sent.get(fid, 0) + 1
        if self.raw_bus is not None:
            self.raw_bus.send_raw_batch(self.batch)
        else:
            for fid, data in self.batch:
                self._send_with_retry(message(fid, data))
        if self.logger is not None:
            now = time.time()
            for fid, data in self.batch:
                msg = message(fid, data)
                msg.timestamp = now
                msg.is_rx = False
                msg.channel = "rins"
                self.logger(msg)
        self.batch = []

    def _send_with_retry(self, msg: can.Message) -> None:
        send_with_retry(self.bus, msg)


def send_with_retry(bus: can.BusABC, msg: can.Message, attempts: int = 2000) -> None:
    """bus.send, retried: vcan drops when queues are full, and SocketCAN send
    raises at once on ENOBUFS: back off and retry instead of losing the frame."""
    for attempt in range(attempts):
        try:
            bus.send(msg, timeout=0.1)
            return
        except can.CanOperationError:
            time.sleep(0.0005 * min(attempt + 1, 20))
    raise HilError("CAN transmit kept failing (queue full for seconds)")

