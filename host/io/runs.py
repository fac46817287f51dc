"""A run's folder: its tables (errors, navigation, truth) and run.json --
the same layout for `rins sil`, `rins replay` and `rins hil` -- and
reading any run folder back for plots.

    RUN_DIR/errors.csv|.parquet + errors.json    estimate - truth (ERROR_COLUMNS)
    RUN_DIR/navigation.*                         what the navigator said (NAVIGATION_COLUMNS)
    RUN_DIR/truth.*                              the truth at the same instants
    RUN_DIR/run.json                             kind, name, summary, the tables' files, extras

RunRecorder streams the tables chunk by chunk and keeps of them only the
summary's running figures (navigation.RunningSummary) and the last two
chunks, so its memory does not grow with the run (a 24 h HIL run); without
a folder it keeps the error table in memory instead (errors()).  It removes
the tables if the run fails, so a folder holds a whole run or nothing -- but
for an interrupted run (Ctrl-C), whose outputs so far are kept, every table
and run.json marked complete = false.
"""

from __future__ import annotations

import copy
import json
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .navigation import NavStates, RunningSummary, error_table, navigation_table, summarise
from .table import Table, TableError, TableWriter, find_table, read_table
from .vocabulary import ERROR_COLUMNS, ERROR_DEFINITION, MAVLINK_RESOLUTION, NAVIGATION_COLUMNS

RUN_FORMAT = "rins run 1"
TABLES = ("errors", "navigation", "truth")


class RunRecorder:
    """The tables and the summary of one run; out_dir None writes no table
    and keeps the error table in memory instead (errors(); keep_errors says
    otherwise)."""

    RECENT_CHUNKS = 2  # kept whole: an interruption cuts the tables inside the last chunk at most

    def __init__(self, out_dir: Path | None, kind: str, name: str, resolution: Mapping[str, float],
                 formats: Sequence[str] = ("csv",), metadata: Mapping | None = None, tables: Sequence[str] = TABLES,
                 keep_errors: bool | None = None):
        self.out_dir, self.kind, self.name = out_dir, kind, name
        self.resolution = dict(resolution)
        self.metadata = {"kind": kind, "name": name, **(metadata or {})}
        self.keep_errors = out_dir is None if keep_errors is None else keep_errors
        self._errors: list[dict[str, np.ndarray]] = []  # every chunk, with keep_errors
        self._summary = RunningSummary()  # the chunks before the recent ones
        self._recent: deque[dict[str, np.ndarray]] = deque()
        self.writers: dict[str, TableWriter] = {}
        if out_dir is not None:
            columns = {"errors": ERROR_COLUMNS, "navigation": NAVIGATION_COLUMNS, "truth": NAVIGATION_COLUMNS}
            for t in tables:
                self.writers[t] = TableWriter(out_dir / t, columns[t], formats, resolution, self.metadata,
                                              definition=ERROR_DEFINITION if t == "errors" else None)

    @property
    def rows(self) -> int:
        """Rows of the error table so far (outputs with a truth)."""
        return self._summary.rows + sum(len(e["time_s"]) for e in self._recent)

    def add(self, time_s: np.ndarray, estimate: NavStates, truth: NavStates | None) -> None:
        """One chunk of outputs: the navigator's states and (when known) the truth's."""
        if "navigation" in self.writers:
            self.writers["navigation"].append(navigation_table(time_s, estimate))
        if truth is None:
            return
        errors = error_table(time_s, estimate, truth)
        if self.keep_errors:
            self._errors.append(errors)
        self._recent.append(errors)
        if len(self._recent) > self.RECENT_CHUNKS:
            self._summary.add(self._recent.popleft())
        if "truth" in self.writers:
            self.writers["truth"].append(navigation_table(time_s, truth))
        if "errors" in self.writers:
            self.writers["errors"].append(errors)

    def errors(self) -> dict[str, np.ndarray]:
        """The whole error table (keep_errors only)."""
        if not self.keep_errors:
            raise RuntimeError("RunRecorder: the error table is on disk, not kept (keep_errors=False)")
        if not self._errors:
            return {c.name: np.zeros(0) for c in ERROR_COLUMNS}
        return {k: np.concatenate([e[k] for e in self._errors]) for k in self._errors[0]}

    def summary(self, rows: int | None = None) -> dict | None:
        """The run's figures (navigation.SUMMARY_KEYS) over its first `rows`
        error rows (default all), None without a truth."""
        total = self.rows
        rows = total if rows is None else min(rows, total)
        if rows == 0:
            return None
        running = copy.deepcopy(self._summary)
        for chunk in self._recent:
            take = rows - running.rows
            if take <= 0:
                break  # (cut before the recent chunks: cannot happen, see finish)
            running.add({k: v[:take] for k, v in chunk.items()})
        return running.result(self.resolution)

    def finish(self, extra: Mapping | None = None, complete: bool = True) -> dict:
        """Closes the tables, writes run.json; returns its contents."""
        # An interrupted run: every table cut to the rows they all have (one can be a chunk ahead;
        # the error table is appended last, so the cut falls inside its last chunk at most).
        common = None if complete else min((w.whole_rows() for w in self.writers.values()), default=0)
        closed = {t: (w.close() if complete else w.abort(keep=True, max_rows=common)) for t, w in self.writers.items()}
        kept = self.writers["errors"].rows if not complete and "errors" in self.writers else None
        files = {t: {k: v.name for k, v in f.items()} for t, f in closed.items()}
        run = {"format": RUN_FORMAT, **self.metadata, "complete": complete, "summary": self.summary(kept),
               "tables": files, **(extra or {})}
        if self.out_dir is not None:
            (self.out_dir / "run.json").write_text(json.dumps(run, indent=2, default=str) + "\n")
        return run

    def abort(self) -> None:
        for w in self.writers.values():
            w.abort()

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            return
        rows = max((w.rows for w in self.writers.values()), default=0)
        if issubclass(exc_type, KeyboardInterrupt) and rows:
            summary = self.finish(complete=False)["summary"]  # what the user stopped is theirs: kept, marked so
            what = f"the first {summary['duration_s']:g} s" if summary else f"{rows} outputs"
            exc.add_note(f"{what} kept in {self.out_dir}, marked incomplete")
        else:
            self.abort()


# ------------------------------------------------------------------ reading


@dataclass
class Run:
    """A run read back: its name, kind and error table (and run.json)."""

    name: str
    kind: str
    errors: Table
    info: dict = field(default_factory=dict)


class RunError(TableError):
    """A folder or file that is not a run this layer can read."""


def load_run(path: Path) -> Run:
    """A run folder (run.json and errors.*), a HIL folder of the older layout
    (telemetry.csv in NED beside truth.csv), or an error table file."""
    path = Path(path)
    if not path.exists():
        raise RunError(f"{path}: no such run folder or table")
    if path.is_file():
        table = read_table(path)
        _require_errors(table, path)
        meta = table.meta.get("run", {})
        return Run(meta.get("name", path.stem), meta.get("kind", "table"), table, meta)
    info = json.loads((path / "run.json").read_text()) if (path / "run.json").exists() else {}
    try:
        table = read_table(find_table(path / "errors"))
    except TableError:
        if (path / "telemetry.csv").exists() and (path / "truth.csv").exists():
            return _legacy_hil_run(path)
        raise RunError(f"{path}: not a run folder (no errors.csv or errors.parquet, and no HIL telemetry.csv "
                       "beside truth.csv)") from None
    _require_errors(table, path)
    return Run(info.get("name", path.name), info.get("kind", "run"), table, info)


REQUIRED_ERRORS = ("time_s", "dPe_m", "dPn_m")  # the rest is plotted when there


def _require_errors(table: Table, path: Path) -> None:
    missing = [c for c in REQUIRED_ERRORS if c not in table]
    if missing:
        raise RunError(f"{path}: not an error table: no column {', '.join(missing)}")


def _legacy_hil_run(path: Path) -> Run:
    """A HIL folder of the layout before `rins hil` wrote run folders:
    telemetry.csv (MAVLink's NED: vn, ve, vd) and truth.csv (ENU) once a second."""
    from ..sim.units import DEG

    tel, tru = read_table(path / "telemetry.csv"), read_table(path / "truth.csv")
    t = tel["time_s"]
    if not len(t) or not len(tru["time_s"]):
        raise RunError(f"{path}: telemetry.csv or truth.csv has no rows")

    def at_t(name: str, unwrap: bool = False) -> np.ndarray:
        y = tru[name] * DEG if unwrap else tru[name]
        y = np.unwrap(y) if unwrap else y
        return np.interp(t, tru["time_s"], y)

    truth = NavStates(at_t("lat_deg") * DEG, at_t("lon_deg") * DEG, at_t("height_m"),
                      np.column_stack([at_t("ve_mps"), at_t("vn_mps"), at_t("vu_mps")]),
                      at_t("roll_deg", True), at_t("pitch_deg", True), at_t("yaw_deg", True))
    estimate = NavStates(tel["lat_deg"] * DEG, tel["lon_deg"] * DEG, tel["alt_m"],
                         np.column_stack([tel["ve_mps"], tel["vn_mps"], -tel["vd_mps"]]),
                         tel["roll_deg"] * DEG, tel["pitch_deg"] * DEG, tel["yaw_deg"] * DEG)
    errors = error_table(t, estimate, truth)
    res = MAVLINK_RESOLUTION
    return Run(path.name, "hil", Table(errors, {"resolution": res}, path), {"summary": summarise(errors, res)})
