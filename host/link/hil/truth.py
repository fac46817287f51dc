"""What a HIL run's telemetry rows are compared with: the scenario's
trajectory (`rins hil`, and a log recorded from this simulator), the truth
columns of a replayed log, or nothing (a log without truth: navigation
only).

TruthSource is the picklable description (the recorder process rebuilds
the truth from it); open() gives the function from the rows' instants to
the truth's states (None: no truth).  A log's truth is read as the rows
come, a chunk at a time, so a long log's truth is never all in memory: the
row at t is step round(t / T) of the log (step k covers (t_{k-1}, t_k],
docs/frames.md), as `rins replay` without --firmware takes it."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...io.imu_log import TRUTH_SOURCES
from ...io.navigation import NavStates
from ...sim import scenario as sc

Truth = Callable[[np.ndarray], "NavStates | None"]


@dataclass(frozen=True)
class TruthSource:
    kind: str = "scenario"  # one of TRUTH_SOURCES
    log: Path | None = None  # kind "log": the log whose truth columns are the truth

    def __post_init__(self) -> None:
        if self.kind not in TRUTH_SOURCES:
            raise ValueError(f"truth {self.kind!r}: allowed {', '.join(TRUTH_SOURCES)}")
        if (self.kind == "log") != (self.log is not None):
            raise ValueError("truth 'log' names its log, the others none")

    @property
    def tables(self) -> tuple[str, ...]:
        """The run folder's tables: without a truth, the navigation only."""
        return ("errors", "navigation", "truth") if self.kind != "none" else ("navigation",)

    def open(self, s: sc.Scenario) -> Truth:
        if self.kind == "scenario":
            from ...sim.trajectory import make_trajectory

            trajectory = make_trajectory(s.initial, s.trajectory, s.duration_s + 1.0)
            return lambda t: NavStates.from_truth(trajectory.state(t))
        if self.kind == "log":
            assert self.log is not None
            return LogTruth(self.log, s)
        return lambda t: None


class LogTruth:
    """The truth columns of a log at the rows' instants, which come in order."""

    def __init__(self, path: Path, s: sc.Scenario):
        from ...io.imu_log import open_imu_log

        self.path, self.step_s = path, s.step_s
        self._chunks: Iterator = open_imu_log(path, s).chunks()
        self._first, self._truth = 1, None  # the chunk in hand: its first step and its truth
        self._end = 1  # one past its last step

    def __call__(self, t: np.ndarray) -> NavStates | None:
        steps = np.rint(np.asarray(t) / self.step_s).astype(np.int64)
        if steps.size > 1 and np.any(np.diff(steps) < 0):  # the chunk search below needs them in order
            raise ValueError(f"{self.path}: telemetry rows out of order (steps {steps[0]} .. {steps[-1]})")
        parts: list[NavStates] = []
        i = 0
        while i < steps.size:
            k = int(steps[i])
            while k >= self._end:
                self._next_chunk(k)
            if k < self._first or self._truth is None:
                raise ValueError(f"{self.path}: telemetry at step {k} came after step {self._first} (out of order)")
            j = int(np.searchsorted(steps, self._end, side="left"))
            parts.append(self._truth.take(steps[i:j] - self._first))
            i = j
        if not parts:
            return None
        return parts[0] if len(parts) == 1 else _concatenate(parts)

    def _next_chunk(self, k: int) -> None:
        chunk = next(self._chunks, None)
        if chunk is None:
            raise ValueError(f"{self.path}: no truth at step {k}: the log ends at step {self._end - 1}")
        self._first, self._end, self._truth = chunk.first_step, chunk.first_step + chunk.n, chunk.truth


def _concatenate(parts: list[NavStates]) -> NavStates:
    return NavStates(*(np.concatenate([getattr(p, f) for p in parts]) for f in
                       ("latitude_rad", "longitude_rad", "height_m", "velocity_enu_mps", "roll_rad", "pitch_rad",
                        "yaw_rad", "dcm")))
