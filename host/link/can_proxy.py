"""A CAN transport that behaves like the real bridges: a proxy between the
HIL host (CAN over UDP, cannelloni's format) and the device under test
(CAN over UDP, or SocketCAN: then it is a bridge vcan0 <-> UDP), which
splits, batches, reorders, delays, duplicates and adds foreign traffic the
way cannelloni, gateways and multi-threaded drivers do.  A test double for
those peers, quirks included; tests/python/test_can_proxy.py runs HIL
through it in every mode.

    python -m rins.link.can_proxy --mode cannelloni \\
        --host 127.0.0.1:HOSTPORT --listen 127.0.0.1:PROXYPORT \\
        --device udp:127.0.0.1:FWPORT:PROXYDEVPORT      (or --device socketcan:vcan0)

Modes (ProxyMode; each direction behaves the same, as two cannellonis back
to back over a CAN bus would, host UDP -> cannelloni -> CAN -> cannelloni
-> device UDP):

    pass             datagrams forwarded as they came (frames re-encoded)
    split            every frame in a datagram of its own (a gateway, or
                     cannelloni with a tiny -t: FW_STATUS, TT_COMMAND and
                     FW_ACK each arrive alone)
    cannelloni       cannelloni 2.1.x's CAN -> UDP transmit path with its
                     defaults (-t 100000 us, MTU 1500)
    cannelloni-sort  the same with -s (frame sorting)
    delay            every datagram held 2 ms plus up to 3 ms of jitter, so
                     datagrams overtake each other (a multi-threaded driver,
                     a congested link)
    duplicate        every frame in its own datagram, every 7th sent twice
    foreign          other traffic interleaved: an extended-id frame
                     (random 29-bit id) and a classic 0x7AB frame after every
                     5th frame
    mixed            cannelloni -s -t 10000 (a buffer timeout tuned for a lock-step
                     link), delay, duplicates and foreign traffic together

What is reproduced of cannelloni, and where it comes from (its source at
tag v2.1.2, github.com/mguentner/cannelloni; facts, not code):

* Batching: frames go into a buffer (FrameBuffer::insertFrame); a datagram
  is sent when the buffer timer fires.  The timer is periodic with the
  buffer timeout (-t, default 100000 us: cannelloni.cpp `bufferTimeout`;
  UDPThread::run `m_transmitTimer.adjust(m_timeout, m_timeout)`); a frame
  arriving when the timer is disabled enables it for a full period
  (Timer::enable); the timer is disabled when it fires on an empty buffer
  (UDPThread::run).  It fires at once (Timer::fire, 1 us) when the buffer
  holds a datagram's worth: buffer bytes + 5 + 5 >= payload
  (UDPThread::transmitFrame), the payload being the link MTU (-m, default
  1500) minus 20 (IPv4) minus 8 (UDP) = 1472 bytes.  Each expiry sends one
  datagram (UDPThread::prepareBuffer).
* Frame size in the buffer: 5 bytes (id, len) + data, +1 for CAN FD
  (FrameBuffer::insertFrame, CANNELLONI_FRAME_BASE_SIZE).
* A datagram takes frames from the front while header and frames fit the
  payload (buildPacket in parser.cpp); the frames that do not fit go back
  to the buffer's front one by one, in order, each pushed to the front
  (FrameBuffer::returnIntermediateBuffer -> returnFrame, push_front): so
  they come out REVERSED in the next datagram.  Frames that arrive while a
  datagram is being built queue behind them.  Which frames are left over
  depends on a race of cannelloni's two threads: the CAN thread keeps
  queueing frames after it fired the timer, until the UDP thread has woken
  and swapped the buffers; this proxy lets `race_frames` (default 3) more
  frames in after a fire before it builds the datagram (a model parameter,
  not from the source).
* -s: the buffer is sorted by identifier (stable std::list::sort with
  canfd_frame_comp, 11- or 29-bit id) before each datagram is built: every
  IMU_SAMPLE (0x100) of a datagram overtakes every TT_ENCODER (0x110).
* -T: per-identifier timeouts: a frame whose id has a shorter timeout than
  -t and than the time left brings the timer forward to it
  (UDPThread::transmitFrame); `timeout_table`.
* Sequence numbers count datagrams per direction (mod 256); count = 0
  datagrams are never sent.
* The UDP -> CAN side writes each frame of a datagram to the bus in order
  (CANThread::transmitBuffer); on a device-side SocketCAN bus this proxy does
  the same.  Not reproduced: cannelloni's dropping of frames undeliverable
  for longer than -x (2 s; a bus-off or stuck controller, which vcan never
  is), TCP and SCTP transports, its peer check (-p).

The delay, duplicate and foreign modes are not cannelloni's: they stand
for other real peers (gateways, drivers, a shared bus).
"""

from __future__ import annotations

import argparse
import collections
import heapq
import json
import random
import selectors
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass, field, replace

import can

from . import dbc
from .cannelloni import HEADER_SIZE, CannelloniFormatError, decode_datagram, pack_frames
from .hil.bus import send_with_retry

IPV4_UDP_OVERHEAD = 20 + 8
FRAME_BASE_SIZE = 5  # can_id + len in the buffer and on the wire


@dataclass
class ProxyMode:
    name: str
    split: bool = False
    buffer_timeout_us: int | None = None  # cannelloni -t: batch like its CAN -> UDP path
    sort: bool = False  # cannelloni -s
    timeout_table: dict[int, int] = field(default_factory=dict)  # cannelloni -T: id -> timeout (us)
    mtu: int = 1500  # cannelloni -m
    race_frames: int = 3  # frames the CAN thread still queues between a fire and the datagram being built
    delay_s: float = 0.0
    jitter_s: float = 0.0
    duplicate_every: int = 0
    foreign_every: int = 0
    seed: int = 1


MODES = {
    "pass": ProxyMode("pass"),
    "split": ProxyMode("split", split=True),
    "cannelloni": ProxyMode("cannelloni", buffer_timeout_us=100_000),
    "cannelloni-sort": ProxyMode("cannelloni-sort", buffer_timeout_us=100_000, sort=True),
    "delay": ProxyMode("delay", delay_s=0.002, jitter_s=0.003),
    "duplicate": ProxyMode("duplicate", split=True, duplicate_every=7),
    "foreign": ProxyMode("foreign", foreign_every=5),
    "mixed": ProxyMode("mixed", buffer_timeout_us=10_000, sort=True, delay_s=0.001, jitter_s=0.002,
                       duplicate_every=11, foreign_every=13),
}


def mode_named(name: str, **overrides) -> ProxyMode:
    if name not in MODES:
        raise ValueError(f"proxy mode {name!r}: allowed: {', '.join(MODES)}")
    return replace(MODES[name], **overrides)


def _frame_size(msg: can.Message) -> int:
    return FRAME_BASE_SIZE + len(msg.data) + (1 if msg.is_fd else 0)


class CannelloniBuffer:
    """cannelloni's UDP transmit buffer and timer (see the module docstring)."""

    def __init__(self, mode: ProxyMode):
        if mode.buffer_timeout_us is None:
            raise ValueError(f"proxy mode {mode.name!r}: batching needs buffer_timeout_us (cannelloni -t)")
        self.payload = mode.mtu - IPV4_UDP_OVERHEAD
        self.interval = mode.buffer_timeout_us / 1e6
        self.table = {k: v / 1e6 for k, v in mode.timeout_table.items()}
        self.sort = mode.sort
        self.race_frames = mode.race_frames
        self.since_fire = 0
        self.buffer: collections.deque[can.Message] = collections.deque()
        self.size = 0
        self.next_fire: float | None = None  # None: timer disabled
        self.leftovers = 0  # frames that did not fit their datagram (sent later, reversed)

    def insert(self, msg: can.Message, now: float) -> None:
        self.buffer.append(msg)
        self.size += _frame_size(msg)
        if self.next_fire is None:
            self.next_fire = now + self.interval  # Timer::enable: a full period
        if self.next_fire <= now:
            self.since_fire += 1
        if self.size + HEADER_SIZE + FRAME_BASE_SIZE >= self.payload:
            self.next_fire = now  # Timer::fire
        else:
            timeout = self.table.get(msg.arbitration_id)
            if timeout is not None and timeout < self.interval and now + timeout < self.next_fire:
                self.next_fire = now + timeout

    def racing(self, now: float) -> bool:
        """True while the timer fired but the UDP thread is not there yet."""
        return self.next_fire is not None and self.next_fire <= now and self.since_fire < self.race_frames

    def due(self, now: float) -> list[list[can.Message]]:
        """The datagram the timer sends by now (one per expiry; expiries
        overdue collapse into one wake, as a timerfd read does)."""
        if self.next_fire is None or self.next_fire > now:
            return []
        self.since_fire = 0
        if not self.buffer:
            self.next_fire = None  # disabled on an empty buffer
            return []
        frames = self._prepare()
        self.next_fire += self.interval  # periodic: a period after this expiry
        while self.next_fire <= now:
            self.next_fire += self.interval
        return [frames]

    def _prepare(self) -> list[can.Message]:
        items = list(self.buffer)
        self.buffer.clear()
        self.size = 0
        if self.sort:
            items.sort(key=lambda m: m.arbitration_id)  # stable, like std::list::sort
        used = HEADER_SIZE
        k = 0
        while k < len(items) and used + _frame_size(items[k]) <= self.payload:
            used += _frame_size(items[k])
            k += 1
        for msg in items[k:]:  # returnFrame: push_front, one by one -> reversed
            self.buffer.appendleft(msg)
            self.size += _frame_size(msg)
        self.leftovers += len(items) - k
        return items[:k]


class Direction:
    """One way through the proxy: arrivals in, datagrams (lists of frames)
    out at their due time."""

    def __init__(self, mode: ProxyMode, output, rng: random.Random, name: str):
        self.mode, self.output, self.rng, self.name = mode, output, rng, name
        self.batcher = CannelloniBuffer(mode) if mode.buffer_timeout_us else None
        self.scheduled: list[tuple[float, int, list[can.Message]]] = []
        self._order = 0
        self.frames_in = 0
        self.frames_out = 0
        self.datagrams_out = 0
        self.duplicated = 0
        self.foreign_added = 0

    def arrive(self, frames: list[can.Message], now: float) -> None:
        m = self.mode
        expanded: list[can.Message] = []
        for msg in frames:
            self.frames_in += 1
            expanded.append(msg)
            if m.duplicate_every and self.frames_in % m.duplicate_every == 0:
                expanded.append(msg)
                self.duplicated += 1
            if m.foreign_every and self.frames_in % m.foreign_every == 0:
                expanded.append(can.Message(arbitration_id=self.rng.randrange(0x800, 1 << 29), is_extended_id=True,
                                            data=bytes(self.rng.randrange(256) for _ in range(8))))
                expanded.append(can.Message(arbitration_id=0x7AB, is_extended_id=False, data=b"\x00" * 8))
                self.foreign_added += 2
        if self.batcher is not None:
            for msg in expanded:
                self.batcher.insert(msg, now)
                if not self.batcher.racing(now):
                    for datagram in self.batcher.due(now):
                        self._schedule(datagram, now)
        elif m.split:
            for msg in expanded:
                self._schedule([msg], now)
        elif expanded:
            self._schedule(expanded, now)

    def _schedule(self, frames: list[can.Message], now: float) -> None:
        m = self.mode
        due = now + m.delay_s + (self.rng.uniform(0.0, m.jitter_s) if m.jitter_s else 0.0)
        self._order += 1
        heapq.heappush(self.scheduled, (due, self._order, frames))

    def next_event(self) -> float | None:
        times = [t for t in ((self.scheduled[0][0] if self.scheduled else None),
                             (self.batcher.next_fire if self.batcher else None)) if t is not None]
        return min(times) if times else None

    def run_due(self, now: float) -> None:
        if self.batcher is not None:
            for frames in self.batcher.due(now):
                self._schedule(frames, now)
        while self.scheduled and self.scheduled[0][0] <= now:
            _, _, frames = heapq.heappop(self.scheduled)
            self.output.send(frames)
            self.frames_out += len(frames)
            self.datagrams_out += 1


class WireWatch:
    """In front of an end's send(): counts, in the order the device gets
    them, IMU samples arriving after a later one and IMU samples arriving
    before their encoder reading (the rins link's frames, ids from the DBC;
    seq is the first 32-bit field of both)."""

    def __init__(self, end: UdpEnd | CanBusEnd) -> None:
        codec = dbc.codec()
        self.end = end
        self.id_imu, self.id_encoder = codec.frame_id("IMU_SAMPLE"), codec.frame_id("TT_ENCODER")
        self.imu_seen: set[int] = set()
        self.encoder_seen: set[int] = set()
        self.highest_imu = 0
        self.imu_after_later = 0
        self.imu_before_encoder = 0
        self.imu_frames = 0

    def send(self, frames: list[can.Message]) -> None:
        for m in frames:
            if m.is_extended_id or len(m.data) < 4:
                continue
            seq = int.from_bytes(m.data[:4], "little")
            if m.arbitration_id == self.id_encoder:
                self.encoder_seen.add(seq)
            elif m.arbitration_id == self.id_imu:
                self.imu_frames += 1
                self.imu_after_later += seq < self.highest_imu and seq not in self.imu_seen
                self.imu_before_encoder += seq not in self.encoder_seen and seq not in self.imu_seen
                self.highest_imu = max(self.highest_imu, seq)
                self.imu_seen.add(seq)
        self.end.send(frames)

    def stats(self) -> dict:
        return {"imu_frames": self.imu_frames, "imu_after_later": self.imu_after_later,
                "imu_before_encoder": self.imu_before_encoder}

    def __getattr__(self, name):
        return getattr(self.end, name)


class UdpEnd:
    """A UDP side: our socket, the peer's address, cannelloni's format."""

    def __init__(self, bind: tuple[str, int], peer: tuple[str, int]):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.peer = peer
        self.seq = 0
        self.malformed = 0

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    def fileno(self) -> int:
        return self.sock.fileno()

    def receive(self) -> list[list[can.Message]]:
        arrivals: list[list[can.Message]] = []
        while True:
            try:
                data, _ = self.sock.recvfrom(65535)
            except (BlockingIOError, ConnectionRefusedError):
                return arrivals
            try:
                _, frames = decode_datagram(data)
            except CannelloniFormatError as exc:
                self.malformed += 1
                frames = exc.partial
            if frames:
                arrivals.append(frames)

    def send(self, frames: list[can.Message]) -> None:
        if not frames:
            return
        datagrams = pack_frames(frames, self.seq)  # one, unless a CAN burst is larger than a datagram
        self.seq = (self.seq + len(datagrams)) & 0xFF
        for datagram in datagrams:
            while True:
                try:
                    self.sock.sendto(datagram, self.peer)
                    break
                except BlockingIOError:
                    time.sleep(0.0005)
                except ConnectionRefusedError:
                    break  # nobody there (yet): lost, as a real UDP peer would lose it

    def close(self) -> None:
        self.sock.close()


class CanBusEnd:
    """A CAN side through a python-can Bus (SocketCAN vcan0 in the VM): frames
    read one by one, written in order; a full queue waited on."""

    def __init__(self, bus: can.BusABC):
        self.bus = bus

    def fileno(self) -> int:
        return self.bus.fileno()

    def receive(self) -> list[list[can.Message]]:
        frames: list[can.Message] = []
        msg = self.bus.recv(0.0)
        while msg is not None and len(frames) < 256:
            frames.append(msg)
            msg = self.bus.recv(0.0)
        if msg is not None:
            frames.append(msg)
        return [frames] if frames else []

    def send(self, frames: list[can.Message]) -> None:
        for msg in frames:
            send_with_retry(self.bus, msg, attempts=10000)

    def close(self) -> None:
        self.bus.shutdown()


class CanProxy:
    """The proxy: host end (UDP) <-> device end (UDP or a python-can Bus), in
    a thread of its own (start(), stop()) or in the foreground (serve())."""

    def __init__(self, mode: ProxyMode, host_end: UdpEnd, device_end: UdpEnd | CanBusEnd):
        self.mode = mode
        self.host_end, self.device_end = host_end, device_end
        rng = random.Random(mode.seed)
        self.wire = WireWatch(device_end)
        self.to_device = Direction(mode, self.wire, rng, "to device")
        self.to_host = Direction(mode, host_end, rng, "to host")
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @classmethod
    def udp(cls, mode: ProxyMode, host: tuple[str, int], device: tuple[str, int]) -> CanProxy:
        """Both ends UDP on ephemeral ports of the host's and the device's address:
        the host sends to .host_port, the device to .device_port."""
        return cls(mode, UdpEnd((host[0], 0), host), UdpEnd((device[0], 0), device))

    @property
    def host_port(self) -> int:
        return self.host_end.port

    @property
    def device_port(self) -> int:
        if not isinstance(self.device_end, UdpEnd):
            raise ValueError("the proxy's device end is a CAN bus: it has no UDP port")
        return self.device_end.port

    def stats(self) -> dict:
        out = {"wire to device": self.wire.stats()}
        for d in (self.to_device, self.to_host):
            out[d.name] = {"frames_in": d.frames_in, "frames_out": d.frames_out, "datagrams_out": d.datagrams_out,
                           "duplicated": d.duplicated, "foreign_added": d.foreign_added,
                           "leftovers": d.batcher.leftovers if d.batcher else 0}
        return out

    def serve(self) -> None:
        sel = selectors.DefaultSelector()
        sel.register(self.host_end.fileno(), selectors.EVENT_READ, (self.host_end, self.to_device))
        sel.register(self.device_end.fileno(), selectors.EVENT_READ, (self.device_end, self.to_host))
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                events = [t for t in (self.to_device.next_event(), self.to_host.next_event()) if t is not None]
                timeout = 0.05 if not events else max(0.0, min(min(events) - now, 0.05))
                for key, _ in sel.select(timeout):
                    end, direction = key.data
                    now = time.monotonic()
                    for frames in end.receive():
                        direction.arrive(frames, now)
                now = time.monotonic()
                self.to_device.run_due(now)
                self.to_host.run_due(now)
        finally:
            sel.close()

    def start(self) -> CanProxy:
        self._thread = threading.Thread(target=self.serve, name=f"can-proxy-{self.mode.name}", daemon=True)
        self._thread.start()
        return self

    def request_stop(self) -> None:
        """Ends serve() within its 50 ms turn (safe from a signal handler)."""
        self._stop.set()

    def stop(self) -> None:
        self.request_stop()
        if self._thread is not None:
            self._thread.join(timeout=5)
        self.host_end.close()
        self.device_end.close()


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    return host, int(port)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rins.link.can_proxy", description=__doc__.partition("\n\n")[0])
    p.add_argument("--mode", default="cannelloni", choices=sorted(MODES))
    p.add_argument("--host", required=True, help="the HIL host's UDP address HOST:PORT (frames to the host go there)")
    p.add_argument("--listen", required=True, help="our UDP address for the host, HOST:PORT (the host sends there)")
    p.add_argument("--device", required=True,
                   help="udp:HOST:PORT:LOCALPORT (the device at HOST:PORT sends to LOCALPORT) or socketcan:IFNAME")
    p.add_argument("--timeout-us", type=int, help="cannelloni -t (buffer timeout, us)")
    p.add_argument("--race-frames", type=int, help="frames queued between a fire and the datagram (model parameter)")
    a = p.parse_args(argv)
    mode = mode_named(a.mode)
    if a.timeout_us:
        mode = replace(mode, buffer_timeout_us=a.timeout_us)
    if a.race_frames is not None:
        mode = replace(mode, race_frames=a.race_frames)
    host_end = UdpEnd(_address(a.listen), _address(a.host))
    kind, _, rest = a.device.partition(":")
    device_end: UdpEnd | CanBusEnd
    if kind == "socketcan":
        device_end = CanBusEnd(can.Bus(interface="socketcan", channel=rest, fd=True, ignore_config=True))
    else:
        host, port, local = rest.rsplit(":", 2)
        device_end = UdpEnd((host, int(local)), (host, int(port)))
    proxy = CanProxy(mode, host_end, device_end)
    signal.signal(signal.SIGTERM, lambda *_: proxy.request_stop())
    print(f"can_proxy: {mode.name}: host {a.host} <-> {a.listen} | device {a.device}", file=sys.stderr, flush=True)
    try:
        proxy.serve()
    except KeyboardInterrupt:
        pass
    finally:
        proxy.stop()
        print(f"can_proxy stats: {json.dumps(proxy.stats())}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
