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

import itertools
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..sim.installation import axes_s_frame, condition_number, measurement_matrix
from .installation import eq8_equivalent, noise_amplification_of, physical_equivalent

LEVELS_DEG = (15.0, 30.0, 45.0, 60.0, 75.0)
# a condition number beyond this: the angle set is singular (its axes coplanar)
SINGULAR_CONDITION = 1e12
FACTORS = ("alpha1", "alpha2", "alpha3", "beta1", "beta2", "beta3")


def l25_array() -> np.ndarray:
    """The L25(5^6) orthogonal array, 25 runs x 6 columns of levels 0..4."""
    runs = []
    for a in range(5):
        for b in range(5):
            runs.append([a, b, (a + b) % 5, (a + 2 * b) % 5, (a + 3 * b) % 5, (a + 4 * b) % 5])
    return np.array(runs, dtype=int)


def noise_amplification(alpha_deg, beta_deg, model: str) -> tuple[float, float]:
    """Horizontal and vertical noise amplification of the compensation the
    model implies (equal, independent noise on the three sensors): sqrt of
    the diagonal of M^-1 M^-T, the horizontal one the RMS of x and y."""
    return noise_amplification_of(measurement_matrix(np.radians(alpha_deg), np.radians(beta_deg),
                                                     "paper" if model == "eq8" else "physical"))


def evaluate(alpha_deg, beta_deg, bias: float, model: str) -> dict[str, float]:
    """Equivalent horizontal amplitude and vertical value for one angle set,
    the condition number and the noise amplification (horizontal, vertical)."""
    m = measurement_matrix(np.radians(alpha_deg), np.radians(beta_deg), "physical")
    kappa = condition_number(m)  # the same for both models: cond(C^-1) = cond(C) = cond(M^T)
    singular = not np.isfinite(kappa) or kappa > SINGULAR_CONDITION
    nan = float("nan")
    noise_h, noise_v = (nan, nan) if singular else noise_amplification(alpha_deg, beta_deg, model)
    if model == "eq8":  # Eq. 8 is a formula of the angles: it has a value for a singular set too
        e = eq8_equivalent(alpha_deg, beta_deg, bias)
        return {"N": e.north, "U": e.up, "cond": kappa, "noise": noise_h, "noise_vertical": noise_v}
    if singular:
        return {"N": nan, "U": nan, "cond": float("inf"), "noise": nan, "noise_vertical": nan}
    p = physical_equivalent(alpha_deg, beta_deg, bias)
    return {"N": p.north, "U": p.up, "cond": p.condition_number, "noise": noise_h, "noise_vertical": noise_v}


@dataclass
class OrthogonalExperiment:
    runs: list[dict]  # per run: levels, angles, responses
    k_means: dict[str, dict[str, list[float]]]  # response -> factor -> mean per level (nan: no run)
    ranges: dict[str, dict[str, float]]  # response -> factor -> range R
    # response -> factor -> level minimising |response|; None: a tie
    best_levels_deg: dict[str, dict[str, float | None]]
    level_runs: dict[str, dict[str, list[int]]]  # response -> factor -> runs behind each level mean
    ties: dict[str, dict[str, list[float]]]  # response -> factor -> the levels tied for best (when it is a tie)

    @property
    def singular_runs(self) -> list[int]:
        """Runs (1-based) whose three axes are coplanar: no triad can measure there."""
        return [i for i, r in enumerate(self.runs, start=1) if not r["cond"] < SINGULAR_CONDITION]


# Level means closer than this (relative to the response's scale) are a tie:
# an L25 mean of five runs carries round-off far below it.
TIE_RELATIVE = 1e-9


def _best_level(means: list[float]) -> tuple[float | None, list[float]]:
    """(the best level, []) or (None, the tied levels)."""
    finite = [(m, LEVELS_DEG[i]) for i, m in enumerate(means) if np.isfinite(m)]
    if not finite:
        return None, []
    finite.sort()
    scale = max(abs(m) for m, _ in finite) or 1.0
    tied = [lvl for m, lvl in finite if m - finite[0][0] <= TIE_RELATIVE * scale]
    return (tied[0], []) if len(tied) == 1 else (None, sorted(tied))


def orthogonal_experiment(bias: float = 2.0, model: str = "eq8") -> OrthogonalExperiment:
    """The L25 runs and the range analysis of |N| and |U|.  A singular run (no
    physical response) leaves its levels' means to fewer runs, which the
    result counts (level_runs); equal means are reported as a tie, not a best."""
    table = l25_array()
    runs = []
    for levels in table:
        angles = [LEVELS_DEG[i] for i in levels]
        alpha, beta = angles[:3], angles[3:]
        runs.append({"levels": levels.tolist(), "alpha_deg": alpha, "beta_deg": beta,
                     **evaluate(alpha, beta, bias, model)})
    k_means: dict[str, dict[str, list[float]]] = {}
    ranges: dict[str, dict[str, float]] = {}
    best: dict[str, dict[str, float | None]] = {}
    level_runs: dict[str, dict[str, list[int]]] = {}
    ties: dict[str, dict[str, list[float]]] = {}
    for resp in ("N", "U"):
        values = np.array([abs(r[resp]) for r in runs])
        k_means[resp], ranges[resp], best[resp], level_runs[resp], ties[resp] = {}, {}, {}, {}, {}
        for col, factor in enumerate(FACTORS):
            means, counts = [], []
            for lvl in range(5):
                v = values[table[:, col] == lvl]
                v = v[np.isfinite(v)]  # singular runs have no physical response
                means.append(float(v.mean()) if v.size else float("nan"))
                counts.append(int(v.size))
            k_means[resp][factor] = means
            level_runs[resp][factor] = counts
            finite = [m for m in means if np.isfinite(m)]
            ranges[resp][factor] = float(max(finite) - min(finite)) if finite else float("nan")
            best[resp][factor], tied = _best_level(means)
            if tied:
                ties[resp][factor] = tied
    return OrthogonalExperiment(runs, k_means, ranges, best, level_runs, ties)


def influence_order(ranges: dict[str, float]) -> str:
    """'alpha1 = alpha2 > beta1': factors by range, equal ranges (within
    TIE_RELATIVE of the largest) joined by '=' instead of ordered by round-off."""
    def value(f: str) -> float:
        return float(np.nan_to_num(ranges[f], nan=-1.0))

    order = sorted(ranges, key=lambda f: -value(f))
    scale = max((abs(r) for r in ranges.values() if np.isfinite(r)), default=1.0) or 1.0
    groups: list[list[str]] = [[order[0]]]
    for f in order[1:]:
        if abs(value(groups[-1][0]) - value(f)) <= TIE_RELATIVE * scale:
            groups[-1].append(f)
        else:
            groups.append([f])
    names = list(ranges)
    return " > ".join(" = ".join(sorted(g, key=names.index)) for g in groups)


def _cond_text(kappa: float) -> str:
    return f"{kappa:.2f}" if kappa < SINGULAR_CONDITION else "singular"


def _response_text(value: float) -> str:
    return f"{value:8.4f}" if np.isfinite(value) else f"{'-':>8}"  # a singular run has no physical response


def _level_text(mean: float, runs: int, balanced: int = 5) -> str:
    text = f"{mean:7.4f}" if np.isfinite(mean) else "      -"
    return text + (f"[{runs}]" if runs != balanced else "   ")


def format_orthogonal_experiment(result: OrthogonalExperiment, model: str, unit: str = "mGal") -> str:
    lines = [f"L25(5^6) orthogonal experiment, levels {', '.join(f'{x:g}' for x in LEVELS_DEG)} deg, model {model}, "
             f"responses in {unit}", ""]
    lines.append(f"{'run':>3}  {'alpha (deg)':>14}  {'beta (deg)':>14}  {'N/E':>8} {'U':>8} {'cond':>7}")
    for i, r in enumerate(result.runs, start=1):
        lines.append(
            f"{i:>3}  {'/'.join(f'{x:g}' for x in r['alpha_deg']):>14}  "
            f"{'/'.join(f'{x:g}' for x in r['beta_deg']):>14}  "
            f"{_response_text(r['N'])} {_response_text(r['U'])} {_cond_text(r['cond']):>7}"
        )
    singular = result.singular_runs
    listed = (f"{len(singular)} of 25 runs are singular installations (runs {', '.join(map(str, singular))}: "
              "three axes in one plane)")
    if singular and any(not np.isfinite(result.runs[i - 1]["N"]) for i in singular):
        lines += ["", f"note: {listed}, with no physical response; the level means they belong to are taken over "
                  "fewer runs, [n] after a mean, and the array is no longer balanced for them"]
    elif singular:
        lines += ["", f"note: {listed}; Eq. 8 still gives them values, which no real triad could measure"]
    for resp in ("N", "U"):
        lines += ["", f"range analysis of |{resp}| (mean per level K1..K5, [runs] when fewer than 5; range R):"]
        for factor in FACTORS:
            k = result.k_means[resp][factor]
            n = result.level_runs[resp][factor]
            b = result.best_levels_deg[resp][factor]
            tied = result.ties[resp].get(factor)
            verdict = (f"best {b:g} deg" if b is not None else
                       f"tie: {'/'.join(f'{x:g}' for x in tied)} deg" if tied else "no level has a run")
            empty = sum(1 for c in n if c == 0)
            if empty and (b is not None or tied):
                verdict += f" (of the {5 - empty} levels with runs)"
            lines.append(f"  {factor:>6}: " + " ".join(_level_text(x, c) for x, c in zip(k, n))
                         + f"  R = {result.ranges[resp][factor]:.4f}   {verdict}")
        lines.append(f"  influence on |{resp}|: " + influence_order(result.ranges[resp]))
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


# ------------------------------------------------- the installation's symmetries
#
# Every objective is a function of the s-frame equivalent bias e = M^-1 b
# (b equal on the three sensors) through |e_h| (the modulated amplitude,
# horizontal) and |e_z| (vertical), of kappa_2(M) and of the noise
# amplification diag(M^-1 M^-T) (horizontal: the mean of x and y).  An
# operation on the three axes u_i (the rows of M) that leaves all of them
# unchanged gives the same physics:
#
#   * a permutation P of the sensors: M -> P M, so M^-1 b -> M^-1 P^T b =
#     M^-1 b because P^T b = b for equal biases (kappa and M^-1 M^-T unchanged);
#   * a rotation R about the rotation axis z (a common azimuth offset; the
#     turntable's zero): M -> M R^T, e -> R e: |e_h|, e_z, kappa unchanged,
#     and the trace of the horizontal block of R (M^-1 M^-T) R^T is the old one;
#   * a mirror through a vertical plane, x -> -x (beta -> -beta), and the
#     upside-down mirror z -> -z (alpha -> -alpha): M -> M D, D = diag(+-1):
#     e -> D e, so |e_h|, |e_z|, kappa and the noise diagonal are unchanged.
#
# Reversing one sensor (u_i -> -u_i) is not among them: its bias then acts
# as -b_i on e, which changes |e| (tests/python/test_installation_analysis.py
# shows both).  Two designs are the same when some permutation and mirror of
# one, turned about z by the best angle, puts every axis within `tolerance`
# of the other's.


def axes_of(alpha_deg, beta_deg) -> np.ndarray:
    """Rows u_i of a design in s (x right, y forward, z up)."""
    return axes_s_frame(np.radians(alpha_deg), np.radians(beta_deg))


def same_design(a: tuple, b: tuple, tolerance_rad: float = 0.01) -> bool:
    """Whether designs a = (alpha_deg, beta_deg) and b are one up to the
    symmetries above."""
    u = axes_of(*a)
    v_all = axes_of(*b)
    for perm in itertools.permutations(range(3)):
        for mirror_x in (1.0, -1.0):
            for mirror_z in (1.0, -1.0):
                v = v_all[list(perm)] * np.array([mirror_x, 1.0, mirror_z])
                # the rotation about z that brings v closest to u (least squares, closed form)
                c = float(np.sum(v[:, 0] * u[:, 0] + v[:, 1] * u[:, 1]))
                s = float(np.sum(v[:, 0] * u[:, 1] - v[:, 1] * u[:, 0]))
                g = np.arctan2(s, c)
                w = np.column_stack([np.cos(g) * v[:, 0] - np.sin(g) * v[:, 1],
                                     np.sin(g) * v[:, 0] + np.cos(g) * v[:, 1], v[:, 2]])
                if np.max(np.linalg.norm(w - u, axis=1)) < tolerance_rad:
                    return True
    return False


CONDITION_BOUND_RELATIVE = 0.01  # kappa within 1 % of --cond-max: the optimum sits on the bound


@dataclass
class Optimum:
    alpha_deg: list[float]
    beta_deg: list[float]
    value: float
    responses: dict[str, float]
    copies: int = 1  # runs that found this design (up to its symmetries)
    on_condition_bound: bool = False  # kappa at --cond-max: the bound, not the objective, stops it
    on_alpha_bound: bool = False  # an axis at alpha = +-90 deg (along the rotation axis)


def optimise(objective: str = "vertical", bias: float = 2.0, model: str = "physical", cond_max: float = 20.0,
             top: int = 5, seed: int = 1, runs: int | None = None, progress=None) -> list[Optimum]:
    """Best angle sets from `runs` differential-evolution runs (distinct
    seeds; default top + 2), alpha in [-90, 90] deg, beta in [-180, 180] deg,
    kappa_2 <= cond_max.  Designs equal up to the installation's symmetries
    are one (same_design; `copies` counts them).  progress(k) after run k."""
    if objective not in OBJECTIVES:
        raise ValueError(f"objective {objective!r}: allowed {', '.join(OBJECTIVES)}")
    bounds = [(-90.0, 90.0)] * 3 + [(-180.0, 180.0)] * 3
    found: list[Optimum] = []
    for k in range(runs or max(top, 1) + 2):
        res = optimize.differential_evolution(
            objective_value, bounds, args=(objective, bias, model, cond_max), seed=seed + k, tol=1e-10,
            maxiter=300, polish=True,
        )
        angles = np.round(res.x, 4)
        r = evaluate(angles[:3], angles[3:], bias, model)
        found.append(Optimum(angles[:3].tolist(), angles[3:].tolist(), float(res.fun), r,
                             on_condition_bound=bool(r["cond"] >= cond_max * (1 - CONDITION_BOUND_RELATIVE)),
                             on_alpha_bound=bool(np.any(np.abs(angles[:3]) >= 90.0 - 1e-3))))
        if progress is not None:
            progress(k + 1)
    found.sort(key=lambda o: o.value)
    distinct: list[Optimum] = []
    for o in found:
        twin = next((d for d in distinct if same_design((d.alpha_deg, d.beta_deg), (o.alpha_deg, o.beta_deg))), None)
        if twin is None:
            distinct.append(o)
        else:
            twin.copies += 1
    return distinct[:top]
