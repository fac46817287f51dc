"""What a plan can achieve, per installation, and what a calibration is worth
in navigation (docs/calibration.md).

`compare_plans`: the Cramér-Rao sigma of every parameter group for each plan
and each installation (the paper's three schemes and the orthogonal one): a
non-orthogonal triad's rows see gravity and the rates in other proportions,
so one plan serves the installations differently.

`end_to_end`: 24 h SIL runs of a scheme with the firmware told the
calibration, the truth, or the drawing.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..sim import calplan, units
from ..sim import scenario as sc
from ..sim.paper_schemes import SCHEMES, scenario_path
from .fisher import fisher_information

# group -> (triad, parameter prefix, dimension, unit)
GROUPS = {
    "gyro K": ("gyro", "K", "ratio", "ppm"),
    "gyro bias": ("gyro", "bias", "rate", "deg/h"),
    "gyro asymmetry": ("gyro", "asymmetry", "ratio", "ppm"),
    "accel K": ("accel", "K", "ratio", "ppm"),
    "accel bias": ("accel", "bias", "acceleration", "mGal"),
    "accel asymmetry": ("accel", "asymmetry", "ratio", "ppm"),
}


def with_installation(plan: calplan.CalibrationPlan, scheme: sc.Scenario) -> calplan.CalibrationPlan:
    """The plan with the IMU drawn as the scheme's installation (its lsb and noise kept)."""
    def triad(mine, theirs):
        return replace(mine, alpha_rad=theirs.alpha_rad, beta_rad=theirs.beta_rad, model=theirs.model)
    imu = replace(plan.imu, gyro=triad(plan.imu.gyro, scheme.gyro), accel=triad(plan.imu.accel, scheme.accel))
    return replace(plan, imu=imu)


@dataclass(frozen=True)
class PlanRow:
    plan: str
    scheme: str
    sigma: dict[str, float]  # group -> worst (largest) CRB sigma, in the group's unit
    rank: dict[str, tuple[int, int]]  # triad -> (rank, parameters)


def compare_plans(plan_paths, schemes=SCHEMES, scheme_dir: Path | None = None) -> list[PlanRow]:
    rows = []
    for plan_path in plan_paths:
        plan = calplan.load(plan_path)
        for name in schemes:
            p = with_installation(plan, sc.load(scenario_path(name, scheme_dir)))
            results = {t: fisher_information(p, t) for t in ("gyro", "accel")}
            sigma = {}
            for group, (triad, prefix, dim, unit) in GROUPS.items():
                r = results[triad]
                idx = [i for i, n in enumerate(r.names) if n.split("[")[0] == prefix]
                if idx:
                    sigma[group] = units.to_unit(float(np.max(r.sigma[idx])), dim, unit)
            rows.append(PlanRow(plan.name, name, sigma, {t: (r.rank, len(r.names)) for t, r in results.items()}))
    return rows


def format_plan_rows(rows: list[PlanRow]) -> str:
    """Markdown table: the worst CRB sigma of each group."""
    groups = [g for g in GROUPS if any(g in r.sigma for r in rows)]
    head = ["plan", "installation"] + [f"{g} ({GROUPS[g][3]})" for g in groups] + ["rank gyro", "rank accel"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r.plan, r.scheme] + [f"{r.sigma[g]:.3g}" if g in r.sigma else "-" for g in groups]
        cells += [f"{r.rank['gyro'][0]}/{r.rank['gyro'][1]}", f"{r.rank['accel'][0]}/{r.rank['accel'][1]}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# -------------------------------------------------------------- end to end


@dataclass(frozen=True)
class EndToEndRow:
    scheme: str
    variant: str  # "truth" | "calibrated" | "drawing"
    max_horizontal_m: float  # max |position error| over the run, horizontal
    dpe_max_m: float
    dpn_max_m: float


def end_to_end(plan: calplan.CalibrationPlan, schemes=SCHEMES, duration_s: float | None = None,
               seed: int | None = None, scheme_dir: Path | None = None) -> list[EndToEndRow]:
    """For each scheme: calibrate the unit (installed as the scheme) on the
    plan, then navigate with the firmware told the calibration, the truth and
    the drawing.  The truth is drawn without asymmetry (the navigation
    simulator has none)."""
    from ..sil import run_sil
    from .lab import drawing_calibration, field_scenario, run_simulated, truth_calibration

    plan = replace(plan, gyro_truth=replace(plan.gyro_truth, asymmetry=0.0, g_sensitivity=0.0),
                   accel_truth=replace(plan.accel_truth, asymmetry=0.0))
    rows = []
    for name in schemes:
        base = sc.load(scenario_path(name, scheme_dir))
        if duration_s is not None:
            base = replace(base, duration_s=duration_s)
        p = with_installation(plan, base)
        result, record = run_simulated(p, seed)
        from .lab import calibration_file_from

        variants = {
            "truth": truth_calibration(record.truth),
            "calibrated": calibration_file_from(result, p.seed if seed is None else seed),
            "drawing": drawing_calibration(base),
        }
        for variant, cal in variants.items():
            run = run_sil(field_scenario(base, record.truth, cal))
            m = run.max_abs()
            horizontal = float(np.max(np.hypot(run.position_error_enu_m[:, 0], run.position_error_enu_m[:, 1]),
                                      initial=0.0))
            rows.append(EndToEndRow(name, variant, horizontal, m["dPe_max_m"], m["dPn_max_m"]))
    return rows


def format_end_to_end(rows: list[EndToEndRow]) -> str:
    lines = ["| installation | firmware told | max horizontal error (n mile) | max dPe (n mile) "
             "| max dPn (n mile) | vs truth |",
             "|---|---|---|---|---|---|"]
    truth = {r.scheme: r.max_horizontal_m for r in rows if r.variant == "truth"}
    for r in rows:
        ratio = r.max_horizontal_m / truth[r.scheme] if truth.get(r.scheme) else float("nan")
        lines.append(f"| {r.scheme} | {r.variant} | {r.max_horizontal_m / units.NMI:.3f} "
                     f"| {r.dpe_max_m / units.NMI:.3f} | {r.dpn_max_m / units.NMI:.3f} | {ratio:.3f} |")
    return "\n".join(lines)
