"""What a HIL run leaves behind and reports, streamed as the run goes: the
run folder of every run (host/io/runs.RunRecorder: navigation.*, truth.*,
errors.* in ENU with the vocabulary's names, at MAVLink's resolution, and
run.json), MAVLink counts, lost messages and STATUSTEXT lines.

The firmware's MAVLink is NED: each GLOBAL_POSITION_INT with the ATTITUDE
of the same time_boot_ms becomes a row through host/io/mavlink's
telemetry_states (v_E = vy, v_N = vx, v_U = -vz), its truth the scenario's
trajectory at that instant (or a replayed log's truth, or none: truth.py),
its errors estimate - truth.  A position whose ATTITUDE never comes is
counted (positions_without_attitude), not written.

A 24 h run produces millions of MAVLink messages; none is kept longer than
it takes to write it (unless `keep_messages`, for the tests' bit-for-bit
comparisons), and the tables keep only their summary's running figures, so
the host's memory does not grow with the run's length.  Decoding them with
pymavlink costs more host time than the lock-step loop itself, so a run
that does not keep them decodes in a process of its own (RecorderProcess),
beside the loop, on another core.  Other consumers of the raw telemetry (a
tlog writer) plug in as `sinks`: objects with write(timestamp_s, datagram)
and close(), called in the run's process.

Both recorders end in two steps: close() (every message decoded and
written; the counts known), then finish(extra, complete) (the tables closed
-- complete = false for an interrupted or failed run, which keeps what it
has -- and run.json written with `extra`, the run's own record) or abort()
(no table left)."""

from __future__ import annotations

import pickle
import queue
import signal
import subprocess
import sys
import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink2

from ...io.mavlink import telemetry_states
from ...io.runs import RunRecorder
from ...io.vocabulary import MAVLINK_RESOLUTION
from ...sim import scenario as sc
from ..mavlink_monitor import ParsedStream
from .alignment import alignment_from_telemetry
from .truth import TruthSource

_ATTITUDES_KEPT = 4096  # ATTITUDE by time, waiting for their GLOBAL_POSITION_INT
_END_OF_PIPE = object()  # RecorderProcess: the writer thread's last item
ROWS_PER_CHUNK = 600  # rows given to the tables at a time: a minute of the default 10 Hz (one Parquet row group)


class TelemetrySink(Protocol):
    def write(self, timestamp_s: float, datagram: bytes) -> None: ...

    def close(self) -> None: ...


def run_metadata(s: sc.Scenario, metadata: Mapping | None = None) -> dict:
    """What the run's tables and run.json say of it besides kind and name."""
    return {"duration_s": s.duration_s, "rate_hz": s.rate_hz,
            "source": "the firmware's MAVLink GLOBAL_POSITION_INT and ATTITUDE (NED), converted to ENU",
            **(metadata or {})}


class TelemetryRecorder:
    """Takes the MAVLink datagrams as they come (feed()), decodes them with
    one pymavlink parser, writes the run's tables (one row per
    GLOBAL_POSITION_INT with the ATTITUDE of the same time) and keeps
    counts, lost messages (sequence gaps per sender) and STATUSTEXT lines;
    the messages themselves only if keep_messages.  out_dir None: the
    summary only.  The run folder is of `kind` (hil; replay: a log through
    the firmware) and `name` (default the scenario's), its truth `truth`'s
    (truth.py: the scenario's trajectory by default; without one, the
    navigation table only)."""

    def __init__(self, s: sc.Scenario, out_dir: Path | None, keep_messages: bool = False,
                 sinks: list[TelemetrySink] | None = None, key: bytes | None = None,
                 formats: Sequence[str] = ("csv",), metadata: Mapping | None = None, kind: str = "hil",
                 name: str | None = None, truth: TruthSource | None = None):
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
        truth = truth or TruthSource()
        self.truth = truth.open(s)
        self.tables = RunRecorder(out_dir, kind, name or s.name, MAVLINK_RESOLUTION, formats,
                                  run_metadata(s, metadata), truth.tables, keep_errors=False)
        # a self-aligned run: the messages its alignment result needs, up to a minute past the plan's end
        self.s = s
        self.alignment: dict = {}
        # (against the scenario's trajectory: a replayed log with truth of its own, or none, has no such result)
        plan = s.alignment if s.self_aligned and truth.kind == "scenario" else None
        self._alignment = ParsedStream() if plan is not None else None
        self._alignment_until_ms = 1000.0 * (plan.coarse_time_s + plan.fine_time_s + 60.0) if plan is not None else 0.0
        self._last_seq: dict[tuple[int, int], int] = {}
        self._attitudes: OrderedDict[int, object] = OrderedDict()
        self._pending_positions: list = []  # positions whose ATTITUDE may still come
        self._rows: list = []  # (GLOBAL_POSITION_INT, ATTITUDE) pairs not yet in the tables
        self.positions_without_attitude = 0
        self._rows_written = 0

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    @property
    def texts(self) -> list[str]:
        return self._statustext.texts()

    @property
    def rows(self) -> int:
        """Rows in the navigation table so far (the other tables have as many, when there is a truth)."""
        return self._rows_written

    @property
    def signatures(self) -> dict:
        """With a key: the firmware's messages correctly, wrongly and not signed."""
        if self.key is None:
            return {}
        g = self.parser.signing
        return {"good": g.goodsig_count, "bad": g.badsig_count, "unsigned": g.unsigned_count}

    def feed(self, datagrams: list[tuple[float, bytes, tuple]]) -> None:
        positions = []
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
                    self._attitudes[msg.time_boot_ms] = msg
                elif kind == "STATUSTEXT":
                    self._statustext.messages.append(msg)
                elif kind == "NAMED_VALUE_INT":
                    self.named_ints[msg.name] = msg.value
                if self._alignment is not None and kind in ("ESTIMATOR_STATUS", "NAMED_VALUE_FLOAT", "ATTITUDE"):
                    t_ms = msg.time_usec / 1000.0 if kind == "ESTIMATOR_STATUS" else msg.time_boot_ms
                    if t_ms <= self._alignment_until_ms:
                        self._alignment.messages.append(msg)
        self._pair(positions)
        if len(self._rows) >= ROWS_PER_CHUNK:
            self._write_rows()

    def _pair(self, positions: list, final: bool = False) -> None:
        """Each position with the ATTITUDE of its instant; one whose ATTITUDE is
        not in yet waits (boundedly), one that has none is counted."""
        waiting = self._pending_positions + positions
        self._pending_positions = []
        newest = next(reversed(self._attitudes)) if self._attitudes else -1
        for m in waiting:
            a = self._attitudes.get(m.time_boot_ms)
            if a is not None:
                self._rows.append((m, a))
            elif not final and m.time_boot_ms > newest and len(waiting) < _ATTITUDES_KEPT:
                self._pending_positions.append(m)  # its ATTITUDE may still come (none may: bounded)
            else:
                self.positions_without_attitude += 1
        while len(self._attitudes) > _ATTITUDES_KEPT:
            self._attitudes.popitem(last=False)

    def _write_rows(self) -> None:
        """The pairs so far into the tables: NED -> ENU by host/io/mavlink, the truth at their instants."""
        pairs, self._rows = self._rows, []
        states = telemetry_states(ParsedStream(messages=[m for pair in pairs for m in pair]))
        if states is None:
            return
        t, estimate = states
        self.tables.add(t, estimate, self.truth(t))
        self._rows_written += len(t)

    def close(self) -> ParsedStream:
        """Decodes and writes what is left (the tables stay open for
        finish()); returns the stream (messages if kept)."""
        self._pair([], final=True)
        self._write_rows()
        if self._alignment is not None:
            self.alignment = alignment_from_telemetry(self.s, self._alignment)
        for sink in self.sinks:
            sink.close()
        self.sinks = []
        return self.stream

    def finish(self, extra: Mapping | None = None, complete: bool = True) -> dict:
        """The tables closed (complete, or kept as they are marked incomplete)
        and run.json written with the summary and `extra`; returns its contents."""
        return self.tables.finish(extra, complete)

    def abort(self) -> None:
        """No table left behind (a run that wrote nothing)."""
        self.tables.abort()

    def stats(self) -> dict:
        """The counts a run reports (what RecorderProcess passes back)."""
        return {"messages": self.messages, "texts": self.texts, "lost": self.stream.lost,
                "bad_data": self.stream.bad_data, "alignment": self.alignment, "signatures": self.signatures,
                "named_ints": self.named_ints, "rows": self.rows,
                "positions_without_attitude": self.positions_without_attitude}


def _recorder_main() -> None:
    """The recorder process (python -m rins.link.hil.outputs): on stdin a
    pickled (scenario, out_dir, key, formats, metadata, folder: the keyword
    arguments kind, name, truth), then pickled batches
    of datagrams, then ("close",) -- answered with the pickled stats -- and
    ("finish", extra, complete) -- answered with run.json's contents -- or
    ("abort",).  The run's process gone before the end (stdin closed): what
    came is kept, marked incomplete."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the run's to handle: it closes us
    source, sink = sys.stdin.buffer, sys.stdout.buffer
    scenario, out_dir, key, formats, metadata, folder = pickle.load(source)
    recorder = TelemetryRecorder(scenario, out_dir, key=key, formats=formats, metadata=metadata, **folder)
    closed = False
    while True:
        try:
            item = pickle.load(source)
        except EOFError:  # the run went away: keep what came
            if not closed:
                recorder.close()
            if recorder.rows:
                recorder.finish({"error": "the run's process ended before the run did"}, complete=False)
            else:
                recorder.abort()
            return
        if isinstance(item, tuple) and item and item[0] == "close":
            recorder.close()
            closed = True
            pickle.dump(recorder.stats(), sink)
            sink.flush()
        elif isinstance(item, tuple) and item and item[0] == "finish":
            pickle.dump(recorder.finish(item[1], item[2]), sink)
            sink.flush()
            return
        elif isinstance(item, tuple) and item and item[0] == "abort":
            recorder.abort()
            return
        else:
            recorder.feed(item)


class RecorderProcess:
    """TelemetryRecorder in a process of its own (the same interface: feed,
    close, finish, abort; messages, texts, rows, alignment, signatures,
    named_ints, positions_without_attitude after close); the sinks stay here.

    The pipe to it is written by a thread of its own: a Ctrl-C is raised in
    the main thread only (even between two writes of one buffered flush),
    so an item always goes down whole -- half a pickle would leave the
    recorder waiting for the rest and the run for its answer.  The queue is
    short, so a recorder that falls behind holds the run back instead of
    filling memory."""

    QUEUE_BATCHES = 4

    def __init__(self, s: sc.Scenario, out_dir: Path | None, sinks: list[TelemetrySink] | None = None,
                 key: bytes | None = None, formats: Sequence[str] = ("csv",), metadata: Mapping | None = None,
                 kind: str = "hil", name: str | None = None, truth: TruthSource | None = None):
        self.process = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE)
        self._queue: queue.Queue = queue.Queue(maxsize=self.QUEUE_BATCHES)
        self._write_error: BaseException | None = None
        self._writer = threading.Thread(target=self._write_items, name="rins-recorder-pipe", daemon=True)
        self._writer.start()
        folder = {"kind": kind, "name": name, "truth": truth}
        self._send((s, out_dir, key, tuple(formats), dict(metadata or {}), folder))
        self.sinks = list(sinks or [])
        self.messages = self.rows = self.positions_without_attitude = 0
        self.texts: list[str] = []
        self.alignment: dict = {}
        self.signatures: dict = {}
        self.named_ints: dict[str, int] = {}
        self._closed = self._ended = False

    def _write_items(self) -> None:
        """The writer thread: each item pickled down the pipe; _END_OF_PIPE closes it."""
        stdin = self.process.stdin
        assert stdin is not None
        while True:
            item = self._queue.get()
            try:
                if item is _END_OF_PIPE:
                    stdin.close()
                    return
                pickle.dump(item, stdin)
                stdin.flush()
            except OSError as exc:  # the recorder is gone: _answer says so
                self._write_error = exc
                return

    def _send(self, item) -> None:
        """The item to the writer thread (waiting while the queue is full);
        nothing once the writer has stopped on an error (_answer tells it)."""
        while self._writer.is_alive():
            try:
                self._queue.put(item, timeout=0.5)
                return
            except queue.Full:
                continue

    def _end(self) -> None:
        self._send(_END_OF_PIPE)
        self._writer.join(timeout=60)
        self.process.wait(timeout=60)

    def _answer(self):
        assert self.process.stdout is not None
        try:
            return pickle.load(self.process.stdout)
        except EOFError:
            write_error = f" ({self._write_error})" if self._write_error else ""
            raise RuntimeError(f"the telemetry recorder process ended (exit code {self.process.wait()}); "
                               f"its error is on stderr{write_error}") from None

    def feed(self, datagrams: list[tuple[float, bytes, tuple]]) -> None:
        if not datagrams or self._closed:
            return
        for timestamp, data, _ in datagrams:
            for sink in self.sinks:
                sink.write(timestamp, data)
        self._send([(t, d, ()) for t, d, _ in datagrams])

    def close(self) -> ParsedStream:
        stream = ParsedStream()
        if self._closed:
            return stream
        self._closed = True
        for sink in self.sinks:
            sink.close()
        self._send(("close",))
        stats = self._answer()
        self.messages, self.texts, self.rows = stats["messages"], stats["texts"], stats["rows"]
        self.alignment, self.signatures, self.named_ints = stats["alignment"], stats["signatures"], stats["named_ints"]
        self.positions_without_attitude = stats["positions_without_attitude"]
        stream.lost, stream.bad_data = stats["lost"], stats["bad_data"]
        return stream

    def finish(self, extra: Mapping | None = None, complete: bool = True) -> dict:
        self.close()
        self._ended = True
        self._send(("finish", dict(extra or {}), complete))
        run = self._answer()
        self._end()
        return run

    def abort(self) -> None:
        if self._ended:
            return
        self._ended = True
        self._send(("abort",))
        self._end()


if __name__ == "__main__":
    _recorder_main()
