"""The paper's 24-hour experiment (`rins experiment`, what `make run` runs).

Does a non-orthogonal installation make a single-axis rotating SINS more
accurate over 24 h?  The four schemes of Table 2 (orthogonal; non-orthogonal
1, 2, 3 = Table 1 rows 1, 3, 5) are run through the SIL pipeline with the
paper's parameters, in the readings the paper leaves open:

  model   "paper":    the sensors follow Eq. 5 (outputs are the components of
                      the input in the non-orthogonal basis) — the paper's model;
          "physical": a sensor on axis u measures u . x — what real sensors do;
  gyros   "non-orthogonal": gyros installed like the accelerometers (what the
                      text supports: it installs "inertial sensors" and argues
                      about the gyro drift's vertical part), or "orthogonal".

The primary variant (beside the paper's Table 2) is paper/non-orthogonal.
For it, every error source is also run alone (error budget), the noise is
repeated over several seeds (Monte Carlo), every variant is compared with
the linear error equations (Eq. 9, error_model.py), and the system is also
started by self-alignment instead of being told its attitude (the documented
plan of scenarios/alignment/paper-rotating.toml, 2 min coarse + 10 min fine,
then 24 h of free navigation: the table over the 24 h after NAV).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..batch.execute import RunFailure, Task, error_line, run_tasks, spec_task, task_key
from ..batch.runs import ATTITUDE_KEYS, RunOutcome, RunSpec, execute_run
from ..sim import paper_schemes
from ..sim import scenario as sc
from ..sim.paper_schemes import SCHEMES
from ..sim.units import NMI
from . import report
from .error_model import propagate_error_model
from .report import TABLE_KEYS

REPO = Path(__file__).resolve().parents[2]
SCHEME_TITLES = {
    "orthogonal": "Orthogonal scheme",
    "scheme1": "Non-orthogonal scheme 1",
    "scheme2": "Non-orthogonal scheme 2",
    "scheme3": "Non-orthogonal scheme 3",
}
# Table 2 of the paper: dVe, dVn (m/s), dPe, dPn (n mile)
PAPER_TABLE2 = {
    "scheme1": (1.48, 1.39, 2.35, 2.90),
    "scheme2": (1.82, 1.79, 2.88, 3.51),
    "scheme3": (1.08, 1.03, 1.70, 2.01),
    "orthogonal": (1.95, 1.91, 5.06, 7.32),
}
MODELS = ("paper", "physical")
GYRO_VARIANTS = ("non-orthogonal", "orthogonal")
PRIMARY = ("paper", "non-orthogonal")


@dataclass(frozen=True)
class Case:
    key: str
    scheme: str
    model: str
    gyro: str
    purpose: str  # main | nosf | mc | budget | selfalign
    scenario: sc.Scenario
    source: str = ""


# The self-aligned variant's start-up: the documented plan of the paper's
# case (docs/alignment.md): 2 min coarse, 10 min fine on zero velocity with the
# table turning, free inertial after.
SELF_ALIGNED_PLAN_SCENARIO = REPO / "scenarios" / "alignment" / "paper-rotating.toml"


@dataclass
class CaseResult:
    case: Case
    table: dict[str, float]
    series: dict[str, np.ndarray]  # decimated
    seconds: float
    dp_h_max_nmi: float
    dv_h_max_mps: float
    samples_rejected: int = 0
    alignment: dict | None = None  # self-aligned cases: alignment_record()
    attitude: dict[str, float] = field(default_factory=dict)  # batch.runs.ATTITUDE_KEYS: heading, tilt (arcmin)


def variant_scenario(base: sc.Scenario, model: str, gyro: str) -> sc.Scenario:
    accel = replace(base.accel, model=model)
    if gyro == "orthogonal":
        g = replace(base.gyro, alpha_rad=sc.ORTHOGONAL_ALPHA_RAD, beta_rad=sc.ORTHOGONAL_BETA_RAD, model=model)
    else:
        g = replace(base.gyro, model=model)
    return replace(base, accel=accel, gyro=g)


def _zero_triad(t: sc.TriadConfig) -> sc.TriadConfig:
    return replace(t, bias=(0.0,) * 3, scale_factor=(0.0,) * 3, misalignment_rad=((0.0,) * 3,) * 3,
                   noise=(0.0,) * 3, random_walk=(0.0,) * 3, bias_instability=(0.0,) * 3)


def _only_axis(values: tuple[float, float, float], axis: int) -> tuple[float, float, float]:
    """The values with every axis but one zeroed."""
    x, y, z = (v if k == axis else 0.0 for k, v in enumerate(values))
    return x, y, z


def budget_sources(s: sc.Scenario) -> list[tuple[str, sc.Scenario]]:
    """Every error source of a scenario alone (all others off)."""
    quiet = replace(s, gyro=_zero_triad(s.gyro), accel=_zero_triad(s.accel),
                    turntable=replace(s.turntable, encoder_bias_rad=0.0, encoder_noise_rad=0.0))
    out = []
    for i in range(3):
        if s.gyro.bias[i]:
            gyro_bias = _only_axis(s.gyro.bias, i)
            out.append((f"gyro {i + 1} drift", replace(quiet, gyro=replace(quiet.gyro, bias=gyro_bias))))
    for i in range(3):
        if s.accel.bias[i]:
            accel_bias = _only_axis(s.accel.bias, i)
            out.append((f"accel {i + 1} bias", replace(quiet, accel=replace(quiet.accel, bias=accel_bias))))
    for name, triad_name, field_name in (
        ("gyro scale factor", "gyro", "scale_factor"), ("accel scale factor", "accel", "scale_factor"),
        ("gyro misalignment", "gyro", "misalignment_rad"), ("accel misalignment", "accel", "misalignment_rad"),
        ("gyro noise", "gyro", "noise"), ("accel noise", "accel", "noise"),
        ("gyro random walk", "gyro", "random_walk"), ("accel random walk", "accel", "random_walk"),
        ("gyro bias instability", "gyro", "bias_instability"), ("accel bias instability", "accel", "bias_instability"),
    ):
        value = getattr(getattr(s, triad_name), field_name)
        if np.any(np.asarray(value)):
            triad = replace(getattr(quiet, triad_name), **{field_name: value})
            out.append((name, replace(quiet, **{triad_name: triad})))
    if s.turntable.encoder_bias_rad or s.turntable.encoder_noise_rad:
        out.append(("encoder error", replace(quiet, turntable=s.turntable)))
    return out


def self_aligned_scenario(primary: sc.Scenario) -> sc.Scenario:
    """The primary variant started by self-alignment: the documented plan,
    then the same free-navigation time as the given-attitude run."""
    a = sc.load(SELF_ALIGNED_PLAN_SCENARIO).alignment
    assert a is not None, f"{SELF_ALIGNED_PLAN_SCENARIO} has an [alignment] plan"
    return replace(primary, alignment=a, duration_s=primary.duration_s + a.coarse_time_s + a.fine_time_s)


def scenario_path(scheme: str) -> Path:
    """The scenario file of one of the paper's schemes."""
    return paper_schemes.scenario_path(scheme)


def build_cases(duration_s: float | None, runs: int, budget: bool = True) -> list[Case]:
    cases: list[Case] = []
    for scheme in SCHEMES:
        base = sc.load(scenario_path(scheme))
        if duration_s:
            base = replace(base, duration_s=duration_s)
        for model in MODELS:
            for gyro in GYRO_VARIANTS:
                if scheme == "orthogonal" and gyro == "orthogonal":
                    continue  # the same as the non-orthogonal-gyro variant of the orthogonal scheme
                s = variant_scenario(base, model, gyro)
                cases.append(Case(f"{scheme}/{model}/{gyro}-gyros", scheme, model, gyro, "main", s))
        primary = variant_scenario(base, *PRIMARY)
        # The paper's orthogonal numbers are close to what the drifts and the
        # encoder give without the gyro scale factor acting on the table's own
        # rate; this variant shows the table without that one term.
        no_sf = replace(primary, gyro=replace(primary.gyro, scale_factor=(0.0,) * 3))
        cases.append(Case(f"{scheme}/no-gyro-sf", scheme, PRIMARY[0], PRIMARY[1], "nosf", no_sf))
        cases.append(Case(f"{scheme}/self-aligned", scheme, PRIMARY[0], PRIMARY[1], "selfalign",
                          self_aligned_scenario(primary)))
        for k in range(1, runs):
            cases.append(Case(f"{scheme}/mc{k}", scheme, PRIMARY[0], PRIMARY[1], "mc",
                              replace(primary, seed=primary.seed + k)))
        if budget:
            for name, alone in budget_sources(primary):
                cases.append(Case(f"{scheme}/budget/{name}", scheme, PRIMARY[0], PRIMARY[1], "budget", alone,
                                  source=name))
    return cases


SERIES_EVERY_S = 10.0


def case_spec(case: Case) -> RunSpec:
    """The batch run of a case: its scenario, its key as the variant label."""
    return RunSpec(case.scenario, variant=case.key, series_every_s=SERIES_EVERY_S)


def case_result(case: Case, outcome: RunOutcome) -> CaseResult:
    m = outcome.metrics
    table = {k: m[k] for k in TABLE_KEYS}
    return CaseResult(case, table, outcome.series or {}, outcome.wall_s, m["dP_h_max_nmi"], m["dV_h_max_mps"],
                      int(m["samples_rejected"]), outcome.alignment, {k: m[k] for k in ATTITUDE_KEYS})


def run_case(case: Case) -> CaseResult:
    """One case here, in this process."""
    return case_result(case, execute_run(case_spec(case)))


@dataclass
class ExperimentResult:
    results: dict[str, CaseResult] = field(default_factory=dict)
    error_model: dict[str, dict] = field(default_factory=dict)
    wall_s: float = 0.0


def _linear_table(em) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    pos = em.position_error_enu_m()[1:]
    vel = em.velocity_error_enu_mps()[1:]
    table = {
        "dVe_max_mps": float(np.abs(vel[:, 0]).max()),
        "dVn_max_mps": float(np.abs(vel[:, 1]).max()),
        "dPe_max_nmi": float(np.abs(pos[:, 0]).max()) / NMI,
        "dPn_max_nmi": float(np.abs(pos[:, 1]).max()) / NMI,
    }
    series = {"time_s": em.time_s[1:], "dPe_m": pos[:, 0], "dPn_m": pos[:, 1], "dVe_mps": vel[:, 0],
              "dVn_mps": vel[:, 1]}
    return table, series


def error_model_case(case: Case) -> tuple[str, dict]:
    """The error equations for one variant: table, series and each source's share."""
    em = propagate_error_model(case.scenario)
    table, series = _linear_table(em)
    contributions = {}
    for j, name in enumerate(em.sources):
        pos = em.position_error_enu_m(j)[1:]
        vel = em.velocity_error_enu_mps(j)[1:]
        contributions[name] = {
            "dP_h_max_nmi": float(np.hypot(pos[:, 0], pos[:, 1]).max()) / NMI,
            "dV_h_max_mps": float(np.hypot(vel[:, 0], vel[:, 1]).max()),
        }
    noise_sigma_end = {
        "dPe_sigma_m": float(em.sigma[-1, 5]), "dPn_sigma_m": float(em.sigma[-1, 6]),
        "dVe_sigma_mps": float(em.sigma[-1, 3]), "dVn_sigma_mps": float(em.sigma[-1, 4]),
    }
    return case.key, {"table": table, "series": series, "contributions": contributions,
                      "noise_sigma_end": noise_sigma_end}


class RunsFailed(RuntimeError):
    """Some of the experiment's runs failed (each named, with its reason)."""

    def __init__(self, failures: list[RunFailure], total: int):
        self.failures = failures
        super().__init__(f"{len(failures)} of {total} runs failed: " +
                         "; ".join(f"{f.variant}: {f.error}" for f in failures[:3]) +
                         ("; ..." if len(failures) > 3 else ""))


def _error_model_key(case: Case) -> str:
    return "rins-eq9-" + hashlib.sha256(f"{case_spec(case).key}".encode()).hexdigest()[:24]


def run_experiment(client, duration_s: float | None = None, runs: int = 3, budget: bool = True,
                   progress=None) -> ExperimentResult:
    """Runs every case and the error-equation model of every variant as Dask
    tasks on the client's cluster (batch.cluster.open_client).  Raises
    RunsFailed after the others have finished if any failed."""
    t0 = time.perf_counter()
    cases = build_cases(duration_s, runs, budget)
    main_cases = [c for c in cases if c.purpose == "main"]
    out = ExperimentResult()
    fingerprint = getattr(client, "rins_fingerprint", None)
    by_key = {task_key(case_spec(c)): c for c in cases}
    tasks = [spec_task(case_spec(c), fingerprint) for c in cases]
    tasks += [Task(_error_model_key(c), error_model_case, (c,), c.key) for c in main_cases]
    failures: list[RunFailure] = []

    def done(task: Task, result, error: BaseException | None) -> None:
        if error is not None:
            failures.append(RunFailure(task.key, task.label, error_line(error)))
            if progress:
                progress(task.label)
        elif task.key in by_key:
            case = by_key[task.key]
            out.results[case.key] = case_result(case, result)
            if progress:
                progress(case.key)
        else:
            key, em = result
            out.error_model[key] = em
    run_tasks(client, tasks, done)
    if failures:
        raise RunsFailed(failures, len(tasks))
    out.wall_s = time.perf_counter() - t0
    return out


# ------------------------------------------------------------------ outputs


PAPER_DURATION_S = 24 * 3600.0


def comparability_note(exp: ExperimentResult) -> str | None:
    """What keeps the table from the paper's (a run of another length), or None."""
    duration = next(iter(exp.results.values())).case.scenario.duration_s if exp.results else PAPER_DURATION_S
    return report.duration_caveat(duration, PAPER_DURATION_S)


def _paper_dict(scheme: str) -> dict[str, float]:
    return dict(zip(TABLE_KEYS, PAPER_TABLE2[scheme]))


def main_key(scheme: str, model: str, gyro: str) -> str:
    if scheme == "orthogonal":
        gyro = "non-orthogonal"
    return f"{scheme}/{model}/{gyro}-gyros"


def summary_json(exp: ExperimentResult) -> list[dict]:
    """One object per scheme: the primary variant's table entries, the paper's
    values, the Monte Carlo statistics and every variant."""
    out = []
    for scheme in SCHEMES:
        primary = exp.results[main_key(scheme, *PRIMARY)]
        entry: dict[str, Any] = {"scheme": SCHEME_TITLES[scheme], "key": scheme,
                                 "variant": f"{PRIMARY[0]} model, {PRIMARY[1]} gyros"}
        entry.update(primary.table)
        entry.update(primary.attitude)  # not in the paper's Table 2: the key figure of a rotating INS all the same
        entry["paper"] = _paper_dict(scheme)
        mc = [primary] + [r for r in exp.results.values() if r.case.scheme == scheme and r.case.purpose == "mc"]
        entry["monte_carlo"] = {
            "runs": len(mc),
            **{f"{k}_mean": float(np.mean([r.table[k] for r in mc])) for k in TABLE_KEYS},
            **{f"{k}_std": float(np.std([r.table[k] for r in mc], ddof=1)) if len(mc) > 1 else 0.0 for k in TABLE_KEYS},
        }
        no_sf = exp.results.get(f"{scheme}/no-gyro-sf")
        if no_sf is not None:
            entry["without_gyro_scale_factor"] = dict(no_sf.table)
        aligned = exp.results.get(f"{scheme}/self-aligned")
        if aligned is not None:
            entry["self_aligned"] = {**aligned.table, **aligned.attitude, "alignment": aligned.alignment}
        entry["variants"] = []
        for model in MODELS:
            for gyro in GYRO_VARIANTS:
                key = main_key(scheme, model, gyro)
                if scheme == "orthogonal" and gyro == "orthogonal":
                    continue
                r = exp.results[key]
                em = exp.error_model.get(key, {}).get("table", {})
                entry["variants"].append({"model": model, "gyros": gyro, **r.table, **r.attitude,
                                          "error_model": em})
        out.append(entry)
    return out


def budget_rows(exp: ExperimentResult, scheme: str) -> list[dict]:
    key = main_key(scheme, *PRIMARY)
    linear = exp.error_model.get(key, {}).get("contributions", {})
    rows = []
    for r in exp.results.values():
        if r.case.scheme == scheme and r.case.purpose == "budget":
            row: dict[str, Any] = {"source": r.case.source, "dP_h_max_nmi": r.dp_h_max_nmi,
                                   "dV_h_max_mps": r.dv_h_max_mps}
            if r.case.source in linear:
                row["eq9_dP_h_max_nmi"] = linear[r.case.source]["dP_h_max_nmi"]
                row["eq9_dV_h_max_mps"] = linear[r.case.source]["dV_h_max_mps"]
            rows.append(row)
    rows.sort(key=lambda x: -x["dP_h_max_nmi"])
    return rows


def agreement(exp: ExperimentResult) -> list[dict]:
    """Nonlinear run against the error equations for every variant: relative
    difference of the max position errors."""
    rows = []
    for key, em in exp.error_model.items():
        r = exp.results[key]
        row: dict[str, Any] = {"case": key}
        for k in ("dPe_max_nmi", "dPn_max_nmi", "dVe_max_mps", "dVn_max_mps"):
            row[k] = r.table[k]
            row[f"eq9_{k}"] = em["table"][k]
            row[f"rel_{k}"] = (em["table"][k] - r.table[k]) / r.table[k] if r.table[k] else 0.0
        rows.append(row)
    return rows


def write_outputs(exp: ExperimentResult, out_dir: Path, json_path: Path | None) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "series").mkdir(exist_ok=True)
    for key, r in exp.results.items():
        if r.case.purpose in ("main", "selfalign"):
            report.write_series(out_dir / "series" / (key.replace("/", "_") + ".csv"), r.series)
    summary = summary_json(exp)
    (out_dir / "table2.json").write_text(json.dumps(summary, indent=2) + "\n")
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(summary, indent=2) + "\n")
    budgets = {SCHEME_TITLES[s]: budget_rows(exp, s) for s in SCHEMES}
    (out_dir / "budget.json").write_text(json.dumps(budgets, indent=2) + "\n")
    agree = agreement(exp)
    (out_dir / "error_model.json").write_text(json.dumps(agree, indent=2) + "\n")

    primary_series = {SCHEME_TITLES[s]: exp.results[main_key(s, *PRIMARY)].series for s in SCHEMES}
    report.plot_fig2(primary_series, out_dir / "fig2_velocity.png", out_dir / "fig2_position.png",
                     f"Navigation errors, {PRIMARY[0]} model, {PRIMARY[1]} gyros (cf. the paper's Fig. 2)")
    physical_series = {SCHEME_TITLES[s]: exp.results[main_key(s, "physical", "non-orthogonal")].series for s in SCHEMES}
    report.plot_fig2(physical_series, out_dir / "physical_velocity.png", out_dir / "physical_position.png",
                     "Navigation errors, physical model, non-orthogonal gyros")
    if any(budgets.values()):
        report.plot_budget(budgets, out_dir / "budget.png", "Error budget: each source alone (primary variant)")
    pairs = {SCHEME_TITLES[s]: (exp.results[main_key(s, *PRIMARY)].series,
                                exp.error_model[main_key(s, *PRIMARY)]["series"]) for s in SCHEMES}
    report.plot_model_comparison(pairs, out_dir / "error_model.png")
    setup = exp.results[main_key(SCHEMES[0], *PRIMARY)].case.scenario
    noise = [(k, v["noise_sigma_end"]) for k, v in exp.error_model.items()
             if k.endswith(f"/{PRIMARY[0]}/{PRIMARY[1]}-gyros")]
    path = out_dir / "report.md"
    path.write_text(report.experiment_report(setup, PRIMARY, summary, budgets, agree, noise, exp.wall_s,
                                             len(exp.results)))
    return path
