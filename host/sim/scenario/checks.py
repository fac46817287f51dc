"""The rules of a scenario that tie fields together (a step's worth of
encoder delay, an output rate that divides the IMU rate, a well-conditioned
installation, a trajectory kind's own keys, an alignment that fits the run),
checked once the scenario is loaded; ScenarioError names the file that gives
the key."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from .model import AlignmentConfig, Scenario
from .schema import SCHEMA, ScenarioError


def check_consistency(s: Scenario, path: Path, flat: dict[str, tuple[Any, str]]) -> None:
    """Rules that tie fields together."""

    def origin(key: str) -> str:
        return flat.get(key, (None, str(path)))[1]

    step = s.step_s
    if not abs(s.turntable.encoder_delay_s) < step:
        raise ScenarioError(origin("turntable.encoder_delay"), "turntable.encoder_delay",
                            f"must lie within (-{step * 1e3:g}, {step * 1e3:g}) ms, one IMU step")
    if s.navigation.output_rate_hz > s.rate_hz:
        raise ScenarioError(origin("navigation.output_rate"), "navigation.output_rate",
                            f"must not exceed the IMU rate {s.rate_hz:g} Hz")
    ratio = s.rate_hz / s.navigation.output_rate_hz
    if abs(ratio - round(ratio)) > 1e-9:
        raise ScenarioError(origin("navigation.output_rate"), "navigation.output_rate",
                            f"must divide the IMU rate {s.rate_hz:g} Hz into whole steps")
    if s.turntable.scheme in ("continuous", "reversing") and s.turntable.rate_rad_s == 0.0:
        raise ScenarioError(origin("turntable.rate"), "turntable.rate", "must be non-zero for a rotating scheme")
    for name, triad in (("gyro", s.gyro), ("accel", s.accel)):
        gm_update_s = 1.0
        if any(b > 0 for b in triad.bias_instability) and triad.correlation_time_s < 10 * gm_update_s:
            raise ScenarioError(origin(f"{name}.correlation_time"), f"{name}.correlation_time",
                                "must be >= 10 s (the Gauss-Markov process is updated at 1 Hz)")
    from ... import core  # local: the limit is the core's own constant
    from ..installation import condition_number, measurement_matrix  # local: avoid an import cycle

    limit = core.condition_limit()
    for name, triad in (("gyro", s.gyro), ("accel", s.accel)):
        try:
            kappa = condition_number(measurement_matrix(triad.alpha_rad, triad.beta_rad, triad.model))
        except ValueError:
            kappa = math.inf
        if not kappa <= limit:
            raise ScenarioError(origin(f"{name}.alpha"), f"{name}.alpha/beta",
                                f"installation is near-singular: condition number {kappa:.3g} > {limit:g} "
                                "(axes nearly coplanar)")
    if s.duration_s * s.rate_hz < 1:
        problem = duration_problem(s.duration_s, s.rate_hz)
        assert problem is not None  # duration_problem reports any run shorter than one step
        raise ScenarioError(origin("duration"), "duration", problem)
    _check_trajectory_keys(s, flat, origin)
    if s.alignment is not None:
        _check_alignment(s, s.alignment, origin)
    check_duration(s, origin("duration"))


_OSCILLATION = ("roll_amplitude", "roll_period", "pitch_amplitude", "pitch_period", "yaw_amplitude", "yaw_period",
                "heave_amplitude", "heave_period")
# The trajectory keys that belong to some kinds only (any other key applies to every kind).
_KIND_KEYS = {
    "speed": ("ship", "motion"),
    "course": ("ship",),
    **{k: ("moored",) for k in ("surge_amplitude", "surge_period", "sway_amplitude", "sway_period")},
    **{k: ("ship", "moored") for k in _OSCILLATION},
    "motion_file": ("motion",),
}


def _check_trajectory_keys(s: Scenario, flat: dict[str, tuple[Any, str]], origin: Callable[[str], str]) -> None:
    """Keys that belong to one trajectory kind are an error with another."""
    for key, kinds in _KIND_KEYS.items():
        dotted = f"trajectory.{key}"
        if dotted in flat and s.trajectory.kind not in kinds:
            raise ScenarioError(origin(dotted), dotted,
                                f"applies to kind = {' or '.join(repr(k) for k in kinds)} only "
                                f"(this trajectory is '{s.trajectory.kind}')")
    if s.trajectory.kind == "motion":
        if not s.trajectory.motion_file:
            raise ScenarioError(origin("trajectory.kind"), "trajectory.motion_file",
                                "kind = 'motion' needs a motion file, e.g. motion_file = \"turns.csv\" "
                                "(relative to the scenario file; docs/outputs.md)")


def check_duration(s: Scenario, where: str | None = None) -> None:
    """The run fits its trajectory (a motion file's segments cover it) and
    holds a self-alignment's coarse phase; ScenarioError otherwise.  Called
    again when --duration replaces the scenario's duration."""
    a = s.alignment
    if a is not None and a.mode == "self-align" and s.duration_s < a.coarse_time_s:
        raise ScenarioError(where or s.path, "duration",
                            f"{s.duration_s:g} s is shorter than the coarse alignment ({a.coarse_time_s / 60:g} min)")
    if s.trajectory.kind != "motion":
        return
    from ..motion import total_duration_s

    covered = total_duration_s(s.trajectory.segments)
    if s.duration_s > covered + 1e-9:
        raise ScenarioError(where or s.path, "duration", f"{s.duration_s:g} s runs past the motion file's "
                            f"{covered:g} s ({s.trajectory.motion_file}): add segments or shorten the run")


def _whole_multiple(period: float, unit: float) -> bool:
    k = period / unit
    return round(k) >= 1 and abs(k - round(k)) <= 1e-9 * round(k)


def _check_alignment(s: Scenario, a: AlignmentConfig, origin: Callable[[str], str]) -> None:
    """The [alignment] table `a` of scenario `s` against its other fields."""
    if a.fine_min_time_s > a.fine_time_s:
        raise ScenarioError(origin("alignment.fine_min_time"), "alignment.fine_min_time",
                            f"must not exceed alignment.fine_time ({a.fine_time_s / 60:g} min)")
    if not _whole_multiple(a.filter_period_s, s.step_s):
        raise ScenarioError(origin("alignment.filter_period"), "alignment.filter_period",
                            f"must be a whole number of IMU steps ({s.step_s * 1e3:g} ms)")
    if not (a.measurement_period_s >= a.filter_period_s and _whole_multiple(a.measurement_period_s, a.filter_period_s)):
        raise ScenarioError(origin("alignment.measurement_period"), "alignment.measurement_period",
                            f"must be a whole number of filter periods ({a.filter_period_s:g} s)")
    if a.mode == "self-align" and s.trajectory.kind not in ("stationary", "moored"):
        raise ScenarioError(origin("alignment.mode"), "alignment.mode",
                            "self-alignment needs a base with no net motion: trajectory kind 'stationary' or 'moored'")


def duration_problem(duration_s: float, rate_hz: float, unit: str = "h") -> str | None:
    """What is wrong with a run length at an IMU rate (the range allowed in
    scenario files, and at least one step), or None; ranges shown in `unit`."""
    spec = replace(SCHEMA[""]["duration"], unit=unit)
    if not spec.contains(duration_s):
        return f"out of range; allowed: {spec.describe()}"
    if duration_s * rate_hz < 1:
        return f"shorter than one IMU step ({1e3 / rate_hz:g} ms at {rate_hz:g} Hz)"
    return None
