"""One HIL run as an object: open the device under test, wait for its hello,
stream the samples in lock-step, end the run, collect the results.

Lock-step (docs/can.md): the simulator sends TT_ENCODER(k), IMU_SAMPLE(k)
and never has more than `window` samples unacknowledged, so nothing is
dropped at any speed; `speed` 1 paces by the wall clock, 0 (default) runs
as fast as the two processes go.  The simulator generates a block of
samples only when every turntable command that can act on it is in, which
`latency >= block + window + 1` guarantees without ever stalling.

Acknowledgements are cumulative and may come in any company and order:
the window wait takes every frame until its deadline (a real bridge
delivers FW_STATUS, TT_COMMAND and FW_ACK in datagrams of their own, a
gateway in any order).  Waiting long without progress, the host asks for an
acknowledgement (HOST_CONTROL 3, counted in host.ack_requests): a lost ack
costs a retry, not the run.

The device (device.py) is build/rins-fw started here, or one attached
(`rins hil --attach`); outputs stream to disk as the run goes (outputs.py:
the run folder of host/io, navigation.*, truth.*, errors.* and run.json),
so memory stays flat on a 24 h run.  Ctrl-C stops the run cleanly: the
firmware stopped, what the run has written and counted kept, marked
incomplete (HilInterrupted carries the partial result); so does a run that
fails after it has written rows (run.json says why, the exception's note
where).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import can

from ...io.faults import describe_faults
from ...sim import scenario as sc
from ...sim.simulation import Simulation
from ...sim.turntable import Command
from .. import dbc
from ..mavlink_monitor import MavlinkMonitor
from ..signing import read_key_file
from ..tlog import TlogWriter
from .bus import Sender
from .config import firmware_config_text
from .device import AttachedDevice, FirmwareProcess
from .errors import HilError, HilInterrupted
from .frames import ACK_REQUEST, ID, RUN_END, RUN_START, block_frames, jumped_encoder_frame
from .injections import Injection, InjectionPlan, check_injections, spec_of
from .outputs import RecorderProcess, TelemetryRecorder, TelemetrySink
from .schedule import CommandSchedule

REPO = Path(__file__).resolve().parents[3]
FIRMWARE = REPO / "build" / "rins-fw"
HELLO_TIMEOUT_S = 10.0  # for TT_COMMAND(0) at start, and for the firmware's exit at the end
CAN_LOG_MODES = ("auto", "plain", "gz", "off")
CAN_LOG_AUTO_LIMIT_S = 3600.0  # "auto": the candump log for runs up to an hour, none beyond
TELEMETRY_FEED_EVERY = 1000  # samples between two hand-overs of the MAVLink datagrams to the recorder


@dataclass
class HilOptions:
    can: str = "udp"  # "udp" or "socketcan:IFNAME" (a started firmware's transport)
    window: int | None = None  # default: 128 over UDP; 32 over SocketCAN (vcan's socket queues are short)
    block: int = 128
    latency: int | None = None  # steps; default block + window + 1
    speed: float = 0.0  # 0: as fast as possible; 1: real time
    mavlink: str = "udpin:127.0.0.1:0"  # where the monitor listens (and the firmware sends)
    gcs: str | None = None  # udp:HOST:PORT of a ground station: the stream forwarded there, its messages back
    mavlink_key: Path | None = None  # MAVLink 2 signing key file for both sides (host/link/signing.py)
    on_start: object = None  # callable(addresses: dict) once the firmware has announced itself
    injections: list[Injection] = field(default_factory=list)
    out: Path | None = None  # the run folder (docs/outputs.md); None: the summary only
    formats: tuple[str, ...] = ("csv",)  # of the tables: csv and/or parquet
    metadata: dict = field(default_factory=dict)  # more for run.json and the sidecars (the CLI: the scenario file)
    can_log: str | bool = "auto"  # auto (plain up to an hour, off beyond), plain (can.log), gz (can.log.gz), off
    imu_timeout_s: float = 1.0  # the firmware's: a loaded machine stalls a process for tenths of a second
    firmware: Path = FIRMWARE
    progress: object = None  # callable(n_steps)
    ack_timeout_s: float = 10.0  # no acknowledgement progress for this long: the run fails
    ack_retry_s: float = 1.0  # no progress for this long: ask for an acknowledgement again
    hello_timeout_s: float = HELLO_TIMEOUT_S
    device: object = None  # a device (device.py); default: build/rins-fw started on `can` (or the board, target mcu)
    keep_telemetry: bool = False  # keep every MAVLink message in result.stream (tests); off: streamed to disk only
    telemetry_sinks: list[TelemetrySink] = field(default_factory=list)  # more writers of the datagrams
    target: str = "linux"  # "linux" (build/rins-fw) or "mcu" (QEMU mps2-an500, SLCAN: host/link/targets/mcu.py)
    mcu_icount: bool = True  # mcu: QEMU -icount shift=0, the board's clock counts instructions


def default_window(can_spec: str, target: str = "linux") -> int:
    if target == "mcu":  # what the board's SLCAN receive buffer holds (host/link/slcan.py)
        from ..slcan import max_window

        return min(128, max_window())
    return 32 if can_spec.startswith("socketcan") else 128


def can_log_mode(option: str | bool, duration_s: float) -> str:
    """The candump log actually written: 'plain', 'gz' or 'off'."""
    mode = {True: "auto", False: "off"}.get(option, option) if isinstance(option, bool) else option
    if mode not in CAN_LOG_MODES:
        raise ValueError(f"can_log {option!r}: allowed: {', '.join(CAN_LOG_MODES)}")
    if mode == "auto":
        return "plain" if duration_s <= CAN_LOG_AUTO_LIMIT_S else "off"
    return mode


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
    commands: list
    files: dict
    mavlink: dict = field(default_factory=dict)  # addresses, forwarding, signing counts
    alignment: dict = field(default_factory=dict)  # self-aligned runs: alignment.alignment_from_telemetry
    can_log: str = "off"
    interrupted: bool = False
    samples_sent: int = 0
    telemetry_positions_without_attitude: int = 0  # GLOBAL_POSITION_INT no ATTITUDE came for (not in the tables)
    navigation: dict | None = None  # the summary (host/io/navigation.SUMMARY_KEYS) at MAVLink's resolution
    tables: dict = field(default_factory=dict)  # the run folder's tables: {table: {format: file name}}
    complete: bool = True  # the tables hold the whole run

    def summary(self) -> dict:
        summary = self.__dict__.copy()
        summary.pop("stream", None)
        return summary

    def record(self) -> dict:
        """What run.json holds of the run besides the run folder's own keys
        (kind, name, complete, summary, tables): the link's and the
        firmware's counters, the faults seen as hex with their names."""
        record = self.summary()
        for key in ("scenario", "navigation", "tables", "complete"):  # the scenario's name is run.json's name
            record.pop(key)
        record["firmware"] = {**record["firmware"], "faults_seen": describe_faults(int(self.firmware.get("faults_seen", 0)))}
        return record


class HilRun:
    """The device under test on a python-can Bus, the simulated IMU and
    turntable on the host, the telemetry into a MAVLink monitor."""

    def __init__(self, scenario: sc.Scenario, options: HilOptions):
        device = options.device
        spec = options.can if device is None or not isinstance(device, AttachedDevice) else str(device.spec)
        o = replace(options, window=options.window or default_window(spec, options.target))
        self.latency = o.latency if o.latency is not None else o.block + o.window + 1
        if self.latency < o.block + o.window + 1:
            raise ValueError(f"latency {self.latency} steps is below block + window + 1 = {o.block + o.window + 1}")
        if device is None and o.target == "mcu":
            from ..targets.mcu import McuDevice

            device = McuDevice(icount=o.mcu_icount, console_log=(o.out / "console.log") if o.out is not None else None)
        elif device is None and not o.firmware.exists():
            raise FileNotFoundError(f"{o.firmware} not found: run 'make all'")
        if scenario.turntable.encoder_delay_s < 0:
            raise ValueError("HIL needs turntable.encoder_delay >= 0 (a reading latched after the first sample "
                             "would depend on the firmware's first command before it is known)")
        check_injections(o.injections, scenario.n_steps)
        self.s, self.o = scenario, o
        self.device = device if device is not None else FirmwareProcess(o.firmware, o.can, o.out, o.mavlink_key)
        self.can_log = can_log_mode(o.can_log, scenario.duration_s) if o.out is not None else "off"
        self.plan = InjectionPlan(o.injections)
        self.schedule = CommandSchedule(scenario, self.latency)
        self.sim = Simulation(scenario, chunk_steps=o.block, turntable_source=self.schedule)
        # before anything starts: a field the firmware's file cannot carry is refused here (ValueError)
        self.config_text = firmware_config_text(scenario, self.sim.initial_encoder_rad, o.imu_timeout_s)
        self.codec = dbc.codec()
        self.host = {"frames_sent": 0, "frames_received": 0, "acks": 0, "duplicate_acks": 0, "out_of_order_acks": 0,
                     "ack_requests": 0, "tt_commands": 0, "unknown_frames": 0, "malformed_frames": 0,
                     "status_frames": 0, "injected": [spec_of(i) for i in o.injections]}
        self.fw_status: dict = {}
        self.fw_status2: dict = {}
        self.faults_seen = 0
        self.last_ack = 0
        self.last_ack_commands = 0  # FW_ACK.commands of the highest ack
        self.commands_known_ack = 0  # the highest ack whose TT_COMMANDs are all in
        self.step_commands = 0  # TT_COMMANDs received that were issued at steps (not the start-up one)
        self.last_imu_sent = 0
        self.samples_sent = 0
        self.wall_s = 0.0
        self.t0 = time.monotonic()
        self.monitor: MavlinkMonitor | None = None
        self.bus: can.BusABC | None = None
        self.logger: can.Listener | None = None
        self.sender: Sender | None = None
        self.recorder: TelemetryRecorder | RecorderProcess | None = None
        self.progress = o.progress
        self.key = read_key_file(o.mavlink_key) if o.mavlink_key is not None else None
        self.tlog: TlogWriter | None = None
        self.interrupted = False
        self._end_sent = False
        self._status_after_end = False
        self._closed = False

    @staticmethod
    def config_text_for(scenario: sc.Scenario, imu_timeout_s: float = 1.0, window: int = 128) -> str:
        """The firmware configuration a run of the scenario drives (what an
        attached device must be started with)."""
        sim = Simulation(scenario, chunk_steps=128)
        return firmware_config_text(scenario, sim.initial_encoder_rad, imu_timeout_s, window)

    # ------------------------------------------------------------ the run

    def run(self, progress=None) -> HilResult:
        """The whole run; progress(n) (default: the options') is told of every
        1000 samples sent.  Ctrl-C: HilInterrupted with the partial result."""
        if progress is not None:
            self.progress = progress
        try:
            self.open_device()
            self.wait_for_hello()
            self._announce()
            self.stream_samples()
            self.end_run()
        except KeyboardInterrupt:
            self.interrupted = True
        except BaseException as exc:
            self._close()
            self._keep_outputs_of_failed_run(exc)
            raise
        if self.recorder is None:  # interrupted before the outputs were opened: nothing to keep
            self._close()
            raise KeyboardInterrupt
        result = self.collect_results()
        if self.interrupted:
            raise HilInterrupted(result)
        return result

    def open_device(self) -> None:
        """Opens the monitor, the outputs and the device (started, for build/rins-fw)."""
        o = self.o
        own_monitor = getattr(self.device, "has_own_monitor", False)  # the board's MAVLink is its serial line
        if not own_monitor:
            self.monitor = MavlinkMonitor(o.mavlink, gcs=o.gcs, key=self.key)
        sinks = list(o.telemetry_sinks)
        if o.out is not None:
            o.out.mkdir(parents=True, exist_ok=True)
            self.tlog = TlogWriter(o.out / "telemetry.tlog")  # both directions, streamed (MAVProxy's format)
            sinks.append(self.tlog)
        if o.keep_telemetry:
            self.recorder = TelemetryRecorder(self.s, o.out, keep_messages=True, sinks=sinks, key=self.key,
                                              formats=o.formats, metadata=o.metadata)
        else:
            self.recorder = RecorderProcess(self.s, o.out, sinks=sinks, key=self.key, formats=o.formats,
                                            metadata=o.metadata)
        config_text = firmware_config_text(self.s, self.sim.initial_encoder_rad, o.imu_timeout_s, o.window)
        if o.out is not None and not isinstance(self.device, FirmwareProcess):
            (o.out / "rins-fw.conf").write_text(config_text)  # what the attached device should be running
        self.device.open(config_text, 0 if own_monitor else self.monitor.port)
        if own_monitor:
            self.monitor = self.device.monitor
        self.bus = self.device.bus
        if self.can_log != "off":
            self.logger = can.Logger(str(o.out / ("can.log.gz" if self.can_log == "gz" else "can.log")))
        self.sender = Sender(self.bus, self.logger)

    def _announce(self) -> None:
        """Tells on_start every MAVLink address in use (the firmware's once it has sent)."""
        self.monitor.wait_for_firmware(timeout=2.0)
        if self.o.on_start is not None:
            self.o.on_start(self.monitor.addresses())

    def wait_for_hello(self) -> None:
        """The device's hello: TT_COMMAND(0) (then FW_ACK(0))."""
        deadline = time.monotonic() + self.o.hello_timeout_s
        while not self.schedule.has_initial_command and time.monotonic() < deadline:
            self._check_device("at start")
            self.pump(0.05)
        if not self.schedule.has_initial_command:
            raise HilError(f"{self.device.label} did not announce itself (no TT_COMMAND(0) within "
                           f"{self.o.hello_timeout_s:g} s)")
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
            # commands acting up to step (acked with all its commands) + latency are known now
            schedule.known_through = max(schedule.known_through, self.commands_known_ack + latency)
            if seq >= block_end:
                if seq + o.block - 1 > schedule.known_through:
                    self._wait_for_commands(seq + o.block - 1)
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
                self.last_imu_sent = seq
            if len(sender.batch) >= 48:
                sender.flush()
                self.pump(0.0)
            self.samples_sent = seq
            seq += 1
            if seq % TELEMETRY_FEED_EVERY == 0:
                self.recorder.feed(self.monitor.take())
                if progress is not None:
                    progress(TELEMETRY_FEED_EVERY)
        sender.flush()

    def end_run(self) -> None:
        """Waits for the acknowledgement of the last sample sent, sends RUN_END
        and waits for the device's answer (a started firmware: its exit)."""
        n = self.s.n_steps
        self._wait_for_ack(self.last_imu_sent, "the last sample")
        self.wall_s = time.monotonic() - self.t0
        self.sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", RUN_END, n))
        self.sender.flush()
        self._end_sent = True
        deadline = time.monotonic() + self.o.hello_timeout_s
        if self.device.exits_at_end:
            while self.device.exit_code() is None and time.monotonic() < deadline:
                self.pump(0.05)
        else:
            while not (self._status_after_end and self.last_ack >= n) and time.monotonic() < deadline:
                self.pump(0.05)
        self.pump(0.2)

    def collect_results(self) -> HilResult:
        """The device closed, the telemetry written, the result gathered and
        run.json written (complete = false for an interrupted run)."""
        if self.wall_s == 0.0:
            self.wall_s = time.monotonic() - self.t0
        self._close()
        stream = self.recorder.close()
        result = self._result(stream)
        run = self.recorder.finish(result.record(), complete=not self.interrupted)
        result.navigation, result.tables, result.complete = run["summary"], run["tables"], run["complete"]
        result.stream = stream  # the parsed MAVLink messages, with keep_telemetry
        return result

    def _keep_outputs_of_failed_run(self, exc: BaseException) -> None:
        """A run that failed keeps what it wrote (a 24 h run's first hours),
        marked incomplete, with the error and the counters so far in run.json
        (and a note on the exception saying where); one that wrote nothing
        leaves no table."""
        if self.recorder is None:
            return
        try:
            stream = self.recorder.close()
            if not self.recorder.rows or self.o.out is None:
                self.recorder.abort()
                return
            record = {"error": f"{type(exc).__name__}: {exc}", **self._result(stream).record()}
            run = self.recorder.finish(record, complete=False)
        except Exception as during:  # the run's own failure is the one to tell
            exc.add_note(f"its outputs could not be kept: {during}")
            return
        summary = run.get("summary") or {}
        exc.add_note(f"the first {summary.get('duration_s', 0):g} s kept in {self.o.out}, marked incomplete")

    def _result(self, stream) -> HilResult:
        """The run's result from the counters so far and the telemetry's stream."""
        s = self.s
        self.host["frames_sent"] = self.sender.frames_sent if self.sender else 0
        self.host["last_ack"] = self.last_ack
        self.host["frames_sent_by_id"] = {f"0x{k:03X}": v for k, v in sorted(self.sender.sent.items())} \
            if self.sender else {}
        firmware_counters = {**self.fw_status, **self.fw_status2, "faults_seen": self.faults_seen,
                             "exit_code": self.device.exit_code(), "pid": self.device.pid(),
                             "stderr": self.device.diagnostics()}
        lost = int(self.fw_status.get("imu_missing", 0)) - self.plan.expected_missing
        transport_stats = getattr(self.bus, "stats", None)
        if transport_stats is not None:
            self.host["transport"] = {k: v for k, v in transport_stats.__dict__.items() if not k.startswith("_")}
        if self.device is not None and hasattr(self.device, "report"):
            firmware_counters["board"] = self.device.report()
        simulated_s = self.samples_sent * s.step_s
        files = {}
        if self.logger is not None:
            files["can_log"] = str(self.o.out / ("can.log.gz" if self.can_log == "gz" else "can.log"))
        if self.tlog is not None:
            files["tlog"] = str(self.tlog.path)
        if self.o.out is not None:
            files["firmware_config"] = str(self.o.out / "rins-fw.conf")
        return HilResult(
            scenario=s.name, transport=self.device.label, samples=s.n_steps, wall_s=self.wall_s,
            realtime_factor=(simulated_s / self.wall_s) if self.wall_s > 0 else float("inf"),
            host=self.host, firmware=firmware_counters, lost=lost,
            telemetry_messages=self.recorder.messages, telemetry_lost=stream.lost, statustext=self.recorder.texts,
            commands=[{"step": k, "mode": c.mode, "rate_rad_s": c.rate_rad_s, "angle_rad": c.angle_rad}
                      for k, c in self.schedule.applied],
            files=files, can_log=self.can_log, interrupted=self.interrupted, samples_sent=self.samples_sent,
            mavlink=self._mavlink_summary(stream), alignment=self.recorder.alignment,
            telemetry_positions_without_attitude=self.recorder.positions_without_attitude,
        )

    def _mavlink_summary(self, stream) -> dict:
        summary = {"addresses": self.monitor.addresses(), "forwarded": dict(self.monitor.forwarded),
                   "out_of_order": stream.out_of_order}
        if self.key is not None:
            summary["signatures"] = self.recorder.signatures
            summary["firmware_rejected"] = {"unsigned": self.recorder.named_ints.get("sig_unsign", 0),
                                            "bad_signature": self.recorder.named_ints.get("sig_badsig", 0)}
        return summary

    def _close(self) -> None:
        """The device stopped and closed, the monitor's last datagrams taken
        (after a failure too: the outputs keep what came), the logs closed."""
        if self._closed:
            return
        self._closed = True
        self.device.close()
        if self.logger is not None:
            self.logger.stop()
        if self.monitor is not None:
            time.sleep(0.1)  # the last telemetry datagrams
            if self.recorder is not None:
                self.recorder.feed(self.monitor.take())
            if self.tlog is not None:
                self.tlog.add(self.monitor.take_from_gcs())  # the ground station's side, after the firmware's
            self.monitor.close()

    def _check_device(self, when: str) -> None:
        code = self.device.exit_code()
        if code is not None:
            raise HilError(f"{self.device.label} exited {when} (exit code {code}): {self.device.diagnostics()}")

    # ------------------------------------------------------ sending side

    def _wait_for_window(self, seq: int) -> None:
        """At most `window` samples unacknowledged before sample seq goes out."""
        if all(k in self.plan.drop_imu for k in range(self.last_ack + 1, seq)):
            return  # none of them was sent (dropped on purpose): no ack can come for them
        self._wait_for_ack(seq - self.o.window, f"sample {seq - self.o.window}")

    def _wait_for_ack(self, target: int, what: str) -> None:
        """Takes every frame until the cumulative ack reaches target; asks for
        an ack after ack_retry_s without progress; fails after ack_timeout_s
        without progress (or when the device exits)."""
        o = self.o
        self.sender.flush()
        last_progress = asked = time.monotonic()
        while self.last_ack < target:
            before = self.last_ack
            self.pump(0.05)
            now = time.monotonic()
            if self.last_ack != before:
                last_progress = asked = now
                continue
            self._check_device("during the run")
            if now - last_progress >= o.ack_timeout_s:
                raise HilError(f"no acknowledgement for {now - last_progress:.1f} s (waiting for {what}; last acked "
                               f"{self.last_ack}, sent {self.samples_sent}; asked again {self.host['ack_requests']} "
                               f"times)")
            if now - asked >= o.ack_retry_s:
                self.sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", ACK_REQUEST, self.samples_sent))
                self.sender.flush()
                self.host["ack_requests"] += 1
                asked = now

    def _wait_for_commands(self, last_step: int) -> None:
        """A TT_COMMAND overtaken by a later FW_ACK (a reordering transport):
        the block waits until the commands the ack counts are in."""
        deadline = time.monotonic() + self.o.ack_timeout_s
        while self.commands_known_ack + self.latency < last_step:
            self.pump(0.05)
            self._check_device("during the run")
            if time.monotonic() > deadline:
                raise HilError(f"turntable commands missing for {self.o.ack_timeout_s:g} s: FW_ACK({self.last_ack}) "
                               f"counts {self.last_ack_commands}, {self.step_commands % 65536} received")
        self.schedule.known_through = max(self.schedule.known_through, self.commands_known_ack + self.latency)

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
            self.last_imu_sent = seq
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
        if msg.is_extended_id or msg.is_error_frame or msg.is_remote_frame:
            self.host["unknown_frames"] += 1  # foreign traffic on the bus: counted, ignored
            return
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
            if (seq == 0 and self.schedule.has_initial_command) or seq in self.schedule.issued:
                return  # the start-up command repeats until the first sample; a duplicate
            self.host["tt_commands"] += 1
            self.step_commands += seq > 0  # what FW_ACK.commands counts
            self.schedule.add(seq, Command(int(mode), float(rate), float(angle)))
            self._commands_check()
        elif fid in (ID["FW_STATUS"], ID["FW_STATUS2"]):
            self.host["status_frames"] += 1
            (self.fw_status if fid == ID["FW_STATUS"] else self.fw_status2).update(self.codec.decode(fid, msg.data))
            self._status_after_end = self._status_after_end or (self._end_sent and fid == ID["FW_STATUS2"])
        elif fid in (ID["IMU_SAMPLE"], ID["TT_ENCODER"], ID["HOST_CONTROL"]):
            pass  # our own frames (a bus that echoes, or a bridge that loops them back)

    def _on_ack(self, seq: int, _health: int, faults: int, commands: int) -> None:
        self.faults_seen |= faults
        self.host["acks"] += 1
        if seq == self.last_ack and seq != 0:
            self.host["duplicate_acks"] += 1
        elif seq < self.last_ack:
            self.host["out_of_order_acks"] += 1
        if seq >= self.last_ack:
            self.last_ack = seq
            self.last_ack_commands = commands
            self._commands_check()

    def _commands_check(self) -> None:
        """The highest ack's commands all in (counted apart from the start-up one)?"""
        if self.step_commands % 65536 == self.last_ack_commands:
            self.commands_known_ack = max(self.commands_known_ack, self.last_ack)


def run_hil(scenario: sc.Scenario, options: HilOptions) -> HilResult:
    """One HIL run of a scenario (see HilRun)."""
    return HilRun(scenario, options).run()
