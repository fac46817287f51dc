"""Hardware-in-the-loop on a virtual target: `rins hil`.

The firmware (build/rins-fw) runs as its own process and meets the
simulated IMU and turntable on a CAN bus — SocketCAN (vcan0) or CAN over
UDP in cannelloni's format on 127.0.0.1 — always through a python-can Bus.
Its telemetry goes to a MAVLink monitor (pymavlink).

Lock-step (docs/can.md): the simulator sends TT_ENCODER(k), IMU_SAMPLE(k)
and never has more than `window` samples unacknowledged, so nothing is
dropped at any speed; `speed` 1 paces by the wall clock, 0 (default) runs
as fast as the two processes go.  The turntable obeys the firmware's
TT_COMMAND: a command issued while processing sample k acts from step
k + latency (the initial command, issued before the first sample, from
step 1).  A fixed latency in steps keeps a run repeatable bit for bit
whatever the scheduling of the processes: the simulator generates a block
of samples only when every command that can act on it is in, which
`latency >= block + window + 1` guarantees without ever stalling.

Faults (`inject`) are made on the simulator side and must be detected on
the firmware side (FW_STATUS counters, FW_ACK fault bits, SYS_STATUS and
STATUSTEXT in MAVLink); docs/hil.md lists them.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import subprocess
import tempfile
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path

import can
import numpy as np

from .. import core
from ..sil import nav_config
from ..sim import scenario as sc
from ..sim import earth
from ..sim.rotations import attitude_error_n, dcm_b_n_from_euler
from ..sim.simulation import Simulation
from ..sim.turntable import (Command, CommandFollower, SchemePlan, TurntableState, encoder_counts)
from . import dbc
from .mavlink_monitor import MavlinkMonitor

REPO = Path(__file__).resolve().parents[2]
FIRMWARE = REPO / "build" / "rins-fw"

ID = {name: dbc.codec().frame_id(name) for name in dbc.codec().names()}
RUN_START, RUN_END = 1, 2


# ------------------------------------------------------------ configuration


@dataclass
class Injection:
    kind: str
    at: int  # sample number
    count: int = 1
    seconds: float = 0.0


INJECTION_KINDS = {
    "drop-imu": "IMU_SAMPLE frames not sent (N at sample K): a sequence gap",
    "duplicate-imu": "IMU_SAMPLE(K) sent twice",
    "reorder-imu": "IMU_SAMPLE(K+1) sent before IMU_SAMPLE(K)",
    "late-imu": "a pause of S seconds (wall) before sample K: a timeout",
    "stale-encoder": "TT_ENCODER frames not sent (N from sample K)",
    "jump-encoder": "TT_ENCODER(K) one radian off",
    "unknown-frame": "a frame with an identifier the DBC does not have, at sample K",
    "malformed-frame": "an IMU_SAMPLE identifier with 8 bytes, at sample K",
}


def parse_injection(text: str) -> Injection:
    """KIND[:N or :SECONDS][@K], e.g. drop-imu:3@1000, late-imu:0.5@2000, jump-encoder@500."""
    kind, _, at = text.partition("@")
    kind, _, amount = kind.partition(":")
    if kind not in INJECTION_KINDS:
        raise ValueError(f"--inject {text!r}: unknown fault; allowed: {', '.join(INJECTION_KINDS)}")
    try:
        k = int(at) if at else 1000
        if kind == "late-imu":
            inj = Injection(kind, k, 1, float(amount) if amount else 1.5)
        else:
            inj = Injection(kind, k, int(amount) if amount else 1)
    except ValueError:
        raise ValueError(f"--inject {text!r}: expected KIND[:N][@K] with integers (seconds for late-imu)") from None
    if inj.at < 2 or inj.count < 1 or inj.count > 100000:
        raise ValueError(f"--inject {text!r}: K must be >= 2 and N in [1, 100000]")
    return inj


@dataclass
class HilOptions:
    can: str = "udp"  # "udp" or "socketcan:IFNAME"
    window: int | None = None  # default: 128 over UDP; 32 over SocketCAN (vcan's socket queues are short)
    block: int = 128
    latency: int | None = None  # steps; default block + window + 1
    speed: float = 0.0  # 0: as fast as possible; 1: real time
    mavlink: str = "udpin:127.0.0.1:0"  # where the monitor listens (and the firmware sends)
    injections: list[Injection] = field(default_factory=list)
    out: Path | None = None
    can_log: bool = True
    imu_timeout_s: float = 0.3
    firmware: Path = FIRMWARE
    progress: object = None  # callable(n_steps)
    ack_timeout_s: float = 10.0


# ----------------------------------------------------- the turntable in HIL


class CommandSchedule:
    """The HIL turntable's per-step accelerations: firmware commands applied at
    fixed steps by a CommandFollower (the same planner as the SIL schemes)."""

    def __init__(self, scenario: sc.Scenario, latency: int):
        self.step_s = scenario.step_s
        self.latency = latency
        self.initial_angle_rad = SchemePlan(scenario.turntable, self.step_s).initial_angle_rad
        self._state = TurntableState(self.initial_angle_rad, 0.0)
        self.follower = CommandFollower(scenario.turntable, self.step_s, self._state)
        self._pending: dict[int, list[Command]] = {}
        self._computed: deque[float] = deque()
        self._computed_first = 1
        self._next = 1
        self.applied: list[tuple[int, Command]] = []
        self.known_through = 0  # every command acting at a step <= this is in
        self._initial_seen = False

    @property
    def has_initial_command(self) -> bool:
        """The firmware's start-up command (issued at step 0) is in."""
        return self._initial_seen

    def add(self, issued_at: int, command: Command) -> int:
        if issued_at == 0:
            self._initial_seen = True
        step = 1 if issued_at == 0 else issued_at + self.latency
        if step < self._next:
            raise RuntimeError(f"turntable command issued at step {issued_at} arrived too late (step {step} generated)")
        self._pending.setdefault(step, []).append(command)
        return step

    def _advance_one(self) -> float:
        s = self._next
        for cmd in self._pending.pop(s, []):
            self.follower.command(cmd)
            self.applied.append((s, cmd))
        a = float(self.follower.accelerations(1)[0])
        # the follower plans from the state the table has now: integrate it the
        # way propagate() does (omega + a T), so plans match the SIL bit for bit
        omega = self._state.omega_rad_s
        self._state.theta_rad = float(self._state.theta_rad) + omega * self.step_s + 0.5 * a * self.step_s * self.step_s
        self._state.omega_rad_s = omega + a * self.step_s
        self._next += 1
        return a

    def accelerations(self, first: int, n: int) -> np.ndarray:
        while self._computed_first < first and self._computed:
            self._computed.popleft()
            self._computed_first += 1
        while self._next < first + n:
            if self._next > self.known_through:
                raise RuntimeError("turntable accelerations asked for before the commands that act on them are known")
            if not self.follower.busy and not self._pending:
                # nothing to do until first + n: a run of zeros, in one go
                count = first + n - self._next
                self._computed.extend([0.0] * count)
                self._next += count
                break
            self._computed.append(self._advance_one())
        offset = first - self._computed_first
        return np.array([self._computed[offset + i] for i in range(n)])


# ------------------------------------------------------------- set-up files


def _fmt(x: float) -> str:
    return repr(float(x))


def firmware_config_text(scenario: sc.Scenario, initial_encoder_rad: float, imu_timeout_s: float) -> str:
    """The firmware's key = value configuration for a scenario (fw_config.h):
    the same nav_config() the SIL run uses, every double exact (repr)."""
    cfg = nav_config(scenario, initial_encoder_rad)
    lines = [f"# rins-fw configuration for scenario '{scenario.name}' (written by rins hil)"]
    lines.append(f"step_s = {_fmt(cfg.step_s)}")
    for name in ("gyro", "accel"):
        t = getattr(cfg, name)
        lines.append(f"{name}.alpha_rad = " + ", ".join(_fmt(x) for x in t.alpha_rad))
        lines.append(f"{name}.beta_rad = " + ", ".join(_fmt(x) for x in t.beta_rad))
        lines.append(f"{name}.model = " + ("physical" if t.model == core.INSTALLATION_PHYSICAL else "paper"))
        lines.append(f"{name}.lsb = " + ", ".join(_fmt(x) for x in t.lsb))
        lines.append(f"{name}.scale_factor_error = " + ", ".join(_fmt(x) for x in t.scale_factor_error))
        lines.append(f"{name}.misalignment_rad = " + ", ".join(_fmt(t.misalignment_rad[i][j]) for i in range(3) for j in range(3)))
        lines.append(f"{name}.bias = " + ", ".join(_fmt(x) for x in t.bias))
    for key in ("latitude_rad", "longitude_rad", "height_m", "roll_rad", "pitch_rad", "yaw_rad", "encoder_angle_rad",
                "encoder_delay_s"):
        lines.append(f"{key} = {_fmt(getattr(cfg, key))}")
    lines.append("velocity_enu_mps = " + ", ".join(_fmt(x) for x in cfg.velocity_enu_mps))
    lines.append("vertical_mode = " + ("hold" if cfg.vertical_mode == core.VERTICAL_HOLD else "free"))
    t = scenario.turntable
    lines.append(f"rotation.scheme = {t.scheme}")
    lines.append(f"rotation.rate_rad_s = {_fmt(t.rate_rad_s if t.rate_rad_s else 0.1)}")
    lines.append(f"rotation.turns_per_reversal = {t.turns_per_reversal}")
    lines.append("rotation.positions_rad = " + ", ".join(_fmt(x) for x in t.positions_rad))
    lines.append(f"rotation.dwell_s = {_fmt(t.dwell_s)}")
    lines.append(f"link.imu_timeout_s = {_fmt(imu_timeout_s)}")
    return "\n".join(lines) + "\n"


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_bus(spec: str, firmware_port: int | None = None) -> tuple[can.BusABC, str]:
    """The host's python-can Bus and the firmware's --can spec for it."""
    if spec == "udp":
        bus = can.Bus(interface="cannelloni", channel="127.0.0.1:0", remote=f"127.0.0.1:{firmware_port}", fd=True,
                      ignore_config=True)
        return bus, f"udp:127.0.0.1:{firmware_port}:{bus.local_port}"
    if spec.startswith("socketcan:"):
        channel = spec.split(":", 1)[1]
        bus = can.Bus(interface="socketcan", channel=channel, fd=True, ignore_config=True)
        return bus, spec
    raise ValueError(f"--can {spec!r}: expected 'udp' or 'socketcan:IFNAME'")


# ----------------------------------------------------------------- the run


@dataclass
class HilResult:
    scenario: str
    transport: str
    samples: int
    wall_s: float
    realtime_factor: float
    host: dict
    firmware: dict
    lost: int
    telemetry_messages: int
    telemetry_lost: int
    statustext: list[str]
    nav_errors: dict
    commands: list
    files: dict

    def summary(self) -> dict:
        return self.__dict__.copy()


class _Sender:
    """Frames to the bus, batched into datagrams where the transport can.

    Frames are kept as (identifier, payload) and handed to the cannelloni
    Bus's raw batch path in one go; can.Message objects are only made for a
    transport without it (SocketCAN) and for the CAN log."""

    def __init__(self, bus: can.BusABC, logger: can.Listener | None):
        self.bus = bus
        self.logger = logger
        self.batch: list[tuple[int, bytes]] = []
        self.sent: dict[int, int] = {}
        self.raw_capable = hasattr(bus, "send_raw_batch")

    def add(self, name_or_id, data: bytes, arbitration_id: int | None = None) -> None:
        fid = arbitration_id if arbitration_id is not None else ID[name_or_id]
        self.batch.append((fid, data))

    @property
    def frames_sent(self) -> int:
        return sum(self.sent.values())

    def flush(self) -> None:
        if not self.batch:
            return
        for fid, _ in self.batch:
            self.sent[fid] = self.sent.get(fid, 0) + 1
        if self.raw_capable:
            self.bus.send_raw_batch(self.batch)
        else:
            for fid, data in self.batch:
                self._send_with_retry(_message(fid, data))
        if self.logger is not None:
            now = time.time()
            for fid, data in self.batch:
                msg = _message(fid, data)
                msg.timestamp = now
                msg.is_rx = False
                msg.channel = "rins"
                self.logger(msg)
        self.batch = []

    def _send_with_retry(self, msg: can.Message) -> None:
        # vcan drops when queues are full, and SocketCAN send raises at once on
        # ENOBUFS: back off and retry instead of losing the frame.
        for attempt in range(2000):
            try:
                self.bus.send(msg, timeout=0.1)
                return
            except can.CanOperationError:
                time.sleep(0.0005 * min(attempt + 1, 20))
        raise RuntimeError("CAN transmit kept failing (queue full for seconds)")


def _message(fid: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=fid, data=data, is_fd=True, bitrate_switch=True, is_extended_id=False)


_NUMPY_CODES = {"B": "u1", "b": "i1", "H": "<u2", "h": "<i2", "I": "<u4", "i": "<i4", "Q": "<u8", "q": "<i8",
                "f": "<f4", "d": "<f8"}


def numpy_dtype(message: str) -> np.dtype:
    """A numpy record type with the byte layout the DBC gives the message (from
    the fast codec's struct format, itself derived from the DBC), so a whole
    block of frames packs in one numpy operation."""
    fmt = dbc.codec().struct_format(message)
    assert fmt[0] == "<"
    fields = []
    offset = 0
    count = ""
    names = iter(dbc.codec().signal_names(message))
    for ch in fmt[1:]:
        if ch.isdigit():
            count += ch
            continue
        k = int(count) if count else 1
        count = ""
        if ch == "x":
            offset += k
            continue
        for _ in range(k):
            dt = np.dtype(_NUMPY_CODES[ch])
            fields.append((next(names), dt, offset))
            offset += dt.itemsize
    return np.dtype({"names": [f[0] for f in fields], "formats": [f[1] for f in fields],
                     "offsets": [f[2] for f in fields], "itemsize": dbc.codec().length(message)})


_IMU_DTYPE = numpy_dtype("IMU_SAMPLE")
_ENCODER_RATE_SCALE = dbc.database().get_message_by_name("TT_ENCODER").get_signal_by_name("rate").scale
_ENCODER_DTYPE = numpy_dtype("TT_ENCODER")


def block_frames(chunk, first_seq: int) -> tuple[list[bytes], list[bytes]]:
    """IMU_SAMPLE and TT_ENCODER payloads of every sample of a chunk."""
    n = chunk.n
    seq = np.arange(first_seq, first_seq + n, dtype=np.uint32)
    imu = np.zeros(n, dtype=_IMU_DTYPE)
    imu["seq"] = seq
    for j, name in enumerate(("dtheta_1", "dtheta_2", "dtheta_3")):
        imu[name] = chunk.gyro_counts[:, j]
    for j, name in enumerate(("dv_1", "dv_2", "dv_3")):
        imu[name] = chunk.accel_counts[:, j]
    enc = np.zeros(n, dtype=_ENCODER_DTYPE)
    enc["seq"] = seq
    enc["angle"] = encoder_counts(chunk.encoder_rad)
    enc["rate"] = np.clip(np.round(chunk.table_rate_rad_s / _ENCODER_RATE_SCALE), -32768, 32767)
    imu_blob = imu.tobytes()
    enc_blob = enc.tobytes()
    a = _IMU_DTYPE.itemsize
    b = _ENCODER_DTYPE.itemsize
    return ([imu_blob[i * a:(i + 1) * a] for i in range(n)], [enc_blob[i * b:(i + 1) * b] for i in range(n)])


def _jumped(frame: bytes, codec) -> bytes:
    """The same encoder reading one radian off (fault injection)."""
    seq, angle, rate, status = codec.unpack_raw(ID["TT_ENCODER"], frame)
    return codec.pack_raw("TT_ENCODER", seq, (angle + int(2**32 / (2 * math.pi))) % 2**32, rate, status)


def run_hil(scenario: sc.Scenario, options: HilOptions) -> HilResult:
    s = scenario
    o = replace(options, window=options.window or (32 if options.can.startswith("socketcan") else 128))
    latency = o.latency if o.latency is not None else o.block + o.window + 1
    if latency < o.block + o.window + 1:
        raise ValueError(f"latency {latency} steps is below block + window + 1 = {o.block + o.window + 1}")
    if not o.firmware.exists():
        raise FileNotFoundError(f"{o.firmware} not found: run 'make all'")
    out_dir = o.out
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)

    if s.turntable.encoder_delay_s < 0:
        raise ValueError("HIL needs turntable.encoder_delay >= 0 (a reading latched after the first sample "
                         "would depend on the firmware's first command before it is known)")
    schedule = CommandSchedule(s, latency)
    sim = Simulation(s, chunk_steps=o.block, turntable_source=schedule)
    config_text = firmware_config_text(s, sim.initial_encoder_rad, o.imu_timeout_s)
    if out_dir is not None:
        config_path = out_dir / "rins-fw.conf"
        config_path.write_text(config_text)
    else:
        handle_, name = tempfile.mkstemp(prefix="rins-fw-", suffix=".conf")
        with os.fdopen(handle_, "w") as f:
            f.write(config_text)
        config_path = Path(name)

    monitor = MavlinkMonitor(o.mavlink)
    fw_port = _free_udp_port() if o.can == "udp" else None
    try:
        bus, fw_can = open_bus(o.can, fw_port)
    except Exception:
        monitor.close()
        if out_dir is None:
            config_path.unlink(missing_ok=True)
        raise
    logger = can.Logger(str(out_dir / "can.log")) if (out_dir is not None and o.can_log) else None
    fw_cmd = [str(o.firmware), "--config", str(config_path), "--can", fw_can,
              "--mavlink", f"udp:127.0.0.1:{monitor.port}", "--exit-on-end", "--quiet"]
    firmware = subprocess.Popen(fw_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sender = _Sender(bus, logger)
    host = {"frames_sent": 0, "frames_received": 0, "acks": 0, "duplicate_acks": 0, "out_of_order_acks": 0,
            "tt_commands": 0, "unknown_frames": 0, "malformed_frames": 0, "status_frames": 0,
            "injected": [f"{i.kind}:{i.count}@{i.at}" for i in o.injections]}
    fw_status: dict = {}
    fw_status2: dict = {}
    faults_seen = 0
    last_ack = 0
    codec = dbc.codec()
    ids = ID

    def handle(msg: can.Message) -> None:
        nonlocal last_ack, faults_seen
        host["frames_received"] += 1
        if logger is not None:
            msg.channel = "rins"
            logger(msg)
        try:
            values = codec.unpack_raw(msg.arbitration_id, msg.data)
        except dbc.UnknownFrame:
            host["unknown_frames"] += 1
            return
        except dbc.MalformedFrame:
            host["malformed_frames"] += 1
            return
        fid = msg.arbitration_id
        if fid == ids["FW_ACK"]:
            seq, _health, faults = values
            faults_seen |= faults
            host["acks"] += 1
            if seq == last_ack and seq != 0:
                host["duplicate_acks"] += 1
            elif seq < last_ack:
                host["out_of_order_acks"] += 1
            last_ack = max(last_ack, seq)
        elif fid == ids["TT_COMMAND"]:
            seq, mode, rate, angle = values
            if seq == 0 and schedule.has_initial_command:
                return  # the start-up command repeats until the first sample
            host["tt_commands"] += 1
            schedule.add(seq, Command(int(mode), float(rate), float(angle)))
        elif fid == ids["FW_STATUS"]:
            host["status_frames"] += 1
            fw_status.update(codec.decode(fid, msg.data))
        elif fid == ids["FW_STATUS2"]:
            host["status_frames"] += 1
            fw_status2.update(codec.decode(fid, msg.data))

    def pump(timeout: float) -> None:
        msg = bus.recv(timeout)
        while msg is not None:
            handle(msg)
            msg = bus.recv(0.0)

    n = s.n_steps
    injections = {}
    for inj in o.injections:
        injections.setdefault(inj.at, []).append(inj)
    drop_imu: set[int] = set()
    drop_encoder: set[int] = set()
    for inj in o.injections:
        if inj.kind == "drop-imu":
            drop_imu.update(range(inj.at, inj.at + inj.count))
        if inj.kind == "stale-encoder":
            drop_encoder.update(range(inj.at, inj.at + inj.count))
    jump_encoder = {i.at for i in o.injections if i.kind == "jump-encoder"}
    reorder_imu = {i.at for i in o.injections if i.kind == "reorder-imu"}
    duplicate_imu = {i.at for i in o.injections if i.kind == "duplicate-imu"}
    special = {i.at for i in o.injections if i.kind in ("late-imu", "unknown-frame", "malformed-frame")}
    id_imu, id_encoder = ids["IMU_SAMPLE"], ids["TT_ENCODER"]

    try:
        # Wait for the firmware's hello: TT_COMMAND(0) then FW_ACK(0).
        deadline = time.monotonic() + 10.0
        while not schedule.has_initial_command and time.monotonic() < deadline:
            if firmware.poll() is not None:
                raise RuntimeError(f"rins-fw exited at start: {firmware.stderr.read().strip()}")
            pump(0.05)
        if not schedule.has_initial_command:
            raise RuntimeError("rins-fw did not announce itself (no TT_COMMAND(0) within 10 s)")
        schedule.known_through = latency  # commands issued at steps <= 0 are in

        sender.add("HOST_CONTROL", codec.pack_raw("HOST_CONTROL", RUN_START, 0))
        t0 = time.monotonic()
        next_seq = 1
        chunk = None
        chunk_first = 1
        reorder_hold: list[tuple[int, bytes]] = []
        while next_seq <= n:
            # the window: at most `window` samples unacknowledged
            while next_seq - last_ack > o.window:
                sender.flush()
                before = last_ack
                pump(o.ack_timeout_s)
                if last_ack == before and next_seq - last_ack > o.window:
                    if firmware.poll() is not None:
                        raise RuntimeError(f"rins-fw exited: {firmware.stderr.read().strip()}")
                    if any(k in drop_imu for k in range(last_ack + 1, next_seq)):
                        # the last samples of the window were dropped on purpose:
                        # no ack can come for them; go on
                        break
                    raise RuntimeError(f"no acknowledgement for {o.ack_timeout_s} s (last acked {last_ack}, sent {next_seq - 1})")
            # commands acting up to step last_ack + latency are known now
            schedule.known_through = max(schedule.known_through, last_ack + latency)
            if chunk is None or next_seq >= chunk_first + chunk.n:
                chunk_first = next_seq
                chunk = sim.chunk(chunk_first, min(o.block, n - chunk_first + 1))
                imu_frames, enc_frames = block_frames(chunk, chunk_first)
            i = next_seq - chunk_first
            if next_seq in special:
                for inj in injections.get(next_seq, []):
                    if inj.kind == "late-imu":
                        sender.flush()
                        time.sleep(inj.seconds)
                    elif inj.kind == "unknown-frame":
                        sender.add(None, bytes(8), arbitration_id=0x7AB)
                    elif inj.kind == "malformed-frame":
                        sender.add(None, bytes(8), arbitration_id=ids["IMU_SAMPLE"])
            if o.speed > 0:
                due = t0 + (next_seq - 1) * s.step_s / o.speed
                delay = due - time.monotonic()
                if delay > 0:
                    sender.flush()
                    time.sleep(delay)
            if next_seq not in drop_encoder:
                enc_frame = enc_frames[i]
                if next_seq in jump_encoder:
                    enc_frame = _jumped(enc_frame, codec)
                sender.batch.append((id_encoder, enc_frame))
            if next_seq not in drop_imu:
                imu = imu_frames[i]
                if next_seq in reorder_imu:
                    reorder_hold.append(imu)
                else:
                    sender.batch.append((id_imu, imu))
                    for held in reorder_hold:
                        sender.batch.append((id_imu, held))
                    reorder_hold = []
                if next_seq in duplicate_imu:
                    sender.batch.append((id_imu, imu))
            if len(sender.batch) >= 48:
                sender.flush()
                pump(0.0)
            next_seq += 1
            if o.progress is not None and next_seq % 1000 == 0:
                o.progress(1000)
        sender.flush()
        # drain the acknowledgements of the last window
        deadline = time.monotonic() + o.ack_timeout_s
        while last_ack < n and time.monotonic() < deadline and not (n in drop_imu):
            pump(0.05)
        wall = time.monotonic() - t0
        sender.add("HOST_CONTROL", codec.pack_raw("HOST_CONTROL", RUN_END, n))
        sender.flush()
        deadline = time.monotonic() + 10.0
        while firmware.poll() is None and time.monotonic() < deadline:
            pump(0.05)
        pump(0.2)
    except BaseException:
        monitor.close()
        if out_dir is None:
            config_path.unlink(missing_ok=True)
        raise
    finally:
        if firmware.poll() is None:
            firmware.terminate()
            try:
                firmware.wait(timeout=5)
            except subprocess.TimeoutExpired:
                firmware.kill()
        bus.shutdown()
        if logger is not None:
            logger.stop()
    fw_stderr = firmware.stderr.read() if firmware.stderr else ""
    time.sleep(0.1)
    stream = monitor.parse()
    monitor.close()
    host["frames_sent"] = sender.frames_sent
    host["last_ack"] = last_ack
    host["frames_sent_by_id"] = {f"0x{k:03X}": v for k, v in sorted(sender.sent.items())}
    # samples the firmware must fill: the dropped ones, and each one sent after
    # its successor (reorder: filled when the successor arrives, then late)
    expected_drops = len(drop_imu) + len(reorder_imu)
    firmware_counters = {**fw_status, **fw_status2, "faults_seen": faults_seen, "exit_code": firmware.returncode,
                         "stderr": fw_stderr.strip()}
    lost = int(fw_status.get("imu_missing", 0)) - expected_drops
    transport_stats = getattr(bus, "stats", None)
    if transport_stats is not None:
        host["transport"] = {k: v for k, v in transport_stats.__dict__.items() if not k.startswith("_")}
    files = {}
    if out_dir is not None:
        files = write_outputs(out_dir, s, stream, sim)
        files["firmware_config"] = str(config_path)
        if logger is not None:
            files["can_log"] = str(out_dir / "can.log")
    else:
        config_path.unlink(missing_ok=True)
    result = HilResult(
        scenario=s.name, transport=o.can, samples=n, wall_s=wall,
        realtime_factor=(n * s.step_s / wall) if wall > 0 else float("inf"),
        host=host, firmware=firmware_counters, lost=lost,
        telemetry_messages=len(stream.messages), telemetry_lost=stream.lost, statustext=stream.texts(),
        nav_errors=nav_errors_from_telemetry(s, stream),
        commands=[{"step": k, "mode": c.mode, "rate_rad_s": c.rate_rad_s, "angle_rad": c.angle_rad} for k, c in schedule.applied],
        files=files,
    )
    result.stream = stream  # for tests: the parsed MAVLink messages
    return result


# ------------------------------------------------------------------- output


def nav_errors_from_telemetry(s: sc.Scenario, stream) -> dict:
    """Max navigation errors of what the firmware reported, against the truth."""
    from ..sim.trajectory import make_trajectory

    pos = stream.of_type("GLOBAL_POSITION_INT")
    if not pos:
        return {}
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
    t = np.array([m.time_boot_ms for m in pos]) / 1000.0
    truth = traj.state(t)
    lat = np.radians(np.array([m.lat for m in pos]) / 1e7)
    lon = np.radians(np.array([m.lon for m in pos]) / 1e7)
    err = earth.position_error_m(lat, lon, truth.height_m, truth.latitude_rad, truth.longitude_rad, truth.height_m)
    vel = np.stack([[m.vy / 100.0, m.vx / 100.0, -m.vz / 100.0] for m in pos]) - truth.velocity_enu
    att = stream.of_type("ATTITUDE")
    att_err = 0.0
    if att:
        ta = np.array([m.time_boot_ms for m in att]) / 1000.0
        tr = traj.state(ta)
        est = dcm_b_n_from_euler(np.array([m.roll for m in att]), np.array([m.pitch for m in att]), np.array([m.yaw for m in att]))
        att_err = float(np.max(np.linalg.norm(attitude_error_n(est, tr.c_b_n), axis=1)))
    return {
        "dPe_max_m": float(np.max(np.abs(err[:, 0]))),
        "dPn_max_m": float(np.max(np.abs(err[:, 1]))),
        "dVe_max_mps": float(np.max(np.abs(vel[:, 0]))),
        "dVn_max_mps": float(np.max(np.abs(vel[:, 1]))),
        "attitude_max_arcmin": att_err / (math.pi / 180 / 60),
    }


def write_outputs(out_dir: Path, s: sc.Scenario, stream, sim: Simulation) -> dict:
    from ..sim.trajectory import make_trajectory

    files = {}
    # telemetry CSV, one row per GLOBAL_POSITION_INT with the ATTITUDE of the same time
    att = {m.time_boot_ms: m for m in stream.of_type("ATTITUDE")}
    path = out_dir / "telemetry.csv"
    with open(path, "w") as f:
        f.write("time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg\n")
        for m in stream.of_type("GLOBAL_POSITION_INT"):
            a = att.get(m.time_boot_ms)
            rpy = (math.degrees(a.roll), math.degrees(a.pitch), math.degrees(a.yaw)) if a else (math.nan,) * 3
            f.write(f"{m.time_boot_ms / 1000:.3f},{m.lat / 1e7:.7f},{m.lon / 1e7:.7f},{m.alt / 1000:.3f},"
                    f"{m.vx / 100:.2f},{m.vy / 100:.2f},{m.vz / 100:.2f},{rpy[0]:.6f},{rpy[1]:.6f},{rpy[2]:.6f}\n")
    files["telemetry_csv"] = str(path)
    traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
    t = np.arange(0, int(s.duration_s) + 1, 1.0)
    tr = traj.state(t)
    path = out_dir / "truth.csv"
    with open(path, "w") as f:
        f.write("time_s,lat_deg,lon_deg,height_m,ve_mps,vn_mps,vu_mps,roll_deg,pitch_deg,yaw_deg\n")
        for i in range(t.size):
            f.write(f"{t[i]:.3f},{math.degrees(tr.latitude_rad[i]):.9f},{math.degrees(tr.longitude_rad[i]):.9f},"
                    f"{tr.height_m[i]:.4f},{tr.velocity_enu[i, 0]:.5f},{tr.velocity_enu[i, 1]:.5f},{tr.velocity_enu[i, 2]:.5f},"
                    f"{math.degrees(tr.roll_rad[i]):.6f},{math.degrees(tr.pitch_rad[i]):.6f},{math.degrees(tr.yaw_rad[i]):.6f}\n")
    files["truth_csv"] = str(path)
    return files


# ---------------------------------------------------------------------- CLI


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hil", help="the firmware as a virtual target on CAN, lock-step with the simulator")
    p.add_argument("scenario", type=Path)
    p.add_argument("--duration", help="override the scenario's duration, e.g. '10 min'")
    p.add_argument("--can", default="udp", help="'udp' (cannelloni on 127.0.0.1, default) or socketcan:IFNAME")
    p.add_argument("--window", type=int, default=None,
                   help="samples in flight before waiting for acks (default 128 over UDP, 32 over SocketCAN)")
    p.add_argument("--speed", type=float, default=0.0, help="1 = real time, 0 = as fast as possible (default)")
    p.add_argument("--mavlink", default="udpin:127.0.0.1:14550", help="where the MAVLink monitor listens (udpin:HOST:PORT)")
    p.add_argument("--inject", action="append", default=[], metavar="FAULT",
                   help="inject a fault: " + "; ".join(f"{k} ({v})" for k, v in INJECTION_KINDS.items()))
    p.add_argument("--out", type=Path, default=Path("out/hil"), help="CAN log, telemetry and truth CSV (default out/hil)")
    p.add_argument("--no-can-log", action="store_true", help="do not write the candump log")
    p.add_argument("--json", type=Path, help="write the summary as JSON")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run_cli)


def run_cli(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ..cli import load_scenario_or_exit

    s = load_scenario_or_exit(args.scenario, args.duration)
    try:
        injections = [parse_injection(x) for x in args.inject]
    except ValueError as exc:
        raise SystemExit(f"rins hil: {exc}")
    if args.window is not None and not 1 <= args.window <= 1000:
        raise SystemExit("rins hil: --window: allowed 1 .. 1000")
    if args.speed < 0 or args.speed > 1000:
        raise SystemExit("rins hil: --speed: allowed 0 (as fast as possible) .. 1000")
    with tqdm(total=s.n_steps, desc=f"HIL {s.name}", unit="sample", unit_scale=True, disable=args.no_progress,
              dynamic_ncols=True) as bar:
        opts = HilOptions(can=args.can, window=args.window, speed=args.speed, mavlink=args.mavlink,
                          injections=injections, out=args.out, can_log=not args.no_can_log, progress=bar.update)
        try:
            result = run_hil(s, opts)
        except (RuntimeError, FileNotFoundError, ValueError, OSError) as exc:
            raise SystemExit(f"rins hil: {exc}")
    summary = result.summary()
    summary.pop("stream", None)
    fw = result.firmware
    print(f"{s.name}: {result.samples} samples over {result.transport} in {result.wall_s:.2f} s "
          f"({result.realtime_factor:.0f}x real time); MAVLink: {result.telemetry_messages} messages, "
          f"{result.telemetry_lost} lost")
    print(f"  frames: host sent {result.host['frames_sent']}, received {result.host['frames_received']}; "
          f"lost {result.lost}; firmware: IMU received {fw.get('imu_received')}, missing {fw.get('imu_missing')}, "
          f"duplicate {fw.get('imu_duplicate')}, out of order {fw.get('imu_out_of_order')}, "
          f"timeouts {fw.get('imu_timeouts')}, encoder stale {fw.get('encoder_stale')}, jumps {fw.get('encoder_jump')}, "
          f"unknown {fw.get('unknown_frames')}, malformed {fw.get('malformed_frames')}")
    if result.nav_errors:
        e = result.nav_errors
        print(f"  navigation vs truth: max |dPe| {e['dPe_max_m']:.2f} m, max |dPn| {e['dPn_max_m']:.2f} m, "
              f"max |dVe| {e['dVe_max_mps']:.4f} m/s, max |dVn| {e['dVn_max_mps']:.4f} m/s")
    for text in result.statustext:
        print(f"  STATUSTEXT: {text}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return 0 if result.lost == 0 else 1
