"""A calibration end to end: the simulated lab run, the estimate, the file,
and the navigation scenarios that use it (the unit in the field, told the
calibration, the truth or the drawing)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from ..sim import labtable
from ..sim.calplan import CalibrationPlan
from ..sim.installation import measurement_matrix
from ..sim.scenario import Scenario
from . import calfile
from .estimate import CalibrationResult, calibrate


def run_simulated(plan: CalibrationPlan, seed: int | None = None) -> tuple[CalibrationResult, labtable.LabRecord]:
    """Simulates the plan on the lab table and estimates both triads."""
    record = labtable.simulate(plan, seed)
    return calibrate(record), record


def calibration_file_from(result: CalibrationResult, seed: int) -> calfile.Calibration:
    return calfile.from_estimates(result, result.plan.path, f"simulated lab run of '{result.plan.name}', seed {seed}")


def truth_calibration(truth: labtable.ImuTruth) -> calfile.Calibration:
    """What a perfect calibration would find: the truth's K and bias."""
    def triad(t: labtable.TriadTruth) -> calfile.TriadCalibration:
        return calfile.TriadCalibration(lsb=t.config.lsb, measurement_matrix=t.measurement_matrix,
                                        bias=np.asarray(t.config.bias, dtype=float))
    return calfile.Calibration(triad(truth.gyro), triad(truth.accel), source="the simulated truth")


def drawing_calibration(scenario: Scenario) -> calfile.Calibration:
    """No calibration: the drawing's installation, unit scale factors, no bias."""
    def triad(t) -> calfile.TriadCalibration:
        return calfile.TriadCalibration(lsb=t.lsb,
                                        measurement_matrix=measurement_matrix(t.alpha_rad, t.beta_rad, t.model),
                                        bias=np.zeros(3))
    return calfile.Calibration(triad(scenario.gyro), triad(scenario.accel), source="the drawing")


def field_scenario(base: Scenario, truth: labtable.ImuTruth, calibration: calfile.Calibration | None) -> Scenario:
    """The calibrated unit in the field: the base scenario (its trajectory, table
    and error set, which stand for what changes from the lab to the field:
    turn-on bias, residual scale factor, noise) on top of the lab truth's
    installation, scale factors and biases; the firmware told `calibration`.
    The truth must have no asymmetry or g-sensitivity: the navigation
    simulator's error model has neither."""
    for t in (truth.gyro, truth.accel):
        if np.any(t.asymmetry != 0.0) or np.any(t.g_sensitivity != 0.0):
            raise ValueError("the navigation simulator cannot model asymmetry or g-sensitivity: draw the truth without")

    def triad(field, lab: labtable.TriadTruth):
        c = lab.config
        return replace(field, alpha_rad=c.alpha_rad, beta_rad=c.beta_rad, model=c.model,
                       scale_factor=tuple(a + b for a, b in zip(c.scale_factor, field.scale_factor)),
                       bias=tuple(a + b for a, b in zip(c.bias, field.bias)))

    nav = replace(base.navigation, calibration="none" if calibration is None else (calibration.path or "(in memory)"),
                  calibration_file=calibration)
    return replace(base, gyro=triad(base.gyro, truth.gyro), accel=triad(base.accel, truth.accel), navigation=nav)


def write_field_scenario(path: Path, base_path: Path, truth: labtable.ImuTruth, calibration_path: Path) -> None:
    """A scenario file for `rins sil`: the base scenario with the lab truth's
    installation and errors added, and the calibration file named."""
    from ..sim import units

    base_rel = Path(_relative(base_path, path.parent))
    cal_rel = _relative(calibration_path, path.parent)
    from ..sim import scenario as sc

    base = sc.load(base_path)
    lines = [f"# The unit calibrated by {cal_rel}, in the field of {base_rel.name} (rins calibrate --scenario-out).",
             f'base = "{base_rel.as_posix()}"', ""]
    for name, field, lab in (("gyro", base.gyro, truth.gyro), ("accel", base.accel, truth.accel)):
        dim, unit = ("rate", "deg/h") if name == "gyro" else ("acceleration", "mGal")
        c = lab.config
        fmt = lambda xs, d, u: "[" + ", ".join(f'"{units.to_unit(x, d, u)!r} {u}"' for x in xs) + "]"  # noqa: E731
        lines += [f"[{name}]",
                  f"alpha = {fmt(c.alpha_rad, 'angle', 'deg')}",
                  f"beta = {fmt(c.beta_rad, 'angle', 'deg')}",
                  f"scale_factor = {fmt([a + b for a, b in zip(c.scale_factor, field.scale_factor)], 'ratio', 'ppm')}",
                  f"bias = {fmt([a + b for a, b in zip(c.bias, field.bias)], dim, unit)}", ""]
    lines += ["[navigation]", f'calibration = "{cal_rel}"', ""]
    path.write_text("\n".join(lines))


def _relative(target: Path, start: Path) -> str:
    import os

    return os.path.relpath(Path(target).resolve(), Path(start).resolve())
