"""A sweep's results in Parquet (pyarrow): one file per finished run, then
one table.

    out/runs/<key>.parquet   one row: a run's figures, written when it ends
                             (atomically: a run killed half way leaves none)
    out/sweep.parquet        every point of the design, one row each

A sweep started again with the same output folder reads runs/ first and
runs only the keys not there (or made by another library or other sources:
those are counted as stale and run again).  Failed runs leave no file and
are tried again.  Every column carries its unit in the Parquet field
metadata ("unit"), and the table its provenance in the schema metadata.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from .fingerprint import Fingerprint
from .runs import METRICS, RunOutcome

RUN_FOLDER = "runs"

# A run file's columns beside METRICS: (name, arrow type, unit, meaning)
RUN_COLUMNS = (
    ("key", pa.string(), "", "the run's key: a hash of its inputs (scenario, seed, variant)"),
    *((name, pa.int64() if unit == "count" else pa.float64(), unit, meaning) for name, unit, meaning in METRICS),
    ("wall_s", pa.float64(), "s", "the run's wall-clock time on its worker"),
    ("cpu_s", pa.float64(), "s", "the run's CPU time on its worker"),
    ("worker", pa.string(), "", "host:pid of the worker process that ran it"),
    ("library_sha256", pa.string(), "", "sha256 of the librins.so it ran with"),
    ("python_sha256", pa.string(), "", "sha256 of the rins Python sources it ran with"),
    ("finished_unix_s", pa.float64(), "s", "when it finished (Unix time)"),
)


@dataclass(frozen=True)
class Column:
    name: str
    type: pa.DataType
    unit: str = ""
    meaning: str = ""

    def field(self) -> pa.Field:
        return pa.field(self.name, self.type, nullable=True,
                        metadata={"unit": self.unit, "description": self.meaning})


RUN_SCHEMA_COLUMNS = tuple(Column(*c) for c in RUN_COLUMNS)


def schema(columns: Sequence[Column], metadata: dict[str, Any] | None = None) -> pa.Schema:
    meta = {k: json.dumps(v) for k, v in (metadata or {}).items()}
    return pa.schema([c.field() for c in columns], metadata=meta)


def write_rows(path: Path, columns: Sequence[Column], rows: Iterable[dict],
               metadata: dict[str, Any] | None = None) -> None:
    """A table of `rows` (dicts; a missing value is null), written atomically."""
    rows = list(rows)
    s = schema(columns, metadata)
    table = pa.Table.from_pydict({c.name: [r.get(c.name) for r in rows] for c in columns}, schema=s)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def read_rows(path: Path) -> list[dict]:
    return pq.read_table(path).to_pylist()


class RunStore:
    """The finished runs of an output folder (runs/<key>.parquet)."""

    def __init__(self, folder: Path, fingerprint: Fingerprint):
        self.folder = folder / RUN_FOLDER
        self.fingerprint = fingerprint

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.parquet"

    def load(self, keys: Iterable[str]) -> tuple[dict[str, dict], int]:
        """({key: row} of the keys already run with this fingerprint, number of stale ones)."""
        done: dict[str, dict] = {}
        stale = 0
        for key in keys:
            path = self.path(key)
            if not path.exists():
                continue
            try:
                row = read_rows(path)[0]
            except (OSError, pa.ArrowException, IndexError):
                stale += 1  # unreadable: run again
                continue
            if (row.get("library_sha256"), row.get("python_sha256")) == (
                    self.fingerprint.library_sha256, self.fingerprint.python_sha256):
                done[key] = row
            else:
                stale += 1
        return done, stale

    def put(self, outcome: RunOutcome) -> dict:
        """Writes a finished run; returns its row."""
        row = {"key": outcome.key, **outcome.metrics, "wall_s": outcome.wall_s, "cpu_s": outcome.cpu_s,
               "worker": outcome.worker, "library_sha256": self.fingerprint.library_sha256,
               "python_sha256": self.fingerprint.python_sha256, "finished_unix_s": time.time()}
        self.folder.mkdir(parents=True, exist_ok=True)  # (here, not before: a --dry-run writes nothing)
        write_rows(self.path(outcome.key), RUN_SCHEMA_COLUMNS, [row])
        return row
