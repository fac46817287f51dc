"""One make at a time in a checkout: the build folder's lock.

make is not safe to run twice at once over the same build/: two makes that
both find the MAVLink headers out of date regenerate them together and can
leave the set half-written (seen when the tests' parallel workers each
built build/rins-fw right after an edit of pyproject.toml).  The navigation
core's rebuild of a stale library (core.ensure_library) and every make the
tests run take this lock first, so those makes follow one another.
"""

from __future__ import annotations

import fcntl
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".make.lock"  # in the checkout's build/


@contextmanager
def make_lock(root: Path) -> Iterator[None]:
    """Holds the checkout's build lock (waiting for it) inside the with-block."""
    build = root / "build"
    build.mkdir(parents=True, exist_ok=True)
    with open(build / LOCK_NAME, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        yield


def run_make(root: Path, *targets: str, **run_options) -> subprocess.CompletedProcess:
    """`make -s -C root targets...` under the build lock (subprocess.run's options)."""
    with make_lock(root):
        return subprocess.run(["make", "-s", "-C", str(root), *targets], **run_options)
