"""One HIL run as an object: start the firmware, wait for its hello, stream
the samples in lock-step, end the run, collect the results.

Lock-step (docs/can.md): the simulator sends TT_ENCODER(k), IMU_SAMPLE(k)
and never has more than `window` samples unacknowledged, so nothing is
dropped at any speed; `speed` 1 paces by the wall clock, 0 (default) runs
as fast as the two processes go.  The simulator generates a block of
samples only when every turntable command that can act on it is in, which
`latency >= block + window + 1` guarantees without ever stalling.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import can

from ...sim import scenario as sc
from ...sim.simulation import Simulation
from ...sim.turntable import Command
from .. import dbc
from ..mavlink_monitor import MavlinkMonitor
from ..signing import read_key_file
from .bus import Sender, free_udp_port, open_bus
from .config import firmware_config_text
from .errors import HilError
from .frames import ID, RUN_END, RUN_START, block_frames, jumped_encoder_frame
from .injections import Injection, InjectionPlan, check_injections, spec_of
from .outputs import alignment_from_telemetry, nav_errors_from_telemetry, write_outputs
from .schedule import CommandSchedule

REPO = Path(__file__).resolve().parents[3]
FIRMWARE = REPO / "build" / "rins-fw"
HELLO_TIMEOUT_S = 10.0  # for TT_COMMAND(0) at start, and for the firmware's exit at the end


@dataclass
class HilOptions:
    can: str = "udp"  # "udp" or "socketcan:IFNAME"
    window: int | None = None  # default: 128 over UDP; 32 over SocketCAN (vcan's socket queues are short)
    block: int = 128
    latency: int | None = None  # steps; default block + window + 1
    speed: float = 0.0  # 0: as fast as possible; 1: real time
    mavlink: str = "udpin:127.0.0.1:0"  # where the monitor listens (and the firmware sends)
    gcs: str | None = None  # udp:HOST:PORT of a ground station: the stream forwarded there, its messages back
    mavlink_key: Path | None = None  # MAVLink 2 signing key file for both sides (host/link/signing.py)
    on_start: object = None  # callable(addresses: dict) once the firmware has announced itself
    injections: list[Injection] = field(default_factory=list)
    out: Path | None = None
    can_log: bool = True
    imu_timeout_s: float = 0.3
    firmware: Path = FIRMWARE
    progress: object = None  # callable(n_steps)
    ack_timeout_s: float = 10.0
    target: str = "linux"  # "linux" (build/rins-fw) or "mcu" (QEMU mps2-an500, SLCAN: host/link/targets/mcu.py)
    mcu_icount: bool = True  # mcu: QEMU -icount shift=0, the board's clock counts instructions


def default_window(can_spec: str, target: str = "linux") -> int:
    if target == "mcu":  # what the board's SLCAN receive buffer holds (host/link/slcan.py)
        from ..slcan import max_window

        return min(128, max_window())
    return 32 if can_spec.startswith("socketcan") else 128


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
    mavlink: dict = field(default_factory=dict)  # addresses, forwarding, signing counts
    alignment: dict = field(default_factory=dict)  # self-aligned runs: outputs.alignment_from_telemetry

    def summary(self) -> dict:
        return self.__dict__.copy()


class HilRun:
    """The firmware (build/rins-fw) as its own process, the simulated IMU and
    turntable on a python-can Bus, the telemetry into a MAVLink monitor."""

    def __init__(self, scenario: sc.Scenario, options: HilOptions):
        o = replace(options, window=options.window or default_window(options.can, options.target))
        self.latency = o.latency if o.latency is not None else o.block + o.window + 1
        if self.latency < o.block + o.window + 1:
            raise ValueError(f"latency {self.latency} steps is below block + window + 1 = {o.block + o.window + 1}")
        if o.target == "mcu":
            from ..targets.mcu import qemu_available

            missing = qemu_available()
            if missing is not None:
                raise FileNotFoundError(missing)
        elif not o.firmware.exists():
            raise FileNotFoundError(f"{o.firmware} not found: run 'make all'")
        if scenario.turntable.encoder_delay_s < 0:
            raise ValueError("HIL needs turntable.encoder_delay >= 0 (a reading latched after the first sample "
                             "would depend on the firmware's first command before it is known)")
        check_injections(o.injections, scenario.n_steps)
        self.s, self.o = scenario, o
        self.plan = InjectionPlan(o.injections)
        self.schedule = CommandSchedule(scenario, self.latency)
        self.sim = Simulation(scenario, chunk_steps=o.block, turntable_source=self.schedule)
        # before anything starts: a field the firmware's file cannot carry is refused here (ValueError)
        self.config_text = firmware_config_text(scenario, self.sim.initial_encoder_rad, o.imu_timeout_s)
        self.codec = dbc.codec()
        self.host = {"frames_sent": 0, "frames_received": 0, "acks": 0, "duplicate_acks": 0, "out_of_order_acks": 0,
                     "tt_commands": 0, "unknown_frames": 0, "malformed_frames": 0, "status_frames": 0,
                     "injected": [spec_of(i) for i in o.injections]}
        self.fw_status: dict = {}
        self.fw_status2: dict = {}
        self.faults_seen = 0
        self.last_ack = 0
        self.wall_s = 0.0
        self.monitor: MavlinkMonitor | None = None
        self.bus: can.BusABC | None = None
        self.logger: can.Listener | None = None
        self.firmware: subprocess.Popen | None = None
        self.device = None  # the target's device (--target mcu), which owns bus, monitor and process
        self.config_path: Path | None = None
        self.sender: Sender | None = None
        self.progress = o.progress
        self.key = read_key_file(o.mavlink_key) if o.mavlink_key is not None else None

    # ------------------------------------------------------------ the run

    def run(self, progress=None) -> HilResult:
        """The whole run; progress(n) (default: the options') is told of every
        1000 samples sent."""
        if progress is not None:
            self.progress = progress
        try:
            self.start_firmware()
            self.wait_for_hello()
            self._announce()
            self.stream_samples()
            self.end_run()
        except BaseException:
            self._discard()
            raise
        finally:
            self._stop_firmware()
        return self.collect_results()

    def start_firmware(self) -> None:
        """Opens the monitor and the bus, writes the configuration, starts rins-fw."""
        o = self.o
        if o.target == "mcu":
            self._start_device()
            return
        self.monitor = MavlinkMonitor(o.mavlink, gcs=o.gcs, key=self.key)
        fw_port = free_udp_port() if o.can == "udp" else None
        self.bus, fw_can = open_bus(o.can, fw_port)
        if o.out is not None:
            o.out.mkdir(parents=True, exist_ok=True)
        self.config_path = self._write_config()
        self.logger = can.Logger(str(o.out / "can.log")) if (o.out is not None and o.can_log) else None
        self.sender = Sender(self.bus, self.logger)
        cmd = [str(o.firmware), "--config", str(self.config_path), "--can", fw_can,
               "--mavlink", f"udp:127.0.0.1:{self.monitor.port}", "--exit-on-end", "--quiet"]
        if o.mavlink_key is not None:
            cmd += ["--mavlink-key", str(o.mavlink_key)]
        self.firmware = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def _start_device(self) -> None:
        """--target mcu: the board in QEMU provides the bus (SLCAN), the MAVLink
        monitor and the supervised process (host/link/targets/mcu.py)."""
        from ..targets.mcu import McuDevice

        o = self.o
        if o.out is not None:
            o.out.mkdir(parents=True, exist_ok=True)
        self.config_path = self._write_config()
        self.device = McuDevice(self.config_path.read_text(), icount=o.mcu_icount,
                                console_log=(o.out / "console.log") if o.out is not None else None)
        self.device.open()
        self.bus, self.monitor, self.firmware = self.device.bus, self.device.monitor, self.device.process
        self.logger = can.Logger(str(o.out / "can.log")) if (o.out is not None and o.can_log) else None
        self.sender = Sender(self.bus, self.logger)

    def _write_config(self) -> Path:
        text = self.config_text
        if self.o.out is not None:
            path = self.o.out / "rins-fw.conf"
            path.write_text(text)
            return path
        handle, name = tempfile.mkstemp(prefix="rins-fw-", suffix=".conf")
        with os.fdopen(handle, "w") as f:
            f.write(text)
        return Path(name)

    def _announce(self) -> None:
        """Tells on_start every MAVLink address in use (the firmware's once it has sent)."""
        self.monitor.wait_for_firmware(timeout=2.0)
        if self.o.on_start is not None:
            self.o.on_start(self.monitor.addresses())

    def wait_for_hello(self) -> None:
        """The firmware's hello: TT_COMMAND(0) (then FW_ACK(0))."""
        deadline = time.monotonic() + HELLO_TIMEOUT_S
        while not self.schedule.has_initial_command and time.monotonic() < deadline:
            if self.firmware.poll() is not None:
                raise HilError(f"rins-fw exited at start: {self.firmware.stderr.read().strip()}")
            self.pump(0.05)
        if not self.schedule.has_initial_command:
            raise HilError(f"rins-fw did not announce itself (no TT_COMMAND(0) within {HELLO_TIMEOUT_S:g} s)")
        self.schedule.known_through = self.latency  # commands issued at steps <= 0 are in

    def stream_samples(self) -> None:
        """Every sample, in lock-step with the firmware's acknowledgements.  The
        loop runs once a sample at hundreds of kHz: what it reads is in locals,
        and a sample no fault touches takes the short way."""
        o, plan, sender, schedule = self.o, self.plan, self.sender, self.schedule
        id_imu, id_encoder = ID["IMU_SAMPLE"], ID["TT_ENCODER"]
        sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", RUN_START, 0))
        self.t0 = time.monotonic()
        self._reorder_hold: list[bytes] = []
        n, window, latency, progress = self.s.n_steps, o.window, self.latency, self.progress
        block_first = block_end = 1  # samples [block_first, block_end) are simulated
        seq = 1
        while seq <= n:
            if seq - self.last_ack > window:
                self._wait_for_window(seq)
            # commands acting up to step last_ack + latency are known now
            schedule.known_through = max(schedule.known_through, self.last_ack + latency)
            if seq >= block_end:
                imu_frames, encoder_frames = self._simulate_block(seq)
                block_first, block_end = seq, seq + len(imu_frames)
            i = seq - block_first
            if seq in plan.touched or self._reorder_hold:
                self._send_faulty_sample(seq, imu_frames[i], encoder_frames[i])
            else:
                if o.speed > 0:
                    self._pace(seq)
                batch = sender.batch
                batch.append((id_encoder, encoder_frames[i]))
                batch.append((id_imu, imu_frames[i]))
            if len(sender.batch) >= 48:
                sender.flush()
                self.pump(0.0)
            seq += 1
            if progress is not None and seq % 1000 == 0:
                progress(1000)
        sender.flush()

    def end_run(self) -> None:
        """Drains the last window's acknowledgements, sends RUN_END and waits for
        the firmware to exit."""
        n = self.s.n_steps
        deadline = time.monotonic() + self.o.ack_timeout_s
        while self.last_ack < n and time.monotonic() < deadline and n not in self.plan.drop_imu:
            self.pump(0.05)
        self.wall_s = time.monotonic() - self.t0
        self.sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", RUN_END, n))
        self.sender.flush()
        deadline = time.monotonic() + HELLO_TIMEOUT_S
        while self.firmware.poll() is None and time.monotonic() < deadline:
            self.pump(0.05)
        self.pump(0.2)

    def collect_results(self) -> HilResult:
        s, o = self.s, self.o
        fw_stderr = self.firmware.stderr.read() if self.firmware.stderr else ""
        time.sleep(0.1)
        stream = self.monitor.parse()
        self.monitor.close()
        self.host["frames_sent"] = self.sender.frames_sent
        self.host["last_ack"] = self.last_ack
        self.host["frames_sent_by_id"] = {f"0x{k:03X}": v for k, v in sorted(self.sender.sent.items())}
        firmware_counters = {**self.fw_status, **self.fw_status2, "faults_seen": self.faults_seen,
                             "exit_code": self.firmware.returncode, "stderr": fw_stderr.strip()}
        lost = int(self.fw_status.get("imu_missing", 0)) - self.plan.expected_missing
        transport_stats = getattr(self.bus, "stats", None)
        if transport_stats is not None:
            self.host["transport"] = {k: v for k, v in transport_stats.__dict__.items() if not k.startswith("_")}
        if self.device is not None:
            firmware_counters["board"] = self.device.report()
        result = HilResult(
            scenario=s.name, transport="slcan" if self.device is not None else o.can, samples=s.n_steps, wall_s=self.wall_s,
            realtime_factor=(s.n_steps * s.step_s / self.wall_s) if self.wall_s > 0 else float("inf"),
            host=self.host, firmware=firmware_counters, lost=lost,
            telemetry_messages=len(stream.messages), telemetry_lost=stream.lost, statustext=stream.texts(),
            nav_errors=nav_errors_from_telemetry(s, stream),
            commands=[{"step": k, "mode": c.mode, "rate_rad_s": c.rate_rad_s, "angle_rad": c.angle_rad}
                      for k, c in self.schedule.applied],
            files=self._files(stream),
            mavlink=self._mavlink_summary(stream),
        )
        result.alignment = alignment_from_telemetry(s, stream)
        result.stream = stream  # for tests: the parsed MAVLink messages
        return result

    def _mavlink_summary(self, stream) -> dict:
        summary = {"addresses": self.monitor.addresses(), "forwarded": dict(self.monitor.forwarded),
                   "out_of_order": stream.out_of_order}
        if self.key is not None:
            summary["signatures"] = stream.signatures
            summary["firmware_rejected"] = {"unsigned": stream.last_named_int("sig_unsign") or 0,
                                            "bad_signature": stream.last_named_int("sig_badsig") or 0}
        return summary

    def _files(self, stream) -> dict:
        out_dir = self.o.out
        if out_dir is None:
            self.config_path.unlink(missing_ok=True)
            return {}
        files = write_outputs(out_dir, self.s, stream)
        self.monitor.write_tlog(out_dir / "telemetry.tlog")
        files["tlog"] = str(out_dir / "telemetry.tlog")
        files["firmware_config"] = str(self.config_path)
        if self.logger is not None:
            files["can_log"] = str(out_dir / "can.log")
        return files

    def _discard(self) -> None:
        """After a failure: the monitor closed, a temporary configuration removed."""
        if self.monitor is not None:
            self.monitor.close()
        if self.o.out is None and self.config_path is not None:
            self.config_path.unlink(missing_ok=True)

    def _stop_firmware(self) -> None:
        if self.device is not None:  # bus, monitor and QEMU, in that order
            self.device.close()
            self.bus = None
        if self.firmware is not None and self.firmware.poll() is None:
            self.firmware.terminate()
            try:
                self.firmware.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.firmware.kill()
        if self.bus is not None:
            self.bus.shutdown()
        if self.logger is not None:
            self.logger.stop()

    # ------------------------------------------------------ sending side

    def _wait_for_window(self, seq: int) -> None:
        """At most `window` samples unacknowledged before sample seq goes out."""
        o = self.o
        deadline = time.monotonic() + o.ack_timeout_s
        while seq - self.last_ack > o.window:
            self.sender.flush()
            before = self.last_ack
            # pump returns after the first frame, which may be an older one
            # (a hello still queued on a serial line): wait on to the deadline
            self.pump(max(0.0, deadline - time.monotonic()))
            if self.last_ack != before:
                deadline = time.monotonic() + o.ack_timeout_s
            elif seq - self.last_ack > o.window and time.monotonic() >= deadline:
                if self.firmware.poll() is not None:
                    raise HilError(f"rins-fw exited: {self.firmware.stderr.read().strip()}")
                if any(k in self.plan.drop_imu for k in range(self.last_ack + 1, seq)):
                    # the last samples of the window were dropped on purpose:
                    # no ack can come for them; go on
                    break
                raise HilError(f"no acknowledgement for {o.ack_timeout_s} s (last acked {self.last_ack}, sent {seq - 1})")

    def _simulate_block(self, first: int) -> tuple[list[bytes], list[bytes]]:
        """IMU_SAMPLE and TT_ENCODER payloads of the next block of samples."""
        chunk = self.sim.chunk(first, min(self.o.block, self.s.n_steps - first + 1))
        return block_frames(chunk, first)

    def _inject_before(self, seq: int) -> None:
        for inj in self.plan.at_step.get(seq, []):
            if inj.kind == "late-imu":
                self.sender.flush()
                time.sleep(inj.seconds)
            elif inj.kind == "unknown-frame":
                self.sender.add(None, bytes(8), arbitration_id=0x7AB)
            elif inj.kind == "malformed-frame":
                self.sender.add(None, bytes(8), arbitration_id=ID["IMU_SAMPLE"])

    def _pace(self, seq: int) -> None:
        """Real time divided by `speed`: wait until sample seq is due."""
        due = self.t0 + (seq - 1) * self.s.step_s / self.o.speed
        delay = due - time.monotonic()
        if delay > 0:
            self.sender.flush()
            time.sleep(delay)

    def _send_faulty_sample(self, seq: int, imu_frame: bytes, encoder_frame: bytes) -> None:
        """A sample some fault touches: injected frames, pacing, then the
        sample's frames dropped, altered, held back, sent twice or in order."""
        plan = self.plan
        if seq in plan.special:
            self._inject_before(seq)
        if self.o.speed > 0:
            self._pace(seq)
        batch = self.sender.batch
        if seq not in plan.drop_encoder:
            batch.append((ID["TT_ENCODER"], jumped_encoder_frame(encoder_frame) if seq in plan.jump_encoder
                          else encoder_frame))
        if seq in plan.drop_imu:
            return
        if seq in plan.reorder_imu:
            self._reorder_hold.append(imu_frame)
        else:
            batch.append((ID["IMU_SAMPLE"], imu_frame))
            for held in self._reorder_hold:
                batch.append((ID["IMU_SAMPLE"], held))
            self._reorder_hold = []
        if seq in plan.duplicate_imu:
            batch.append((ID["IMU_SAMPLE"], imu_frame))

    # ---------------------------------------------------- receiving side

    def pump(self, timeout: float) -> None:
        """Handles every frame that has arrived, waiting up to `timeout` for the first."""
        msg = self.bus.recv(timeout)
        while msg is not None:
            self._on_frame(msg)
            msg = self.bus.recv(0.0)

    def _on_frame(self, msg: can.Message) -> None:
        self.host["frames_received"] += 1
        if self.logger is not None:
            msg.channel = "rins"
            self.logger(msg)
        try:
            values = self.codec.unpack_raw(msg.arbitration_id, msg.data)
        except dbc.UnknownFrame:
            self.host["unknown_frames"] += 1
            return
        except dbc.MalformedFrame:
            self.host["malformed_frames"] += 1
            return
        fid = msg.arbitration_id
        if fid == ID["FW_ACK"]:
            self._on_ack(*values)
        elif fid == ID["TT_COMMAND"]:
            seq, mode, rate, angle = values
            if seq == 0 and self.schedule.has_initial_command:
                return  # the start-up command repeats until the first sample
            self.host["tt_commands"] += 1
            self.schedule.add(seq, Command(int(mode), float(rate), float(angle)))
        elif fid in (ID["FW_STATUS"], ID["FW_STATUS2"]):
            self.host["status_frames"] += 1
            (self.fw_status if fid == ID["FW_STATUS"] else self.fw_status2).update(self.codec.decode(fid, msg.data))

    def _on_ack(self, seq: int, _health: int, faults: int) -> None:
        self.faults_seen |= faults
        self.host["acks"] += 1
        if seq == self.last_ack and seq != 0:
            self.host["duplicate_acks"] += 1
        elif seq < self.last_ack:
            self.host["out_of_order_acks"] += 1
        self.last_ack = max(self.last_ack, seq)


def run_hil(scenario: sc.Scenario, options: HilOptions) -> HilResult:
    """One HIL run of a scenario (see HilRun)."""
    return HilRun(scenario, options).run()
