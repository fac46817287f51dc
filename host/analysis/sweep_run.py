"""Running a design's points on a cluster and the table they make.

    result = run_sweep(points, out_dir, client, on_event)
    write_table(out_dir / "sweep.parquet", design, table_rows(points, result), fingerprint)

Runs already in out_dir/runs (batch/store.py) are not run again; each run
that finishes is written there at once, so a sweep stopped at any moment
(Ctrl-C, SIGKILL, a lost node) loses at most the runs in flight.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa

from ..batch import store
from ..batch.execute import RunFailure, run_specs
from ..batch.fingerprint import Fingerprint, file_sha256
from ..batch.runs import RunOutcome, RunSpec
from .sweep import ANGLE_NAMES, Design, Point

TABLE_NAME = "sweep.parquet"
STATUS_OK, STATUS_FAILED, STATUS_INVALID = "ok", "failed", "invalid"

POINT_COLUMNS = (
    store.Column("point", pa.int64(), "", "the point's index in the design (angle set slowest, then rotation, "
                 "error set, replicate)"),
    store.Column("status", pa.string(), "", "ok | failed (the run raised, or its worker died) | invalid (not run: "
                 "the installation is near-singular)"),
    store.Column("error", pa.string(), "", "why it failed or is invalid, one line (null when ok)"),
    *(store.Column(f"{name}_deg", pa.float64(), "deg", f"installation angle {name} (the paper's alpha_i / beta_i)")
      for name in ANGLE_NAMES),
    store.Column("rotation", pa.string(), "", "the rotation scheme's name in the design"),
    store.Column("errors", pa.string(), "", "the error set's name in the design"),
    store.Column("replicate", pa.int64(), "", "noise replicate 0 .. seeds-1"),
    store.Column("seed", pa.int64(), "", "the run's random seed (base seed + replicate)"),
)
TABLE_COLUMNS = POINT_COLUMNS + store.RUN_SCHEMA_COLUMNS


@dataclass
class SweepResult:
    rows: dict[str, dict] = field(default_factory=dict)  # key -> run row (store.RUN_COLUMNS)
    failures: dict[str, str] = field(default_factory=dict)  # key -> error line
    reused: int = 0  # runs found in the output folder
    stale: int = 0  # runs there made with another library or sources (run again)
    ran: int = 0


def unique_specs(points: list[Point]) -> list[RunSpec]:
    seen: dict[str, RunSpec] = {}
    for p in points:
        if p.spec is not None:
            seen.setdefault(p.spec.key, p.spec)
    return list(seen.values())


def finished_runs(points: list[Point], out_dir: Path, fingerprint: Fingerprint) -> tuple[dict[str, dict], int]:
    """The runs of these points already in out_dir (made with this
    fingerprint), and the number of stale ones."""
    return store.RunStore(out_dir, fingerprint).load(s.key for s in unique_specs(points))


def run_sweep(points: list[Point], out_dir: Path, client,
              on_event: Callable[[RunSpec, RunOutcome | RunFailure], None] | None = None) -> SweepResult:
    """Runs the points' specs not yet in out_dir on the client's cluster
    (None: there must be nothing left to run)."""
    from ..batch.fingerprint import local

    fingerprint = client.rins_fingerprint if client is not None else local()
    runs = store.RunStore(out_dir, fingerprint)
    specs = unique_specs(points)
    result = SweepResult()
    result.rows, result.stale = runs.load(s.key for s in specs)
    result.reused = len(result.rows)
    todo = [s for s in specs if s.key not in result.rows]

    def done(spec: RunSpec, item: RunOutcome | RunFailure) -> None:
        if isinstance(item, RunFailure):
            result.failures[spec.key] = item.error
        else:
            result.rows[spec.key] = runs.put(item)
            result.ran += 1
        if on_event is not None:
            on_event(spec, item)

    if todo:
        run_specs(client, todo, on_event=done)
    return result


def point_row(p: Point) -> dict:
    row = {"point": p.index, "rotation": p.rotation, "errors": p.errors, "replicate": p.replicate, "seed": p.seed,
           "key": p.key or None}
    row.update({f"{n}_deg": p.angles_deg[n] for n in ANGLE_NAMES})
    return row


def table_rows(points: list[Point], result: SweepResult) -> list[dict]:
    """One row per point, in the design's order."""
    rows = []
    for p in points:
        row = point_row(p)
        if p.spec is None:
            row.update(status=STATUS_INVALID, error=p.invalid)
        elif p.key in result.rows:
            row.update(result.rows[p.key], status=STATUS_OK, error=None)
        else:
            row.update(status=STATUS_FAILED, error=result.failures.get(p.key, "not run (interrupted)"))
        rows.append(row)
    return rows


def write_table(path: Path, design: Design, rows: list[dict], fingerprint: Fingerprint) -> None:
    metadata = {"rins.design": design.name, "rins.design_file": str(design.path),
                "rins.design_sha256": file_sha256(design.path), "rins.base_scenario": str(design.base),
                "rins.kind": design.kind, "rins.triads": design.triads,
                "rins.library_sha256": fingerprint.library_sha256, "rins.python_sha256": fingerprint.python_sha256}
    store.write_rows(path, TABLE_COLUMNS, rows, metadata)


def failure_summary(rows: list[dict], limit: int = 5) -> list[str]:
    """Lines that tell the failed and invalid points, grouped by reason."""
    bad = [r for r in rows if r["status"] != STATUS_OK]
    if not bad:
        return []
    by_reason = Counter((r["status"], r["error"]) for r in bad)
    lines = []
    for (status, reason), count in by_reason.most_common(limit):
        example = [r["point"] for r in bad if (r["status"], r["error"]) == (status, reason)][:5]
        lines.append(f"  {count} {status}: {reason} (points {', '.join(map(str, example))}"
                     f"{', ...' if count > len(example) else ''})")
    if len(by_reason) > limit:
        lines.append(f"  ... and {len(by_reason) - limit} other reasons (the table's error column)")
    return lines
