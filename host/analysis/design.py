"""Choosing installation angles: the paper's orthogonal-experiment design and
a continuous optimiser.

Orthogonal experiment ("Using orthogonal experiment method ... five levels
are selected for each projection angle"): the L25(5^6) array over the six
angles, built from GF(5) as the columns a, b, a+b, a+2b, a+3b, a+4b (mod 5),
which is balanced in every column and in every pair of columns.  For each
run we evaluate the equivalent magnitudes, then the usual range analysis:
mean response per level (K) and range per factor (R), which ranks the angles
by influence and picks the best level of each.

Optimiser: scipy.optimize.differential_evolution over the six angles for a
chosen objective, under a condition-number bound on the installation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..sim.installation import condition_number, measurement_matrix
from .installation import eq8_equivalent, physical_equivalent

LEVELS_DEG = (15.0, 30.0, 45.0, 60.0, 75.0)
FACTORS = ("alpha1", "alpha2", "alpha3", "beta1", "beta2", "beta3")


def l25_array() -> np.ndarray:
    """The L25(5^6) orthogonal array, 25 runs x 6 columns of levels 0..4."""
    runs = []
    for a in range(5):
        for b in range(5):
            runs.append([a, b, (a + b) % 5, (a + 2 * b) % 5, (a + 3 * b) % 5, (a + 4 * b) % 5])
    return np.array(runs, dtype=int)


def evaluate(alpha_deg, beta_deg, bias: float, model: str) -> dict[str, float]:
    """Equivalent horizontal amplitude and vertical value for one angle set."""
    m = measurement_matrix(np.radians(alpha_deg), np.radians(beta_deg), "physical")
    kappa = condition_number(m)  # the same for both models: cond(C^-1) = cond(C) = cond(M^T)
    if model == "eq8":
        e = eq8_equivalent(alpha_deg, beta_deg, bias)
        return {"N": e.north, "U": e.up, "cond": kappa}
    if not np.isfinite(kappa) or kappa > 1e12:
        return {"N": float("nan"), "U": float("nan"), "cond": float("inf"), "noise": float("nan")}
    p = physical_equivalent(alpha_deg, beta_deg, bias)
    return {"N": p.north, "U": p.up, "cond": p.condition_number, "noise": p.noise_horizontal}


@dataclass
class OrthogonalExperiment:
    runs: list[dict]  # per run: levels, angles, responses
    k_means: dict[str, dict[str, list[float]]]  # response -> factor -> mean per level
    ranges: dict[str, dict[str, float]]  # response -> factor -> range R
    best_levels_deg: dict[str, dict[str, float]]  # response -> factor -> level minimising |response|


def orthogonal_experiment(bias: float = 2.0, model: str = "eq8") -> OrthogonalExperiment:
    table = l25_array()
    runs = []
    for levels in table:
        angles = [LEVELS_DEG[i] for i in levels]
        alpha, beta = angles[:3], angles[3:]
        runs.append({"levels": levels.tolist(), "alpha_deg": alpha, "beta_deg": beta, **evaluate(alpha, beta, bias, model)})
    responses = ["N", "U"]
    k_means: dict[str, dict[str, list[float]]] = {}
    ranges: dict[str, dict[str, float]] = {}
    best: dict[str, dict[str, float]] = {}
    for resp in responses:
        values = np.array([abs(r[resp]) for r in runs])
        k_means[resp], ranges[resp], best[resp] = {}, {}, {}
        for col, factor in enumerate(FACTORS):
            means = []
            for lvl in range(5):
                v = values[table[:, col] == lvl]
                v = v[np.isfinite(v)]  # singular runs have no physical response
                means.append(float(v.mean()) if v.size else float("nan"))
            k_means[resp][factor] = means
            ranges[resp][factor] = float(np.nanmax(means) - np.nanmin(means))
            best[resp][factor] = LEVELS_DEG[int(np.nanargmin(means))]
    return OrthogonalExperiment(runs, k_means, ranges, best)


def _cond_text(kappa: float) -> str:
    return f"{kappa:.2f}" if kappa < 1e12 else "singular"


def format_orthogonal_experiment(result: OrthogonalExperiment, model: str) -> str:
    lines = [f"L25(5^6) orthogonal experiment, levels {', '.join(f'{x:g}' for x in LEVELS_DEG)} deg, model {model}", ""]
    lines.append(f"{'run':>3}  {'alpha (deg)':>14}  {'beta (deg)':>14}  {'N/E':>8} {'U':>8} {'cond':>7}")
    for i, r in enumerate(result.runs, start=1):
        lines.append(
            f"{i:>3}  {'/'.join(f'{x:g}' for x in r['alpha_deg']):>14}  {'/'.join(f'{x:g}' for x in r['beta_deg']):>14}  "
            f"{r['N']:8.4f} {r['U']:8.4f} {_cond_text(r['cond']):>7}"
        )
    for resp in ("N", "U"):
        lines += ["", f"range analysis of |{resp}| (mean per level K1..K5, range R):"]
        for factor in FACTORS:
            k = result.k_means[resp][factor]
            lines.append(
                f"  {factor:>6}: " + " ".join(f"{x:7.4f}" for x in k) + f"   R = {result.ranges[resp][factor]:.4f}"
                f"   best {result.best_levels_deg[resp][factor]:g} deg"
            )
        order = sorted(FACTORS, key=lambda f: -result.ranges[resp][f])
        lines.append(f"  influence on |{resp}|: " + " > ".join(order))
    return "\n".join(lines)


OBJECTIVES = ("vertical", "horizontal", "noise", "combined")


def objective_value(angles_deg: np.ndarray, objective: str, bias: float, model: str, cond_max: float) -> float:
    alpha, beta = angles_deg[:3], angles_deg[3:]
    try:
        r = evaluate(alpha, beta, bias, model)
    except (np.linalg.LinAlgError, ValueError):
        return 1e9
    if not r["cond"] <= cond_max:
        return 1e6 + r["cond"]  # infeasible: steer back towards well-conditioned sets
    if objective == "vertical":
        return abs(r["U"])
    if objective == "horizontal":
        return abs(r["N"])
    if objective == "noise":
        return r.get("noise", r["cond"])
    return abs(r["U"]) + abs(r["N"])  # combined


@dataclass
class Optimum:
    alpha_deg: list[float]
    beta_deg: list[float]
    value: float
    responses: dict[str, float]


def optimise(objective: str = "vertical", bias: float = 2.0, model: str = "physical", cond_max: float = 20.0,
             top: int = 5, seed: int = 1) -> list[Optimum]:
    """Best angle sets from several differential-evolution runs (distinct seeds),
    alpha in [-90, 90] deg, beta in [-180, 180] deg, kappa_2 <= cond_max."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective {objective!r}: allowed {', '.join(OBJECTIVES)}")
    bounds = [(-90.0, 90.0)] * 3 + [(-180.0, 180.0)] * 3
    found: list[Optimum] = []
    for k in range(max(top, 1) + 2):
        res = optimize.differential_evolution(
            objective_value, bounds, args=(objective, bias, model, cond_max), seed=seed + k, tol=1e-10,
            maxiter=300, polish=True,
        )
        angles = np.round(res.x, 4)
        responses = evaluate(angles[:3], angles[3:], bias, model)
        found.append(Optimum(angles[:3].tolist(), angles[3:].tolist(), float(res.fun), responses))
    found.sort(key=lambda o: o.value)
    distinct: list[Optimum] = []
    for o in found:
        if all(np.max(np.abs(np.array(o.alpha_deg + o.beta_deg) - np.array(d.alpha_deg + d.beta_deg))) > 0.5 for d in distinct):
            distinct.append(o)
    return distinct[:top]
