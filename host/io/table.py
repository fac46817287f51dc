"""Tables on disk: CSV with a plain header and/or Parquet, and a sidecar JSON
with what the columns mean -- written in chunks, read back whole.

    with TableWriter(out / "errors", ERROR_COLUMNS, formats=("csv", "parquet"),
                     resolution=SIL_RESOLUTION, metadata={"kind": "sil"}) as table:
        for chunk in ...:
            table.append({"time_s": t, "dPe_m": ..., ...})   # arrays, the column's unit

Memory is one chunk whatever the length of the run (a 24 h HIL run appends
a block at a time); the CSV rows and a Parquet row group go out per chunk.
The files are written as NAME.csv.partial (...) and renamed when the table
is closed, so a run that fails or is interrupted leaves no half table behind
(abort(keep=True) renames what there is and marks it incomplete instead).

The sidecar NAME.json (also stored in the Parquet schema's metadata under
b"rins") holds: the table name, rows, complete, the frame and error
definitions, each column's unit, description and resolution, and the run's
metadata.  A plain CSV header keeps the CSV readable by every tool
(pandas.read_csv, numpy, a spreadsheet) without options.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .vocabulary import ERROR_DEFINITION, FRAME, Column, decimals, unit_of

FORMATS = ("csv", "parquet")
SIDECAR_FORMAT = "rins table 1"


class TableError(ValueError):
    """A table that cannot be read or written as asked; the message names the
    file (and the column or line) and what is wrong."""


def _sidecar(path_stem: Path) -> Path:
    return path_stem.with_name(path_stem.name + ".json")


class TableWriter:
    """Appends chunks of columns to NAME.csv and/or NAME.parquet (see the module doc)."""

    def __init__(self, path_stem: Path, columns: Sequence[Column], formats: Sequence[str] = ("csv",),
                 resolution: Mapping[str, float] | None = None, metadata: Mapping | None = None,
                 frame: str = FRAME, definition: str | None = ERROR_DEFINITION):
        bad = [f for f in formats if f not in FORMATS]
        if bad or not formats:
            raise TableError(f"{path_stem}: formats {list(formats)}: allowed {', '.join(FORMATS)}")
        self.stem = Path(path_stem)
        self.columns = list(columns)
        self.names = [c.name for c in self.columns]
        for c in self.columns:
            unit_of(c.name)  # every column declares its unit
        self.resolution = {n: float((resolution or {}).get(n, 0.0)) for n in self.names}
        self.formats = tuple(formats)
        self.metadata = dict(metadata or {})
        self.frame, self.definition = frame, definition
        self.rows = 0
        self._csv = None
        self._parquet: Any = None  # pyarrow.parquet.ParquetWriter once the first rows come
        self._closed = False
        self._decimals = [decimals(self.resolution[n]) if self.resolution[n] > 0 else None for n in self.names]
        self.stem.parent.mkdir(parents=True, exist_ok=True)
        if "csv" in self.formats:
            self._csv = open(self._partial("csv"), "w", newline="")
            self._csv.write(",".join(self.names) + "\n")

    def _final(self, fmt: str) -> Path:
        return self.stem.with_name(f"{self.stem.name}.{fmt}")

    def _partial(self, fmt: str) -> Path:
        return self.stem.with_name(f"{self.stem.name}.{fmt}.partial")

    # ------------------------------------------------------------ writing

    def append(self, chunk: Mapping[str, np.ndarray]) -> None:
        """One chunk: every column (and no other), equal lengths, in the column's unit."""
        if self._closed:
            raise TableError(f"{self.stem}: table already closed")
        missing = [n for n in self.names if n not in chunk]
        extra = [n for n in chunk if n not in self.names]
        if missing or extra:
            raise TableError(f"{self.stem}: chunk lacks columns {missing}, has unknown columns {extra}")
        data = [self._rounded(n, d, chunk[n]) for n, d in zip(self.names, self._decimals)]
        lengths = {len(x) for x in data}
        if len(lengths) != 1:
            raise TableError(f"{self.stem}: columns of unequal length {sorted(lengths)}")
        n = lengths.pop()
        if n == 0:
            return
        if self._csv is not None:
            fmt = ",".join("%.9g" if d is None else f"%.{d}f" for d in self._decimals)
            np.savetxt(self._csv, np.column_stack(data), fmt=fmt, delimiter=",")
        if "parquet" in self.formats:
            self._write_parquet(data)
        self.rows += n

    def whole_rows(self, max_rows: int | None = None) -> int:
        """After an interruption, which can fall inside a write or between a
        write and the count: the CSV cut after its last whole line (and after
        max_rows rows), the row count taken from what is on disk; returns it."""
        if self._closed or "csv" not in self.formats:
            return self.rows
        if self._csv is not None:
            self._csv.close()
            self._csv = None
        path = self._partial("csv")
        data = path.read_bytes()
        lines = data[:data.rfind(b"\n") + 1].splitlines(keepends=True)  # the header first
        if max_rows is not None:
            lines = lines[:max_rows + 1]
        whole = b"".join(lines)
        if whole != data:
            path.write_bytes(whole)
        self.rows = max(len(lines) - 1, 0)
        return self.rows

    @staticmethod
    def _rounded(name: str, places: int | None, values) -> np.ndarray:
        x = np.asarray(values, dtype=float).reshape(-1)
        return x if places is None else np.round(x, places) + 0.0  # + 0.0: no '-0.000'

    def _write_parquet(self, data: list[np.ndarray]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table({n: x for n, x in zip(self.names, data)})
        if self._parquet is None:
            schema = table.schema.with_metadata({b"rins": json.dumps(self.sidecar(complete=False)).encode()})
            self._parquet = pq.ParquetWriter(self._partial("parquet"), schema)
        self._parquet.write_table(table.replace_schema_metadata(self._parquet.schema.metadata))

    # ----------------------------------------------------------- finishing

    def sidecar(self, complete: bool = True) -> dict:
        return {
            "format": SIDECAR_FORMAT,
            "table": self.stem.name,
            "rows": self.rows,
            "complete": complete,
            "frame": self.frame,
            **({"definition": self.definition} if self.definition else {}),
            "columns": [{"name": c.name, "unit": c.unit.unit, "description": c.description,
                         "resolution": self.resolution[c.name] or None} for c in self.columns],
            "files": [self._final(f).name for f in self.formats],
            "run": self.metadata,
        }

    def _finish(self, complete: bool) -> dict[str, Path]:
        if self._csv is not None:
            self._csv.close()
        if "parquet" in self.formats and self._parquet is None:
            self._write_parquet([np.zeros(0) for _ in self.names])  # an empty table still has its schema
        if self._parquet is not None:
            self._parquet.close()
        files = {}
        for fmt in self.formats:
            os.replace(self._partial(fmt), self._final(fmt))
            files[fmt] = self._final(fmt)
        _sidecar(self.stem).write_text(json.dumps(self.sidecar(complete), indent=2) + "\n")
        files["json"] = _sidecar(self.stem)
        self._closed = True
        return files

    def close(self) -> dict[str, Path]:
        """Renames the files into place and writes the sidecar; returns {format: path}."""
        return self._finish(complete=True)

    def abort(self, keep: bool = False, max_rows: int | None = None) -> dict[str, Path]:
        """After a failure: the partial files removed, or with keep=True kept
        under their names with complete = false in the sidecar (the CSV cut
        to whole rows, at most max_rows of them)."""
        if self._closed:
            return {}
        if keep:
            self.whole_rows(max_rows)
            return self._finish(complete=False)
        if self._csv is not None:
            self._csv.close()
        if self._parquet is not None:
            self._parquet.close()
        for fmt in self.formats:
            self._partial(fmt).unlink(missing_ok=True)
        self._closed = True
        return {}

    def __enter__(self) -> TableWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def write_table(path_stem: Path, columns: Sequence[Column], data: Mapping[str, np.ndarray],
                **kwargs) -> dict[str, Path]:
    """A whole table at once (TableWriter with one chunk)."""
    table = TableWriter(path_stem, columns, **kwargs)
    try:
        table.append(data)
    except BaseException:
        table.abort()
        raise
    return table.close()


# ----------------------------------------------------------------- reading


@dataclass
class Table:
    columns: dict[str, np.ndarray]
    meta: dict = field(default_factory=dict)
    path: Path | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    @property
    def rows(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


def find_table(path: Path) -> Path:
    """NAME.csv / NAME.parquet / NAME (the stem, either format; Parquet first)."""
    path = Path(path)
    if path.suffix in (".csv", ".parquet") and path.exists():
        return path
    for fmt in ("parquet", "csv"):
        candidate = path.with_name(f"{path.name}.{fmt}")
        if candidate.exists():
            return candidate
    raise TableError(f"{path}: no such table (looked for {path.name}.parquet and {path.name}.csv)")


def read_arrow(path: Path):
    """A CSV or Parquet file as a pyarrow Table (numbers as float64 where they
    are numbers), or TableError naming the file and what is wrong."""
    import pyarrow as pa
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    path = Path(path)
    try:
        if path.suffix == ".parquet":
            return pq.read_table(path)
        return pcsv.read_csv(path, parse_options=pcsv.ParseOptions(newlines_in_values=False))
    except FileNotFoundError:
        raise TableError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise TableError(f"{path}: is a folder, not a table") from None
    except (pa.ArrowInvalid, pa.ArrowTypeError, OSError) as exc:
        first = str(exc).strip().splitlines()[0]
        kind = "Parquet" if path.suffix == ".parquet" else "CSV"
        raise TableError(f"{path}: not a readable {kind} table: {first}") from None


def numeric_columns(arrow_table, path: Path, names: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """The named (default: all) columns as float64 arrays; a column that is not
    numbers, or has empty cells, is a TableError naming it and the first bad row."""
    import pyarrow as pa
    import pyarrow.compute as pc

    out = {}
    for name in names if names is not None else arrow_table.column_names:
        col = arrow_table.column(name)
        if col.null_count:
            row = int(pc.index(pc.is_null(col), True).as_py())
            raise TableError(f"{path}: column {name!r}: empty cell on data row {row + 1}")
        if not (pa.types.is_integer(col.type) or pa.types.is_floating(col.type)):
            values = col.to_pylist()
            row = next(i for i, v in enumerate(values) if not _is_number(v))
            raise TableError(f"{path}: column {name!r}: {values[row]!r} on data row {row + 1} is not a number")
        out[name] = col.to_numpy().astype(float)
    return out


def _is_number(v) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def read_table(path: Path) -> Table:
    """A table written by TableWriter (or any CSV/Parquet of numbers), with
    its sidecar's metadata when there is one."""
    path = find_table(Path(path))
    arrow = read_arrow(path)
    stem = path.with_suffix("")
    meta: dict = {}
    if _sidecar(stem).exists():
        meta = json.loads(_sidecar(stem).read_text())
    elif arrow.schema.metadata and b"rins" in arrow.schema.metadata:
        meta = json.loads(arrow.schema.metadata[b"rins"])
    return Table(numeric_columns(arrow, path), meta, path)
