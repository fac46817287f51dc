"""Submitting runs to a cluster and collecting them as they finish.

    outcomes = run_specs(client, specs, on_event=print)

Each run is one Dask task under its own key (runs.RunSpec.key; the same
spec twice is one task).  A run that raises, or whose worker dies, is a
RunFailure in the result, not an exception here: the others go on.  At most
`window` runs are in flight at once (the scheduler does not hold a thousand
runs' tasks and results; the order of submission is the order given).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from .runs import RunOutcome, RunSpec, execute_run

ERROR_TEXT_MAX = 400


@dataclass
class RunFailure:
    key: str
    variant: str
    error: str  # one line: "ExceptionType: message"


@dataclass
class Task:
    """A unit of work for run_tasks: fn(*args) under `key`."""

    key: str
    fn: Callable
    args: tuple
    label: str = ""


def error_line(exc: BaseException) -> str:
    """An exception in one line, as the failure summary shows it."""
    name = type(exc).__name__
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if name == "KilledWorker":
        text = "the worker running it died (out of memory, a crash, or killed); " + text
    line = f"{name}: {text}" if text else name
    return line if len(line) <= ERROR_TEXT_MAX else line[:ERROR_TEXT_MAX - 3] + "..."


def run_tasks(client, tasks: Sequence[Task], on_done: Callable[[Task, Any, BaseException | None], None],
              window: int | None = None) -> None:
    """Submits every task (at most `window` in flight) and calls
    on_done(task, result, None) or on_done(task, None, exception) for each
    as it finishes.  Ctrl-C cancels what is still in flight."""
    from distributed import as_completed

    unique: dict[str, Task] = {}
    for t in tasks:
        unique.setdefault(t.key, t)
    queue = iter(unique.values())
    window = window or max(8, 4 * sum(client.nthreads().values()))
    by_key: dict[str, Task] = {}

    def submit_next(done: Any) -> bool:
        task = next(queue, None)
        if task is None:
            return False
        future = client.submit(task.fn, *task.args, key=task.key, pure=False, retries=0)
        by_key[future.key] = task
        done.add(future)
        return True

    # The results come with the futures (fetched by as_completed in the
    # client's event loop): this thread only waits on a condition between
    # them, where Ctrl-C interrupts cleanly.
    pending = as_completed(loop=client.loop, with_results=True, raise_errors=False)
    try:
        for _ in range(window):
            if not submit_next(pending):
                break
        for future, value in pending:
            task = by_key.pop(future.key)
            if future.status == "finished":
                result, error = value, None
            else:  # what it raised, KilledWorker, or CancelledError (the scheduler lost it)
                result, error = None, _exception_of(value)
            future.release()
            on_done(task, result, error)
            submit_next(pending)
    finally:
        leftover = list(pending.futures)
        if leftover:
            with _interrupts_held():
                client.cancel(leftover)


def _exception_of(value: Any) -> BaseException:
    """as_completed(raise_errors=False) gives an errored future's
    (type, exception, traceback), a cancelled one's CancelledError."""
    if isinstance(value, BaseException):
        return value
    if isinstance(value, tuple) and len(value) == 3 and isinstance(value[1], BaseException):
        return value[1]
    return RuntimeError(str(value))


@contextlib.contextmanager
def _interrupts_held():
    """A second Ctrl-C does not break off the cancelling half way."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        yield
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


def task_key(spec: RunSpec) -> str:
    """The Dask key of a run's task (its inputs' key, so a rerun is the same task)."""
    return f"rins-run-{spec.key}"


def spec_task(spec: RunSpec, fingerprint) -> Task:
    return Task(task_key(spec), execute_run, (spec, fingerprint), spec.variant)


def run_specs(client, specs: Iterable[RunSpec],
              on_event: Callable[[RunSpec, RunOutcome | RunFailure], None] | None = None,
              window: int | None = None) -> dict[str, RunOutcome | RunFailure]:
    """Every spec run on the cluster; {spec.key: RunOutcome or RunFailure}.
    The runs are held to the client's library fingerprint (cluster.open_client)."""
    specs = list(specs)
    fingerprint = getattr(client, "rins_fingerprint", None)
    by_task = {task_key(s): s for s in specs}
    out: dict[str, RunOutcome | RunFailure] = {}

    def done(task: Task, result: Any, error: BaseException | None) -> None:
        spec = by_task[task.key]
        item = result if error is None else RunFailure(spec.key, spec.variant, error_line(error))
        out[spec.key] = item
        if on_event is not None:
            on_event(spec, item)

    run_tasks(client, [spec_task(s, fingerprint) for s in specs], done, window)
    return out
