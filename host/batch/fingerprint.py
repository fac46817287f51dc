"""What a run's bits depend on besides its inputs: the navigation library
(build/librins.so or $RINS_LIB) and the rins Python sources (the simulator).
A worker whose fingerprint differs from the client's would compute other
numbers under the same run key: it is refused (cluster.check_workers), and
every run checks it again where it runs (a worker may join late)."""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent.parent  # host/, the rins package


@dataclass(frozen=True)
class Fingerprint:
    library_sha256: str  # of the librins.so file the core loads
    python_sha256: str  # of the rins sources the numbers come from (NUMERIC_SOURCES)
    library_path: str = ""  # where it was found (for messages only; not compared)

    def differences(self, other: Fingerprint) -> list[str]:
        """What differs from `other`, in words (empty: the same)."""
        out = []
        if self.library_sha256 != other.library_sha256:
            out.append(f"librins.so sha256 {self.library_sha256[:12]} ({self.library_path}) "
                       f"is not {other.library_sha256[:12]}")
        if self.python_sha256 != other.python_sha256:
            out.append(f"rins Python sources sha256 {self.python_sha256[:12]} is not {other.python_sha256[:12]}")
        return out


class FingerprintMismatch(RuntimeError):
    """A worker whose library or sources differ from the client's."""


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# The Python sources a run's numbers come from: the simulator, the SIL loop
# and the binding, what a run measures (batch/runs.py: its metrics and
# series; io/navigation.py and io/vocabulary.py: the attitude summary and
# its rounding; analysis/alignment*.py: a self-aligned run's record and
# cut).  The CLI, the design and the reports are not: editing them does not
# make finished runs stale.
NUMERIC_SOURCES = ("sim/*.py", "sil.py", "core.py", "batch/runs.py", "io/navigation.py", "io/vocabulary.py",
                   "analysis/alignment*.py")


@functools.lru_cache(maxsize=1)
def python_sha256() -> str:
    h = hashlib.sha256()
    paths = {p for pattern in NUMERIC_SOURCES for p in PACKAGE_DIR.glob(pattern)}
    for path in sorted(paths):
        h.update(path.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def local() -> Fingerprint:
    """This process's fingerprint: the library the core loads (building it
    first if this checkout lacks it, as core.load_library does)."""
    from .. import core

    core.load_library()
    path = core.library_path()
    return Fingerprint(_library_sha256(str(path), path.stat().st_mtime_ns), python_sha256(), str(path))


@functools.lru_cache(maxsize=8)
def _library_sha256(path: str, mtime_ns: int) -> str:
    return file_sha256(Path(path))


def require(expected: Fingerprint) -> None:
    """Raises FingerprintMismatch if this process would compute other bits."""
    problems = local().differences(expected)
    if problems:
        import socket

        raise FingerprintMismatch(f"worker on {socket.gethostname()}: " + "; ".join(problems))
