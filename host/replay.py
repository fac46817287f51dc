"""Replay: a recorded IMU log (host/io/imu_log.py) through the navigation
core, as `rins sil` runs the simulator's, with errors against the log's
truth (or the scenario's, for logs recorded from this simulator).

The scenario describes the unit (installation, lsb, rate, what the
navigation is told) and where it starts ([initial], [alignment]); the log
gives the samples.  The same log through the firmware over the HIL link
(`rins replay --firmware`): host/link/hil/replay.py, with the same
initial_encoder_rad and the same truth rule.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import core
from .io.imu_log import TRUTH_SOURCES, ImuLog, runs_past_truth
from .io.navigation import NavStates
from .io.runs import RunRecorder
from .sil import ins_config
from .sim.scenario import Scenario
from .sim.simulation import Simulation
from .sim.trajectory import make_trajectory


def initial_encoder_rad(scenario: Scenario, log: ImuLog, truth: str) -> float:
    """The turntable's reading the navigation starts from: a log of this
    simulator (truth "scenario") starts where the simulator does, the
    table's reading at t = 0 before the first step's motion; any other log
    at its own first reading."""
    return Simulation(scenario).initial_encoder_rad if truth == "scenario" else log.initial_encoder_rad


def check_truth(log: ImuLog, truth: str) -> None:
    if truth not in TRUTH_SOURCES:
        raise ValueError(f"truth {truth!r}: allowed {', '.join(TRUTH_SOURCES)}")
    if truth == "log" and not log.has_truth:
        raise ValueError(f"{log.path}: the log has no truth columns")


@dataclass
class ReplayResult:
    steps: int
    outputs: int
    samples_rejected: int
    encoder_rejected: int
    solutions: np.ndarray  # structured, core.SOLUTION_DTYPE (kept only with keep_solutions)


def replay(scenario: Scenario, log: ImuLog, recorder: RunRecorder, truth: str = "log",
           progress: Callable[[int], None] | None = None, keep_solutions: bool = False) -> ReplayResult:
    """Steps the core over every sample of the log; at each output the
    solution goes to the recorder with the truth asked for ("log": the log's
    columns; "scenario": the log was recorded from this simulator and
    scenario, e.g. rins hil's can.log, so the truth and the turntable's
    reading at t = 0 are the scenario's; "none")."""
    check_truth(log, truth)
    step_s = scenario.step_s
    every = max(1, int(round(scenario.rate_hz / scenario.navigation.output_rate_hz)))
    nav = core.Ins(ins_config(scenario, initial_encoder_rad(scenario, log, truth)))
    trajectory = (make_trajectory(scenario.initial, scenario.trajectory, scenario.duration_s)
                  if truth == "scenario" else None)
    steps = outputs = rejected = encoder_rejected = 0
    kept = []
    for chunk in log.chunks():
        result = nav.run(chunk.gyro_counts, chunk.accel_counts, chunk.encoder_rad, every)
        steps += result.steps
        rejected += result.samples_rejected
        encoder_rejected += result.encoder_rejected
        sol = result.solutions
        out_steps = np.arange(-(-chunk.first_step // every) * every, chunk.first_step + chunk.n, every)
        if out_steps.size != sol.shape[0]:
            raise RuntimeError("core outputs and log samples are out of step")
        t = out_steps * step_s
        if trajectory is not None and t.size and t[-1] > scenario.duration_s + 1e-9:
            raise ValueError(runs_past_truth(log.path, scenario.duration_s))
        if truth == "log":
            assert chunk.truth is not None  # has_truth was checked before the first step
            reference = chunk.truth.take(out_steps - chunk.first_step)
        elif truth == "scenario":
            assert trajectory is not None
            reference = NavStates.from_truth(trajectory.state(t))
        else:
            reference = None
        recorder.add(t, NavStates.from_solutions(sol), reference)
        outputs += sol.shape[0]
        if keep_solutions:
            kept.append(sol)
        if progress is not None:
            progress(chunk.n)
    solutions = np.concatenate(kept) if kept else np.zeros(0, core.SOLUTION_DTYPE)
    return ReplayResult(steps, outputs, rejected, encoder_rejected, solutions)
