"""Where the runs go: an embedded distributed.LocalCluster sized to this
machine (no set-up), or an existing cluster's scheduler.

    with open_client(scheduler=None, workers=None) as client:   # LocalCluster
        ...
    with open_client(scheduler="tcp://head:8786") as client:    # a cluster
        ...

A local cluster has one single-threaded worker process per core (a run is
one core: the simulator and the core take turns in its one thread, so two
workers on two cores do twice the runs), its HTTP endpoints (health,
metrics; the dashboard too where bokeh is installed) on an ephemeral port of
127.0.0.1, its logs silenced (a run's failure comes back with the run; a
worker's complaints while the cluster closes are noise), and the memory of
the machine shared out between the workers.  On opening, every worker's
library and sources are checked against this process's (fingerprint.py):
a mismatch is refused before anything runs.  upload_library=True first
sends this checkout's librins.so to every worker (present and future),
which then loads that copy instead of its own (a node with the same
checkout and venv but no compiler, or a stale build).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from distributed.diagnostics.plugin import WorkerPlugin

from .fingerprint import Fingerprint, FingerprintMismatch, local

if TYPE_CHECKING:
    from distributed import Client

CONNECT_TIMEOUT_S = 10


class ClusterError(RuntimeError):
    """The scheduler cannot be reached, or has no workers in time."""


def local_workers(requested: int | None) -> int:
    from ..sil import available_cores

    cores = available_cores()
    return max(1, min(requested, cores) if requested else cores)


class LibraryUpload(WorkerPlugin):
    """A worker plugin: writes the
    client's librins.so into the worker's local directory and points the
    core at it ($RINS_LIB), before the worker's first run."""

    name = "rins-library-upload"

    def __init__(self, data: bytes, sha256: str):
        self.data = data
        self.sha256 = sha256

    def setup(self, worker) -> None:
        from .. import core

        path = Path(worker.local_directory) / f"librins-{self.sha256[:16]}.so"
        if not path.exists():
            tmp = path.with_suffix(".so.part")
            tmp.write_bytes(self.data)
            os.replace(tmp, path)
        os.environ["RINS_LIB"] = str(path)
        core.load_library.cache_clear()


class LeaveInterruptsToTheClient(WorkerPlugin):
    """Ctrl-C in a terminal reaches the local workers too (one process
    group): they ignore it, and the client, closing the cluster, ends them;
    one "interrupted", not a traceback per worker."""

    name = "rins-leave-interrupts-to-the-client"

    def setup(self, worker) -> None:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def worker_fingerprint() -> Fingerprint:
    """Run on each worker by check_workers."""
    return local()


def check_workers(client, expected: Fingerprint) -> int:
    """Every worker's fingerprint against the client's; returns the number of
    worker threads.  Raises FingerprintMismatch naming the first worker that differs."""
    prints = client.run(worker_fingerprint, on_error="return")
    for address, theirs in sorted(prints.items()):
        if isinstance(theirs, BaseException):
            from .execute import error_line

            raise FingerprintMismatch(f"worker {address}: cannot run rins there: {error_line(theirs)}")
        problems = theirs.differences(expected)
        if problems:
            raise FingerprintMismatch(f"worker {address}: " + "; ".join(problems))
    return sum(client.nthreads().values())


@contextlib.contextmanager
def open_client(scheduler: str | None = None, workers: int | None = None, upload_library: bool = False,
                wait_for_workers_s: float = 60.0) -> Iterator[Client]:
    """A distributed.Client on a LocalCluster of `workers` processes (default:
    one per core), or on the scheduler at `scheduler` (tcp://HOST:PORT);
    the workers checked (check_workers) before it is handed out."""
    from distributed import Client, LocalCluster

    expected = local()
    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=local_workers(workers), threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0",
                host="127.0.0.1", silence_logs=logging.CRITICAL))
            client = stack.enter_context(Client(cluster, set_as_default=False))
            client.register_plugin(LeaveInterruptsToTheClient())
        else:
            try:
                client = stack.enter_context(Client(scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False))
            except (OSError, TimeoutError, ValueError) as exc:
                raise ClusterError(f"cannot reach the scheduler {scheduler}: {exc}") from None
            try:
                client.wait_for_workers(1, timeout=wait_for_workers_s)
            except TimeoutError:
                raise ClusterError(f"the scheduler {scheduler} has no worker after {wait_for_workers_s:g} s") from None
        if upload_library:
            lib = Path(expected.library_path)
            client.register_plugin(LibraryUpload(lib.read_bytes(), expected.library_sha256))
        check_workers(client, expected)
        client.rins_fingerprint = expected  # what every run is held to
        yield client


__all__ = ["ClusterError", "FingerprintMismatch", "check_workers", "local_workers", "open_client"]
