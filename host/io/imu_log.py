"""Recorded IMU logs in, for `rins replay` (schema: docs/outputs.md).

Two kinds of log:

* a table (CSV or Parquet), one row a sample, columns named in the output
  vocabulary -- the suffix declares the unit:

      time_s                          the sample's time stamp, any origin, uniform at the scenario's rate
      gyro_1_<u>, gyro_2_<u>, gyro_3_<u>     u: count | rad (increment over the step) | radps, degps, degph (rate)
      accel_1_<u>, accel_2_<u>, accel_3_<u>  u: count | mps (increment) | mps2, g, mgal (specific force)
      encoder_<u>                     optional turntable angle, u: rad | deg | count (2^32 a turn); absent: 0
      lat_deg lon_deg height_m ve_mps vn_mps vu_mps roll_deg pitch_deg yaw_deg
                                      optional truth (all nine or none), ENU

  Axes 1..3 are the three real (non-orthogonal) sensitive axes, as in the
  IMU_SAMPLE frame.  A row stamped time_s = 0 is the instant before the
  first step: its encoder reading starts the navigation, its sensor columns
  are not used (step k covers (t_{k-1}, t_k]; docs/frames.md).

* a CAN log of the DBC's frames (candump -L .log, .asc, .blf, .trc, .mf4 or
  python-can's CSV; python-can's can.LogReader): IMU_SAMPLE (raw counts) and
  TT_ENCODER by seq, decoded with the DBC (host/link/dbc.py).  Sample k is at
  k T.  Missing samples are filled as the firmware fills them (the previous
  increments held) and counted; so are missing encoder readings.

Counts are what the core takes; SI values are divided by the scenario's lsb
(and rates multiplied by the step), without rounding, so no quantisation is
added.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..sim import units
from .navigation import NavStates
from .table import TableError
from .vocabulary import UNITS, to_si

CAN_LOG_SUFFIXES = (".log", ".asc", ".blf", ".trc", ".mf4")
TRUTH_COLUMNS = ("lat_deg", "lon_deg", "height_m", "ve_mps", "vn_mps", "vu_mps", "roll_deg", "pitch_deg", "yaw_deg")
# The dimension of each sensor's columns says what they hold (None: counts).
SENSOR_QUANTITIES = {
    "gyro": {None: "counts", "angle": "increment", "rate": "rate"},
    "accel": {None: "counts", "speed": "increment", "acceleration": "rate"},
}
COUNT_LIMIT = 2.0**31  # the core's RINS_LIMIT_COUNT: |count| beyond it is a rejected sample (test_constants.py)
TIME_TOLERANCE = 0.25  # a step may differ from T by a quarter step (logger jitter); more is a gap


class LogError(TableError):
    """A log that cannot be replayed; the message names the file, the column or row, and what is wrong."""


# What a replayed log's navigation is compared with: the log's own truth
# columns, the scenario's trajectory (a log this simulator recorded), or
# nothing.  Here, with the log, so that the HIL recorder process (which
# checks it) need not import the SIL core and the simulator to know it.
TRUTH_SOURCES = ("log", "scenario", "none")


def runs_past_truth(path, duration_s: float) -> str:
    """What a log longer than the scenario's truth is told (SIL and firmware replay)."""
    return (f"{path}: the log runs past the scenario's {duration_s:g} s, the truth's end "
            "(give the scenario a longer duration, or --duration)")


@dataclass
class ImuChunk:
    first_step: int  # step number of the chunk's first sample (1-based)
    gyro_counts: np.ndarray  # (n, 3)
    accel_counts: np.ndarray  # (n, 3)
    encoder_rad: np.ndarray  # (n,)
    truth: NavStates | None = None

    @property
    def n(self) -> int:
        return self.encoder_rad.shape[0]


@dataclass
class ImuLog:
    """An opened log: what it holds, and its samples in chunks."""

    path: Path
    kind: str  # "table" | "can"
    has_truth: bool
    initial_encoder_rad: float
    notes: list[str] = field(default_factory=list)
    samples: int | None = None  # when the log says (CAN logs, Parquet), for progress bars
    _chunks: Iterator[ImuChunk] | None = None
    counts: dict[str, int] = field(default_factory=dict)

    def chunks(self) -> Iterator[ImuChunk]:
        yield from self._chunks or ()


def _is_can_csv(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.readline().startswith(b"timestamp,arbitration_id")


def open_imu_log(path: Path, scenario, chunk_rows: int = 50_000) -> ImuLog:
    """The log at path, checked against the scenario (rate, lsb); LogError when it cannot be replayed."""
    path = Path(path)
    if path.is_dir():
        raise LogError(f"{path}: is a folder, not a log")
    if not path.exists():
        raise LogError(f"{path}: no such log")
    if path.suffix.lower() in CAN_LOG_SUFFIXES or (path.suffix.lower() == ".csv" and _is_can_csv(path)):
        return _open_can_log(path, scenario, chunk_rows)
    if path.suffix.lower() in (".csv", ".parquet"):
        return _open_table_log(path, scenario, chunk_rows)
    raise LogError(f"{path}: unknown log type {path.suffix or '(no suffix)'!r}: a table (.csv, .parquet) "
                   f"or a CAN log ({', '.join(CAN_LOG_SUFFIXES)})")


# ------------------------------------------------------------------ tables


def sensor_columns(names: list[str], sensor: str, path: Path) -> tuple[list[str], str, str]:
    """The three columns of a sensor, their unit suffix and what they hold."""
    kinds = SENSOR_QUANTITIES[sensor]
    allowed = ", ".join(s for s, u in UNITS.items() if u.dimension in kinds)
    found = []
    for axis in (1, 2, 3):
        prefix = f"{sensor}_{axis}_"
        cols = [n for n in names if n.startswith(prefix)]
        if not cols:
            raise LogError(f"{path}: no column {prefix}<unit> (expected {sensor}_1_<unit>, {sensor}_2_<unit>, "
                           f"{sensor}_3_<unit>; unit one of {allowed})")
        if len(cols) > 1:
            raise LogError(f"{path}: {len(cols)} columns for {sensor} axis {axis} ({', '.join(cols)}): keep one")
        found.append(cols[0])
    suffixes = [c.rsplit("_", 1)[1] for c in found]
    for col, suffix in zip(found, suffixes):
        if suffix not in UNITS or UNITS[suffix].dimension not in kinds:
            raise LogError(f"{path}: column {col!r}: a {sensor} column's unit is one of {allowed}, not {suffix!r}")
    if len(set(suffixes)) != 1:
        raise LogError(f"{path}: {sensor} columns in different units ({', '.join(found)}): use one unit for all three")
    return found, suffixes[0], kinds[UNITS[suffixes[0]].dimension]


def to_counts(values: np.ndarray, column: str, quantity: str, lsb: float, step_s: float) -> np.ndarray:
    """Counts over the step from counts, an SI increment or a rate."""
    if quantity == "counts":
        return values
    si = to_si(column, values)
    return (si * step_s if quantity == "rate" else si) / lsb


def _encoder_column(names: list[str], path: Path) -> str | None:
    cols = [n for n in names if n.startswith("encoder_")]
    if not cols:
        return None
    if len(cols) > 1 or cols[0] not in ("encoder_rad", "encoder_deg", "encoder_count"):
        raise LogError(f"{path}: encoder column(s) {', '.join(cols)}: one of encoder_rad, encoder_deg, encoder_count")
    return cols[0]


def _encoder_rad(values: np.ndarray, column: str) -> np.ndarray:
    if column == "encoder_count":
        return values * _encoder_scale()
    return to_si(column, values)


def _encoder_scale() -> float:
    from ..link import dbc

    return float(dbc.database().get_message_by_name("TT_ENCODER").get_signal_by_name("angle").scale)


def _truth_states(cols: dict[str, np.ndarray]) -> NavStates:
    deg = units.DEG
    return NavStates(cols["lat_deg"] * deg, cols["lon_deg"] * deg, cols["height_m"],
                     np.column_stack([cols["ve_mps"], cols["vn_mps"], cols["vu_mps"]]),
                     cols["roll_deg"] * deg, cols["pitch_deg"] * deg, cols["yaw_deg"] * deg)


def _batches(path: Path, chunk_rows: int):
    """Record batches of a CSV (streamed) or Parquet file."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    try:
        if path.suffix.lower() == ".parquet":
            yield from pq.ParquetFile(path).iter_batches(batch_size=chunk_rows)
        else:
            reader = pcsv.open_csv(path, read_options=pcsv.ReadOptions(block_size=1 << 22),
                                   convert_options=pcsv.ConvertOptions(strings_can_be_null=True))
            yield from reader
    except (pa.ArrowInvalid, pa.ArrowTypeError, OSError) as exc:
        raise LogError(f"{path}: not a readable table: {str(exc).strip().splitlines()[0]}") from None


def _open_table_log(path: Path, s, chunk_rows: int) -> ImuLog:
    from .table import numeric_columns

    batches = _batches(path, chunk_rows)
    try:
        first = next(batches)
    except StopIteration:
        raise LogError(f"{path}: the table is empty") from None
    names = list(first.schema.names)
    if "time_s" not in names:
        raise LogError(f"{path}: no column time_s (the sample time stamps, in s)")
    gyro_cols, gyro_unit, gyro_kind = sensor_columns(names, "gyro", path)
    accel_cols, accel_unit, accel_kind = sensor_columns(names, "accel", path)
    encoder_col = _encoder_column(names, path)
    truth_present = [c for c in TRUTH_COLUMNS if c in names]
    if truth_present and len(truth_present) != len(TRUTH_COLUMNS):
        missing = [c for c in TRUTH_COLUMNS if c not in names]
        raise LogError(f"{path}: truth columns incomplete: {', '.join(missing)} missing (give all nine or none)")
    wanted = ["time_s", *gyro_cols, *accel_cols, *([encoder_col] if encoder_col else []), *truth_present]
    ignored = [n for n in names if n not in wanted]
    step = s.step_s
    log = ImuLog(path, "table", bool(truth_present), 0.0)
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        log.samples = pq.ParquetFile(path).metadata.num_rows
    log.notes.append(f"gyro as {gyro_kind} ({gyro_unit}), accelerometers as {accel_kind} ({accel_unit})")
    if ignored:
        log.notes.append(f"columns not used: {', '.join(ignored)}")
    if encoder_col is None:
        log.notes.append("no encoder column: the turntable angle is taken as 0 (an IMU fixed to the vehicle)")

    def arrays(batch) -> dict[str, np.ndarray]:
        import pyarrow as pa

        return numeric_columns(pa.Table.from_batches([batch]), path, wanted)

    cols = arrays(first)
    if encoder_col is not None:
        log.initial_encoder_rad = float(_encoder_rad(cols[encoder_col][:1], encoder_col)[0])
    state: dict[str, Any] = {"step": 1, "row": 1, "last_t": None,
                             "skip": bool(cols["time_s"].size and cols["time_s"][0] == 0.0)}
    if state["skip"]:
        log.notes.append("the row at time_s = 0 is the start (its encoder reading starts the navigation)")
        if log.samples is not None:
            log.samples -= 1  # the start row is not a sample

    def emit(c: dict[str, np.ndarray]) -> Iterator[ImuChunk]:
        t = c["time_s"]
        rows = np.arange(state["row"], state["row"] + t.size)
        state["row"] += t.size
        _check_times(t, state["last_t"], rows, step, path)
        if t.size:
            state["last_t"] = float(t[-1])
        if state["skip"]:
            c = {k: v[1:] for k, v in c.items()}
            rows = rows[1:]
            state["skip"] = False
        n = c["time_s"].size
        if n == 0:
            return
        gyro = np.column_stack([to_counts(c[k], k, gyro_kind, s.gyro.lsb, step) for k in gyro_cols])
        accel = np.column_stack([to_counts(c[k], k, accel_kind, s.accel.lsb, step) for k in accel_cols])
        for name, counts in (("gyro", gyro), ("accel", accel)):
            bad = ~(np.abs(counts) <= COUNT_LIMIT)
            if bad.any():
                i = int(np.argmax(bad.any(axis=1)))
                value = counts[i][bad[i]][0]
                what = "is not a number" if not np.isfinite(value) else "is beyond the core's range of ±2^31 counts"
                raise LogError(f"{path}: data row {rows[i]}: {name} value {value:.6g} counts {what} "
                               f"(check the unit, or the scenario's {name} lsb)")
        encoder = _encoder_rad(c[encoder_col], encoder_col) if encoder_col else np.zeros(n)
        truth = _truth_states(c) if truth_present else None
        first_step = state["step"]
        state["step"] += n
        yield ImuChunk(first_step, gyro, accel, encoder, truth)

    def chunks() -> Iterator[ImuChunk]:
        yield from emit(cols)
        for batch in batches:
            yield from emit(arrays(batch))

    log._chunks = chunks()
    return log


def _check_times(t: np.ndarray, last: float | None, rows: np.ndarray, step: float, path: Path) -> None:
    """Uniform time stamps at the scenario's step (within TIME_TOLERANCE)."""
    if not np.all(np.isfinite(t)):
        i = int(np.argmax(~np.isfinite(t)))
        raise LogError(f"{path}: data row {rows[i]}: time_s {t[i]} is not a number")
    full = np.concatenate([[last], t]) if last is not None else t
    d = np.diff(full)
    bad = np.abs(d - step) > TIME_TOLERANCE * step
    if bad.any():
        i = int(np.argmax(bad))
        row = rows[i] if last is not None else rows[i + 1]
        what = ("goes back" if d[i] <= 0 else
                f"jumps by {d[i]:.6g} s ({d[i] / step:.3g} steps)")
        raise LogError(f"{path}: data row {row}: time_s {what} after {full[i]:.6f} s; the scenario's IMU steps "
                       f"every {step:.6g} s ({1 / step:g} Hz): a gap or another rate (set the scenario's rate)")


# --------------------------------------------------------------- CAN logs


def _open_can_log(path: Path, s, chunk_rows: int) -> ImuLog:
    import can

    from ..link import dbc

    codec = dbc.codec()
    id_imu, id_encoder = codec.frame_id("IMU_SAMPLE"), codec.frame_id("TT_ENCODER")
    imu: dict[int, tuple] = {}
    encoder: dict[int, float] = {}
    counts = {"frames": 0, "imu_duplicate": 0, "malformed": 0, "other_frames": 0}
    try:
        reader = can.LogReader(str(path))
        for msg in reader:
            counts["frames"] += 1
            fid = msg.arbitration_id
            if fid not in (id_imu, id_encoder) or msg.is_error_frame or msg.is_remote_frame:
                counts["other_frames"] += 1
                continue
            try:
                values = codec.decode(fid, bytes(msg.data))
            except dbc.MalformedFrame:
                counts["malformed"] += 1
                continue
            seq = int(values["seq"])
            if fid == id_imu:
                if seq in imu:
                    counts["imu_duplicate"] += 1
                    continue
                imu[seq] = tuple(values[k] for k in ("dtheta_1", "dtheta_2", "dtheta_3", "dv_1", "dv_2", "dv_3"))
            else:
                encoder.setdefault(seq, float(values["angle"]))
    except (ValueError, OSError, EOFError) as exc:
        raise LogError(f"{path}: not a readable CAN log: {exc}") from None
    if not imu:
        raise LogError(f"{path}: no IMU_SAMPLE frames (id 0x{id_imu:03X}) in {counts['frames']} frames")
    first, last = min(imu), max(imu)
    if last - first + 1 > 2 * len(imu):
        # (a stray frame's seq would make the fill below allocate the whole span)
        raise LogError(f"{path}: IMU_SAMPLE seq spans {first}..{last} but the log has {len(imu)} of those "
                       f"{last - first + 1} samples: more than half missing (frames of another run mixed in?)")
    seqs = np.arange(first, last + 1)
    raw = np.full((seqs.size, 6), np.nan)
    have = np.array([k - first for k in imu])
    raw[have] = np.array(list(imu.values()), dtype=float)
    missing = int(np.isnan(raw[:, 0]).sum())
    for i in range(1, seqs.size):  # the firmware's fill: the previous increments held
        if np.isnan(raw[i, 0]):
            raw[i] = raw[i - 1]
    enc = np.array([encoder.get(int(k), np.nan) for k in seqs])
    encoder_missing = int(np.isnan(enc).sum())
    if np.isnan(enc[0]):
        enc[0] = 0.0
    for i in range(1, enc.size):
        if np.isnan(enc[i]):
            enc[i] = enc[i - 1]
    log = ImuLog(path, "can", False, float(enc[0]), samples=int(seqs.size))
    log.counts = {**counts, "imu_samples": len(imu), "imu_missing_filled": missing,
                  "encoder_missing_held": encoder_missing}
    log.notes.append(f"{len(imu)} IMU_SAMPLE frames, seq {first}..{last}")
    if first != 1:
        log.notes.append(f"the log starts at seq {first}: replayed as step 1")
    for key, text in (("imu_missing_filled", "missing IMU samples filled with the previous increments"),
                      ("encoder_missing_held", "missing encoder readings held"),
                      ("imu_duplicate", "repeated IMU samples dropped"), ("malformed", "malformed frames ignored")):
        if log.counts.get(key):
            log.notes.append(f"{log.counts[key]} {text}")

    def chunks() -> Iterator[ImuChunk]:
        for a in range(0, seqs.size, chunk_rows):
            b = min(seqs.size, a + chunk_rows)
            yield ImuChunk(a + 1, raw[a:b, :3], raw[a:b, 3:], enc[a:b])

    log._chunks = chunks()
    return log
