"""One HIL run as an object: open the device under test, wait for its hello,
stream the samples in lock-step, end the run, collect the results.

Lock-step (docs/can.md): the simulator sends TT_ENCODER(k), IMU_SAMPLE(k)
and never has more than `window` samples unacknowledged, so nothing is
dropped at any speed; `speed` 1 paces by the wall clock, 0 (default) runs
as fast as the two processes go.  The simulator generates a block of
samples only when every turntable command that can act on it is in, which
`latency >= block + window + 1` guarantees without ever stalling.  The
samples come from a source (sources.py): the simulator, or a recorded log
(`rins replay --firmware`: its table does not follow the commands, so no
block waits for them).

Acknowledgements are cumulative and may come in any company and order
(receive.py decodes and counts what the device sends): the window wait
takes every frame until its deadline (a real bridge delivers FW_STATUS,
TT_COMMAND and FW_ACK in datagrams of their own, a gateway in any order).
Waiting long without progress, the host asks for an acknowledgement
(HOST_CONTROL 3, counted in host.ack_requests): a lost ack costs a retry,
not the run.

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
from dataclasses import dataclass, replace

import can

from ...sim import scenario as sc
from ...sim.simulation import Simulation
from .. import dbc
from ..mavlink_monitor import MavlinkMonitor
from ..signing import read_key_file
from ..tlog import TlogWriter
from .bus import Sender
from .canlog import CanLog
from .config import firmware_config_text
from .device import AttachedDevice, Device, FirmwareProcess
from .errors import HilError, HilInterrupted
from .frames import ACK_REQUEST, ID, RUN_END, RUN_START, jumped_encoder_frame
from .injections import InjectionPlan, check_injections, spec_of
from .options import FIRMWARE, HilOptions, HilResult, can_log_mode, default_window
from .outputs import RecorderProcess, TelemetryRecorder
from .receive import COMMAND_COUNT_MODULO, DeviceReports
from .schedule import CommandSchedule
from .sources import SampleSource, SimulatedSamples

__all__ = ["FIRMWARE", "HilOptions", "HilResult", "HilRun", "run_hil"]
TELEMETRY_FEED_EVERY = 1000  # samples between two hand-overs of the MAVLink datagrams to the recorder


@dataclass
class Opened:
    """What open_device opened, which every later phase uses."""

    monitor: MavlinkMonitor
    recorder: TelemetryRecorder | RecorderProcess
    bus: can.BusABC
    sender: Sender


class HilRun:
    """The device under test on a python-can Bus, the samples (simulated, or
    a log's: sources.py) and the turntable on the host, the telemetry into
    a MAVLink monitor."""

    def __init__(self, scenario: sc.Scenario, options: HilOptions, source: SampleSource | None = None):
        device = options.device
        spec = str(device.spec) if isinstance(device, AttachedDevice) else options.can
        window = options.window or default_window(spec, options.target)
        o = replace(options, window=window)
        self.window = window
        self.latency = o.latency if o.latency is not None else o.block + window + 1
        if self.latency < o.block + window + 1:
            raise ValueError(f"latency {self.latency} steps is below block + window + 1 = {o.block + window + 1}")
        if device is None and o.target == "mcu":
            from ..targets.mcu import McuDevice

            device = McuDevice(icount=o.mcu_icount, console_log=(o.out / "console.log") if o.out is not None else None)
        elif device is None and not o.firmware.exists():
            raise FileNotFoundError(f"{o.firmware} not found: run 'make all'")
        if source is None and scenario.turntable.encoder_delay_s < 0:
            raise ValueError("HIL needs turntable.encoder_delay >= 0 (a reading latched after the first sample "
                             "would depend on the firmware's first command before it is known)")
        check_injections(o.injections, scenario.n_steps)
        self.s, self.o = scenario, o
        self.device: Device = device if device is not None else FirmwareProcess(o.firmware, o.can, o.out,
                                                                                o.mavlink_key)
        self.plan = InjectionPlan(o.injections)
        self.schedule = CommandSchedule(scenario, self.latency)
        self.source: SampleSource = source if source is not None else SimulatedSamples(scenario, self.schedule,
                                                                                        o.block)
        duration_s = self.source.samples * scenario.step_s if self.source.samples is not None else scenario.duration_s
        self.can_log = can_log_mode(o.can_log, duration_s) if o.out is not None else "off"
        # before anything starts: a field the firmware's file cannot carry is refused here (ValueError)
        self.config_text = firmware_config_text(scenario, self.source.initial_encoder_rad, o.imu_timeout_s, window)
        self.codec = dbc.codec()
        self.rx = DeviceReports(self.schedule)
        self.ack_requests = 0
        self.last_imu_sent = 0
        self.samples_sent = 0
        self.wall_s = 0.0
        self.t0 = time.monotonic()
        self.monitor: MavlinkMonitor | None = None  # these three as they are opened (closed after a failure too)
        self.recorder: TelemetryRecorder | RecorderProcess | None = None
        self.opened: Opened | None = None  # all of it, once open_device is through
        self.logger: can.Listener | None = None
        self.tlog: TlogWriter | None = None
        self.progress = o.progress
        self.key = read_key_file(o.mavlink_key) if o.mavlink_key is not None else None
        self.interrupted = False
        self._reorder_hold: list[bytes] = []
        self._closed = False

    @staticmethod
    def config_text_for(scenario: sc.Scenario, imu_timeout_s: float = 1.0, window: int = 128) -> str:
        """The firmware configuration a run of the scenario drives (what an
        attached device must be started with)."""
        sim = Simulation(scenario, chunk_steps=128)
        return firmware_config_text(scenario, sim.initial_encoder_rad, imu_timeout_s, window)

    @property
    def io(self) -> Opened:
        """What open_device opened (a phase before it is a bug)."""
        if self.opened is None:
            raise RuntimeError("HilRun: the device is not open (open_device first)")
        return self.opened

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
        own_monitor = bool(getattr(self.device, "has_own_monitor", False))  # the board's MAVLink: its serial line
        if not own_monitor:
            self.monitor = MavlinkMonitor(o.mavlink, gcs=o.gcs, key=self.key)
        sinks = list(o.telemetry_sinks)
        if o.out is not None:
            o.out.mkdir(parents=True, exist_ok=True)
            self.tlog = TlogWriter(o.out / "telemetry.tlog")  # both directions, streamed (MAVProxy's format)
            sinks.append(self.tlog)
        if o.keep_telemetry:
            self.recorder = TelemetryRecorder(self.s, o.out, keep_messages=True, sinks=sinks, key=self.key,
                                              formats=o.formats, metadata=o.metadata, kind=o.kind, name=o.name,
                                              truth=o.truth)
        else:
            self.recorder = RecorderProcess(self.s, o.out, sinks=sinks, key=self.key, formats=o.formats,
                                            metadata=o.metadata, kind=o.kind, name=o.name, truth=o.truth)
        if o.out is not None and not isinstance(self.device, FirmwareProcess):
            (o.out / "rins-fw.conf").write_text(self.config_text)  # what the attached device should be running
        self.device.open(self.config_text, self.monitor.port if self.monitor is not None else 0)
        if self.monitor is None:
            self.monitor = getattr(self.device, "monitor")  # noqa: B009 -- the board's (has_own_monitor)
        bus = self.device.bus
        if bus is None or self.monitor is None:
            raise HilError(f"{self.device.label} opened without its {'bus' if bus is None else 'MAVLink monitor'}")
        if self.can_log != "off":
            assert o.out is not None
            self.logger = CanLog(o.out / self._can_log_name)
        self.opened = Opened(self.monitor, self.recorder, bus, Sender(bus, self.logger))

    @property
    def _can_log_name(self) -> str:
        return "can.log.gz" if self.can_log == "gz" else "can.log"

    def _announce(self) -> None:
        """Tells on_start every MAVLink address in use (the firmware's once it has sent)."""
        self.io.monitor.wait_for_firmware(timeout=2.0)
        if self.o.on_start is not None:
            self.o.on_start(self.io.monitor.addresses())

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
        """Every sample of the source, in lock-step with the firmware's
        acknowledgements.  The loop runs once a sample at hundreds of kHz:
        what it reads is in locals, and a sample no fault touches takes the
        short way."""
        o, plan, schedule, source, rx = self.o, self.plan, self.schedule, self.source, self.rx
        sender, recorder, monitor = self.io.sender, self.io.recorder, self.io.monitor
        id_imu, id_encoder = ID["IMU_SAMPLE"], ID["TT_ENCODER"]
        sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", RUN_START, 0))
        self.t0 = time.monotonic()
        self._reorder_hold = []
        window, latency, progress, follows = self.window, self.latency, self.progress, source.follows_commands
        imu_frames: list[bytes] = []
        encoder_frames: list[bytes] = []
        block_first = block_end = 1  # samples [block_first, block_end) are made
        seq = 1
        while True:
            if seq - rx.last_ack > window:
                self._wait_for_window(seq)
            if seq >= block_end:
                if source.samples is not None and seq > source.samples:
                    break
                if follows:  # commands acting up to step (acked with all its commands) + latency are known now
                    schedule.known_through = max(schedule.known_through, rx.commands_known_ack + latency)
                    if seq + o.block - 1 > schedule.known_through:
                        self._wait_for_commands(seq + o.block - 1)
                imu_frames, encoder_frames = source.frames(seq, o.block)
                if not imu_frames:
                    break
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
                recorder.feed(monitor.take())
                if progress is not None:
                    progress(TELEMETRY_FEED_EVERY)
        sender.flush()

    def end_run(self) -> None:
        """Waits for the acknowledgement of the last sample sent, sends RUN_END
        and waits for the device's answer (a started firmware: its exit)."""
        n, sender = self.samples_sent, self.io.sender
        self._wait_for_ack(self.last_imu_sent, "the last sample")
        self.wall_s = time.monotonic() - self.t0
        sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", RUN_END, n))
        sender.flush()
        self.rx.end_sent = True
        deadline = time.monotonic() + self.o.hello_timeout_s
        if self.device.exits_at_end:
            while self.device.exit_code() is None and time.monotonic() < deadline:
                self.pump(0.05)
        else:
            while not (self.rx.status_after_end and self.rx.last_ack >= n) and time.monotonic() < deadline:
                self.pump(0.05)
        self.pump(0.2)

    def collect_results(self) -> HilResult:
        """The device closed, the telemetry written, the result gathered and
        run.json written (complete = false for an interrupted run)."""
        assert self.recorder is not None
        if self.wall_s == 0.0:
            self.wall_s = time.monotonic() - self.t0
        self._close()
        stream = self.recorder.close()
        result = self._result(stream)
        run = self.recorder.finish(result.record(), complete=not self.interrupted)
        result.navigation, result.tables, result.complete = run["summary"], run["tables"], run["complete"]
        result.rows = self.recorder.rows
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
        exc.add_note(f"{kept_rows(run, self.recorder.rows)} kept in {self.o.out}, marked incomplete")

    def _result(self, stream) -> HilResult:
        """The run's result from the counters so far and the telemetry's stream."""
        s, rx, recorder = self.s, self.rx, self.recorder
        assert recorder is not None
        sender = self.opened.sender if self.opened is not None else None
        host: dict = {"frames_sent": sender.frames_sent if sender else 0, **rx.counts,
                      "ack_requests": self.ack_requests, "injected": [spec_of(i) for i in self.o.injections],
                      "last_ack": rx.last_ack,
                      "frames_sent_by_id": {f"0x{k:03X}": v for k, v in sorted(sender.sent.items())} if sender else {}}
        firmware_counters = {**rx.fw_status, **rx.fw_status2, "faults_seen": rx.faults_seen,
                             "exit_code": self.device.exit_code(), "pid": self.device.pid(),
                             "stderr": self.device.diagnostics()}
        lost = int(rx.fw_status.get("imu_missing", 0)) - self.plan.expected_missing
        transport_stats = getattr(self.opened.bus if self.opened else None, "stats", None)
        if transport_stats is not None:
            host["transport"] = {k: v for k, v in transport_stats.__dict__.items() if not k.startswith("_")}
        if hasattr(self.device, "report"):
            firmware_counters["board"] = self.device.report()
        simulated_s = self.samples_sent * s.step_s
        files = {}
        if self.o.out is not None:
            if self.logger is not None:
                files["can_log"] = str(self.o.out / self._can_log_name)
            if self.tlog is not None:
                files["tlog"] = str(self.tlog.path)
            files["firmware_config"] = str(self.o.out / "rins-fw.conf")
        # a log that does not say its length (a CSV table): known once it has all been sent
        samples = self.source.samples if self.source.samples is not None else (
            None if self.interrupted or self.samples_sent == 0 else self.samples_sent)
        return HilResult(
            scenario=s.name, transport=self.device.label, samples=samples, wall_s=self.wall_s,
            realtime_factor=(simulated_s / self.wall_s) if self.wall_s > 0 else float("inf"),
            host=host, firmware=firmware_counters, lost=lost,
            telemetry_messages=recorder.messages, telemetry_lost=stream.lost, statustext=recorder.texts,
            commands=[{"step": k, "mode": c.mode, "rate_rad_s": c.rate_rad_s, "angle_rad": c.angle_rad}
                      for k, c in self.schedule.applied],
            files=files, can_log=self.can_log, interrupted=self.interrupted, samples_sent=self.samples_sent,
            mavlink=self._mavlink_summary(stream), alignment=recorder.alignment,
            telemetry_positions_without_attitude=recorder.positions_without_attitude,
            turntable="simulated" if self.source.follows_commands else "recorded",
            counts=dict(self.source.counts), notes=list(self.source.notes),
        )

    def _mavlink_summary(self, stream) -> dict:
        if self.monitor is None:  # failed before the device gave its monitor
            return {}
        assert self.recorder is not None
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
        try:
            self.device.close()
            if self.logger is not None:
                self.logger.stop()  # (a Ctrl-C held off while it writes is raised here: the monitor is still closed)
        finally:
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
        if all(k in self.plan.drop_imu for k in range(self.rx.last_ack + 1, seq)):
            return  # none of them was sent (dropped on purpose): no ack can come for them
        self._wait_for_ack(seq - self.window, f"sample {seq - self.window}")

    def _wait_for_ack(self, target: int, what: str) -> None:
        """Takes every frame until the cumulative ack reaches target; asks for
        an ack after ack_retry_s without progress; fails after ack_timeout_s
        without progress (or when the device exits)."""
        o, rx, sender = self.o, self.rx, self.io.sender
        sender.flush()
        last_progress = asked = time.monotonic()
        while rx.last_ack < target:
            before = rx.last_ack
            self.pump(0.05)
            now = time.monotonic()
            if rx.last_ack != before:
                last_progress = asked = now
                continue
            self._check_device("during the run")
            if now - last_progress >= o.ack_timeout_s:
                raise HilError(f"no acknowledgement for {now - last_progress:.1f} s (waiting for {what}; last acked "
                               f"{rx.last_ack}, sent {self.samples_sent}; asked again {self.ack_requests} times)")
            if now - asked >= o.ack_retry_s:
                sender.add("HOST_CONTROL", self.codec.pack_raw("HOST_CONTROL", ACK_REQUEST, self.samples_sent))
                sender.flush()
                self.ack_requests += 1
                asked = now

    def _wait_for_commands(self, last_step: int) -> None:
        """A TT_COMMAND overtaken by a later FW_ACK (a reordering transport):
        the block waits until the commands the ack counts are in."""
        rx = self.rx
        deadline = time.monotonic() + self.o.ack_timeout_s
        while rx.commands_known_ack + self.latency < last_step:
            self.pump(0.05)
            self._check_device("during the run")
            if time.monotonic() > deadline:
                raise HilError(f"turntable commands missing for {self.o.ack_timeout_s:g} s: FW_ACK({rx.last_ack}) "
                               f"counts {rx.last_ack_commands}, {rx.step_commands % COMMAND_COUNT_MODULO} received")
        self.schedule.known_through = max(self.schedule.known_through, rx.commands_known_ack + self.latency)

    def _inject_before(self, seq: int) -> None:
        for inj in self.plan.at_step.get(seq, []):
            if inj.kind == "late-imu":
                self.io.sender.flush()
                time.sleep(inj.seconds)
            elif inj.kind == "unknown-frame":
                self.io.sender.add(None, bytes(8), arbitration_id=0x7AB)
            elif inj.kind == "malformed-frame":
                self.io.sender.add(None, bytes(8), arbitration_id=ID["IMU_SAMPLE"])

    def _pace(self, seq: int) -> None:
        """Real time divided by `speed`: wait until sample seq is due."""
        due = self.t0 + (seq - 1) * self.s.step_s / self.o.speed
        delay = due - time.monotonic()
        if delay > 0:
            self.io.sender.flush()
            time.sleep(delay)

    def _send_faulty_sample(self, seq: int, imu_frame: bytes, encoder_frame: bytes) -> None:
        """A sample some fault touches: injected frames, pacing, then the
        sample's frames dropped, altered, held back, sent twice or in order."""
        plan = self.plan
        if seq in plan.special:
            self._inject_before(seq)
        if self.o.speed > 0:
            self._pace(seq)
        batch = self.io.sender.batch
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
        """Handles every frame that has arrived (receive.py), waiting up to `timeout` for the first."""
        bus, logger, on_frame = self.io.bus, self.logger, self.rx.on_frame
        msg = bus.recv(timeout)
        while msg is not None:
            if logger is not None:
                msg.channel = "rins"
                logger(msg)
            on_frame(msg)
            msg = bus.recv(0.0)


def kept_rows(run: dict, rows: int) -> str:
    """What a partial run kept, for its one line: the first N s (its summary's), or N outputs (no truth)."""
    summary = run.get("summary")
    return f"the first {summary['duration_s']:g} s" if summary else f"{rows} outputs"


def run_hil(scenario: sc.Scenario, options: HilOptions) -> HilResult:
    """One HIL run of a scenario (see HilRun)."""
    return HilRun(scenario, options).run()
