"""What a HIL run leaves behind and reports, streamed as the run goes: the
firmware's telemetry and the truth as CSV, the navigation errors of the
telemetry against the truth, MAVLink counts and STATUSTEXT lines.

A 24 h run produces millions of MAVLink messages; none is kept longer than
it takes to write it (unless `keep_messages`, for the tests' bit-for-bit
comparisons), so the host's memory does not grow with the run's length.
Decoding them with pymavlink costs more host time than the lock-step loop
itself, so a run that does not keep them decodes in a process of its own
(RecorderProcess), beside the loop, on another core.  Other consumers of
the raw telemetry (a tlog writer) plug in as `sinks`: objects with
write(timestamp_s, datagram) and close(), called in the run's process."""

from __future__ import annotations

import math
import pickle
import signal
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path
from typing import Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from ...sim import earth
from ...sim import scenario as sc
from ...sim.rotations import attitude_error_n, dcm_b_n_from_euler
from ...sim.trajectory import make_trajectory
from ..mavlink_monitor import ParsedStream
from .alignment import alignment_from_telemetry

TELEMETRY_HEADER = "time_s,lat_deg,lon_deg,alt_m,vn_mps,ve_mps,vd_mps,roll_deg,pitch_deg,yaw_deg\n"
TRUTH_HEADER = "time_s,lat_deg,lon_deg,height_m,ve_mps,vn_mps,vu_mps,roll_deg,pitch_deg,yaw_deg\n"
_ATTITUDES_KEPT = 4096  # ATTITUDE by time, waiting for their GLOBAL_POSITION_INT


class TelemetrySink(Protocol):
    def write(self, timestamp_s: float, datagram: bytes) -> None: ...

    def close(self) -> None: ...


class NavErrors:
    """Running maxima of the navigation errors of the telemetry against the truth."""

    def __init__(self, s: sc.Scenario):
        self.traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
        self.max = {"dPe_max_m": 0.0, "dPn_max_m": 0.0, "dVe_max_mps": 0.0, "dVn_max_mps": 0.0,
                    "attitude_max_arcmin": 0.0}
        self.positions = 0

    def add_positions(self, pos: list) -> None:
        if not pos:
            return
        t = np.array([m.time_boot_ms for m in pos]) / 1000.0
        truth = self.traj.state(t)
        lat = np.radians(np.array([m.lat for m in pos]) / 1e7)
        lon = np.radians(np.array([m.lon for m in pos]) / 1e7)
        err = earth.position_error_m(lat, lon, truth.height_m, truth.latitude_rad, truth.longitude_rad, truth.height_m)
        vel = np.array([[m.vy / 100.0, m.vx / 100.0, -m.vz / 100.0] for m in pos]) - truth.velocity_enu
        for key, values in (("dPe_max_m", err[:, 0]), ("dPn_max_m", err[:, 1]), ("dVe_max_mps", vel[:, 0]),
                            ("dVn_max_mps", vel[:, 1])):
            self.max[key] = max(self.max[key], float(np.max(np.abs(values))))
        self.positions += len(pos)

    def add_attitudes(self, att: list) -> None:
        if not att:
            return
        t = np.array([m.time_boot_ms for m in att]) / 1000.0
        tr = self.traj.state(t)
        est = dcm_b_n_from_euler(np.array([m.roll for m in att]), np.array([m.pitch for m in att]),
                                 np.array([m.yaw for m in att]))
        worst = float(np.max(np.linalg.norm(attitude_error_n(est, tr.c_b_n), axis=1)))
        self.max["attitude_max_arcmin"] = max(self.max["attitude_max_arcmin"], worst / (math.pi / 180 / 60))

    def summary(self) -> dict:
        return dict(self.max) if self.positions else {}


class TruthWriter:
    """truth.csv: the truth trajectory once a second, written up to the
    simulated time the run has reached (so an interrupted run has it too)."""

    CHUNK_S = 3600

    def __init__(self, path: Path, s: sc.Scenario):
        self.traj = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
        self.last_s = int(s.duration_s)
        self.next_s = 0
        self.path = path
        self.f = open(path, "w")
        self.f.write(TRUTH_HEADER)

    def advance(self, until_s: float) -> None:
        end = min(int(until_s), self.last_s)
        while self.next_s <= end:
            t = np.arange(self.next_s, min(end, self.next_s + self.CHUNK_S - 1) + 1, dtype=float)
            tr = self.traj.state(t)
            rows = []
            for i in range(t.size):
                rows.append(f"{t[i]:.3f},{math.degrees(tr.latitude_rad[i]):.9f},{math.degrees(tr.longitude_rad[i]):.9f},"
                            f"{tr.height_m[i]:.4f},{tr.velocity_enu[i, 0]:.5f},{tr.velocity_enu[i, 1]:.5f},"
                            f"{tr.velocity_enu[i, 2]:.5f},{math.degrees(tr.roll_rad[i]):.6f},"
                            f"{math.degrees(tr.pitch_rad[i]):.6f},{math.degrees(tr.yaw_rad[i]):.6f}\n")
            self.f.write("".join(rows))
            self.next_s = int(t[-1]) + 1

    def close(self) -> None:
        self.f.close()


class TelemetryRecorder:
    """Takes the MAVLink datagrams as they come (feed()), decodes them with
    one pymavlink parser, writes telemetry.csv (one row per
    GLOBAL_POSITION_INT with the ATTITUDE of the same time) and keeps
    counts, lost messages (sequence gaps per sender), STATUSTEXT lines and
    the navigation errors; the messages themselves only if keep_messages."""

    def __init__(self, s: sc.Scenario, out_dir: Path | None, keep_messages: bool = False,
                 sinks: list[TelemetrySink] | None = None, key: bytes | None = None):
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.key = key
        if key is not None:  # the firmware's signatures checked (and counted): mavlink_monitor's rule
            self.parser.signing.secret_key = key
            self.parser.signing.timestamp = 0
        self.named_ints: dict[str, int] = {}  # the last NAMED_VALUE_INT of each name (sig_unsign, sig_badsig)
        self.stream = ParsedStream()
        self.keep = keep_messages
        self.sinks = list(sinks or [])
        self.counts: dict[str, int] = {}
        self._statustext = ParsedStream()  # STATUSTEXT messages: texts in chunks joined (ParsedStream.texts)
        self.errors = NavErrors(s)
        # a self-aligned run: the messages its alignment result needs, up to a minute past the plan's end
        self.s = s
        self.alignment: dict = {}
        self._alignment = ParsedStream() if s.self_aligned else None
        self._alignment_until_ms = (1000.0 * (s.alignment.coarse_time_s + s.alignment.fine_time_s + 60.0)
                                    if s.self_aligned else 0.0)
        self._last_seq: dict[tuple[int, int], int] = {}
        self._attitudes: OrderedDict[int, object] = OrderedDict()
        self._pending_positions: list = []
        self.files: dict[str, str] = {}
        self.telemetry_csv = None
        self.truth: TruthWriter | None = None
        if out_dir is not None:
            path = out_dir / "telemetry.csv"
            self.telemetry_csv = open(path, "w")
            self.telemetry_csv.write(TELEMETRY_HEADER)
            self.files["telemetry_csv"] = str(path)
            self.truth = TruthWriter(out_dir / "truth.csv", s)
            self.files["truth_csv"] = str(out_dir / "truth.csv")

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    @property
    def texts(self) -> list[str]:
        return self._statustext.texts()

    @property
    def signatures(self) -> dict:
        """With a key: the firmware's messages correctly, wrongly and not signed."""
        if self.key is None:
            return {}
        g = self.parser.signing
        return {"good": g.goodsig_count, "bad": g.badsig_count, "unsigned": g.unsigned_count}

    def feed(self, datagrams: list[tuple[float, bytes, tuple]]) -> None:
        positions, attitudes = [], []
        for timestamp, data, _ in datagrams:
            for sink in self.sinks:
                sink.write(timestamp, data)
            for msg in self.parser.parse_buffer(data) or []:
                kind = msg.get_type()
                if kind == "BAD_DATA":
                    self.stream.bad_data += 1
                    continue
                self.counts[kind] = self.counts.get(kind, 0) + 1
                source = (msg.get_srcSystem(), msg.get_srcComponent())
                seq = msg.get_seq()
                if source in self._last_seq:
                    self.stream.lost += (seq - self._last_seq[source] - 1) % 256
                self._last_seq[source] = seq
                if self.keep:
                    self.stream.messages.append(msg)
                if kind == "GLOBAL_POSITION_INT":
                    positions.append(msg)
                elif kind == "ATTITUDE":
                    attitudes.append(msg)
                    self._attitudes[msg.time_boot_ms] = msg
                elif kind == "STATUSTEXT":
                    self._statustext.messages.append(msg)
                elif kind == "NAMED_VALUE_INT":
                    self.named_ints[msg.name] = msg.value
                if self._alignment is not None and kind in ("ESTIMATOR_STATUS", "NAMED_VALUE_FLOAT", "ATTITUDE"):
                    t_ms = msg.time_usec / 1000.0 if kind == "ESTIMATOR_STATUS" else msg.time_boot_ms
                    if t_ms <= self._alignment_until_ms:
                        self._alignment.messages.append(msg)
        self.errors.add_positions(positions)
        self.errors.add_attitudes(attitudes)
        self._write_rows(positions)

    def _write_rows(self, positions: list, final: bool = False) -> None:
        waiting = self._pending_positions + positions
        self._pending_positions = []
        newest = next(reversed(self._attitudes)) if self._attitudes else -1
        rows = []
        for m in waiting:
            a = self._attitudes.get(m.time_boot_ms)
            if a is None and not final and m.time_boot_ms > newest and len(waiting) < _ATTITUDES_KEPT:
                self._pending_positions.append(m)  # its ATTITUDE may still come (none may: bounded)
                continue
            rpy = (math.degrees(a.roll), math.degrees(a.pitch), math.degrees(a.yaw)) if a else (math.nan,) * 3
            rows.append(f"{m.time_boot_ms / 1000:.3f},{m.lat / 1e7:.7f},{m.lon / 1e7:.7f},{m.alt / 1000:.3f},"
                        f"{m.vx / 100:.2f},{m.vy / 100:.2f},{m.vz / 100:.2f},{rpy[0]:.6f},{rpy[1]:.6f},{rpy[2]:.6f}\n")
        while len(self._attitudes) > _ATTITUDES_KEPT:
            self._attitudes.popitem(last=False)
        if self.telemetry_csv is not None and rows:
            self.telemetry_csv.write("".join(rows))
        if self.truth is not None and waiting:
            self.truth.advance(waiting[-1].time_boot_ms / 1000.0)

    def close(self, truth_until_s: float | None = None) -> ParsedStream:
        """Writes what is left; truth.csv up to truth_until_s (default: as far
        as the telemetry went).  Returns the stream (messages if kept)."""
        self._write_rows([], final=True)
        if self._alignment is not None:
            self.alignment = alignment_from_telemetry(self.s, self._alignment)
        if self.truth is not None:
            if truth_until_s is not None:
                self.truth.advance(truth_until_s)
            self.truth.close()
        if self.telemetry_csv is not None:
            self.telemetry_csv.close()
        for sink in self.sinks:
            sink.close()
        return self.stream


def nav_errors_from_telemetry(s: sc.Scenario, stream) -> dict:
    """Max navigation errors of what the firmware reported, against the truth."""
    errors = NavErrors(s)
    errors.add_positions(stream.of_type("GLOBAL_POSITION_INT"))
    errors.add_attitudes(stream.of_type("ATTITUDE"))
    return errors.summary()


def _recorder_main() -> None:
    """The recorder process (python -m rins.link.hil.outputs): on stdin a
    pickled (scenario, out_dir), then pickled batches of datagrams, then
    ("close", truth_until_s); on stdout a pickled summary."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the run's to handle: it closes us
    source, sink = sys.stdin.buffer, sys.stdout.buffer
    scenario, out_dir, key = pickle.load(source)
    recorder = TelemetryRecorder(scenario, out_dir, key=key)
    truth_until = None
    while True:
        try:
            item = pickle.load(source)
        except EOFError:  # the run went away: write what came
            break
        if isinstance(item, tuple) and item and item[0] == "close":
            truth_until = item[1]
            break
        recorder.feed(item)
    stream = recorder.close(truth_until)
    pickle.dump({"messages": recorder.messages, "texts": recorder.texts, "lost": stream.lost,
                 "bad_data": stream.bad_data, "errors": recorder.errors.summary(), "files": recorder.files,
                 "alignment": recorder.alignment, "signatures": recorder.signatures,
                 "named_ints": recorder.named_ints}, sink)
    sink.flush()


class _Errors:
    def __init__(self, summary: dict):
        self._summary = summary

    def summary(self) -> dict:
        return self._summary


class RecorderProcess:
    """TelemetryRecorder in a process of its own (same interface: feed,
    close, messages, texts, errors, files); the sinks stay here."""

    def __init__(self, s: sc.Scenario, out_dir: Path | None, sinks: list[TelemetrySink] | None = None,
                 key: bytes | None = None):
        self.process = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE)
        pickle.dump((s, out_dir, key), self.process.stdin)
        self.sinks = list(sinks or [])
        self.messages = 0
        self.texts: list[str] = []
        self.alignment: dict = {}
        self.signatures: dict = {}
        self.named_ints: dict[str, int] = {}
        self.errors = _Errors({})
        self.files: dict[str, str] = {}
        if out_dir is not None:
            self.files = {"telemetry_csv": str(out_dir / "telemetry.csv"), "truth_csv": str(out_dir / "truth.csv")}
        self._closed = False

    def feed(self, datagrams: list[tuple[float, bytes, tuple]]) -> None:
        if not datagrams or self._closed:
            return
        for timestamp, data, _ in datagrams:
            for sink in self.sinks:
                sink.write(timestamp, data)
        pickle.dump([(t, d, ()) for t, d, _ in datagrams], self.process.stdin)
        self.process.stdin.flush()

    def close(self, truth_until_s: float | None = None) -> ParsedStream:
        stream = ParsedStream()
        if self._closed:
            return stream
        self._closed = True
        pickle.dump(("close", truth_until_s), self.process.stdin)
        self.process.stdin.close()
        summary = pickle.load(self.process.stdout)
        self.process.wait(timeout=60)
        self.messages, self.texts = summary["messages"], summary["texts"]
        self.errors = _Errors(summary["errors"])
        self.files = summary["files"]
        self.alignment, self.signatures, self.named_ints = summary["alignment"], summary["signatures"], summary["named_ints"]
        stream.lost, stream.bad_data = summary["lost"], summary["bad_data"]
        for sink in self.sinks:
            sink.close()
        return stream


if __name__ == "__main__":
    _recorder_main()
