"""Files a run leaves behind: CSV time series, PNG plots (matplotlib, Agg),
markdown.  Units at this edge: m/s, n mile, arcmin."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..io.table import read_table, write_table  # noqa: E402
from ..io.vocabulary import ERROR_COLUMNS, SIL_RESOLUTION  # noqa: E402
from ..sim.units import ARCMIN, NMI, to_unit  # noqa: E402

SERIES_COLUMNS = (
    "time_s", "dPe_m", "dPn_m", "dVe_mps", "dVn_mps", "phi_e_arcmin", "phi_n_arcmin", "phi_u_arcmin",
)


def series_from_result(result, every: int = 1) -> dict[str, np.ndarray]:
    """The error series of a SilResult (decimated by `every` outputs)."""
    sl = slice(every - 1, None, every)
    pos = result.position_error_enu_m[sl]
    vel = result.velocity_error_enu_mps[sl]
    att = result.attitude_error_n_rad[sl] / ARCMIN
    return {
        "time_s": result.time_s[sl],
        "dPe_m": pos[:, 0], "dPn_m": pos[:, 1],
        "dVe_mps": vel[:, 0], "dVn_mps": vel[:, 1],
        "phi_e_arcmin": att[:, 0], "phi_n_arcmin": att[:, 1], "phi_u_arcmin": att[:, 2],
    }


def write_series(path: Path, series: dict[str, np.ndarray], metadata: dict | None = None) -> None:
    """An error series as a table of the output vocabulary (plain CSV header,
    sidecar JSON with the frame and units; host/io)."""
    columns = [c for c in ERROR_COLUMNS if c.name in series]
    write_table(path.with_suffix(""), columns, {c.name: series[c.name] for c in columns},
                resolution=SIL_RESOLUTION, metadata=metadata or {})


def read_series(path: Path) -> dict[str, np.ndarray]:
    return dict(read_table(path).columns)


def plot_fig2(series: dict[str, dict[str, np.ndarray]], path_velocity: Path, path_position: Path, title: str) -> None:
    """Fig. 2 of the paper: (a) velocity errors, (b) position errors, schemes overlaid."""
    for path, keys, unit, scale, what in (
        (path_velocity, ("dVe_mps", "dVn_mps"), "m/s", 1.0, "velocity error"),
        (path_position, ("dPe_m", "dPn_m"), "n mile", 1.0 / NMI, "position error"),
    ):
        fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
        for ax, key, direction in zip(axes, keys, ("east", "north")):
            for name, s in series.items():
                ax.plot(s["time_s"] / 3600.0, s[key] * scale, label=name, linewidth=1.0)
            ax.set_ylabel(f"{direction} {what} ({unit})")
            ax.grid(True, alpha=0.3)
        axes[0].legend(loc="best", fontsize=8)
        axes[-1].set_xlabel("time (h)")
        fig.suptitle(title)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def plot_budget(budget: dict[str, list[dict]], path: Path, title: str) -> None:
    """Bar chart of each error source's contribution (max horizontal position error), one panel per scheme."""
    schemes = list(budget)
    fig, axes = plt.subplots(len(schemes), 1, figsize=(9, 2.6 * len(schemes) + 0.8), squeeze=False)
    for ax, scheme in zip(axes[:, 0], schemes):
        rows = budget[scheme]
        names = [r["source"] for r in rows]
        nonlinear = [r["dP_h_max_nmi"] for r in rows]
        linear = [r.get("eq9_dP_h_max_nmi", np.nan) for r in rows]
        y = np.arange(len(names))
        ax.barh(y - 0.2, nonlinear, height=0.4, label="nonlinear run (source alone)")
        ax.barh(y + 0.2, linear, height=0.4, label="error equations (Eq. 9)", alpha=0.7)
        ax.set_yticks(y)
        ax.set_yticklabels(names, fontsize=8)
        ax.invert_yaxis()
        ax.set_title(scheme, fontsize=10)
        ax.set_xlabel("max horizontal position error over 24 h (n mile)")
        ax.grid(True, axis="x", alpha=0.3)
    axes[0, 0].legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_model_comparison(pairs: dict[str, tuple[dict, dict]], path: Path) -> None:
    """Position error of the nonlinear runs against the error-equation model."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for name, (nonlinear, linear) in pairs.items():
        for ax, key, direction in zip(axes, ("dPe_m", "dPn_m"), ("east", "north")):
            line, = ax.plot(nonlinear["time_s"] / 3600, nonlinear[key] / NMI, linewidth=1.0, label=f"{name} (nonlinear)")
            ax.plot(linear["time_s"] / 3600, linear[key] / NMI, "--", color=line.get_color(), linewidth=1.0,
                    label=f"{name} (Eq. 9)")
            ax.set_ylabel(f"{direction} position error (n mile)")
            ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[1].set_xlabel("time (h)")
    fig.suptitle("Nonlinear SIL runs (solid) against the linear error equations (dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for row in rows:
        out.append("| " + " | ".join(str(x) for x in row) + " |")
    return "\n".join(out)


# ------------------------------------------------- the experiment's report

TABLE_KEYS = ("dVe_max_mps", "dVn_max_mps", "dPe_max_nmi", "dPn_max_nmi")
TABLE_HEADERS = ("dVe (m/s)", "dVn (m/s)", "dPe (n mile)", "dPn (n mile)")


def _fmt(x: float, digits: int = 2) -> str:
    return f"{x:.{digits}f}"


def _per_axis(values_si: Sequence[float], dimension: str, unit: str) -> str:
    """'0.01 deg/h' when the three axes agree, else '0.01/0.02/0.01 deg/h'."""
    shown = [f"{to_unit(v, dimension, unit):g}" for v in values_si]
    return f"{shown[0] if len(set(shown)) == 1 else '/'.join(shown)} {unit}"


def _place(s) -> str:
    lat = to_unit(s.initial.latitude_rad, "angle", "deg")
    lon = to_unit(s.initial.longitude_rad, "angle", "deg")
    where = f"{abs(lat):g} deg {'N' if lat >= 0 else 'S'} {abs(lon):g} deg {'E' if lon >= 0 else 'W'}"
    if s.trajectory.kind == "stationary":
        return f"stationary at {where}"
    return f"a ship at {to_unit(s.trajectory.speed_mps, 'speed', 'kn'):g} kn from {where}"


def _rotation(t) -> str:
    rate = f"{to_unit(t.rate_rad_s, 'rate', 'deg/s'):g} deg/s"
    return {
        "continuous": f"continuous rotation at {rate}",
        "reversing": f"rotation at {rate} reversing every {t.turns_per_reversal} turn(s)",
        "positions": f"stop-and-rotate over {len(t.positions_rad)} positions, {t.dwell_s:g} s dwell",
    }.get(t.scheme, "no rotation")


def _setup_paragraph(setup, wall_s: float, runs: int) -> list[str]:
    """What was run, with the values of the scenario (the primary variant)."""
    g, a, t = setup.gyro, setup.accel, setup.turntable
    return [
        f"{setup.duration_s / 3600:g} h, {_place(setup)}, {_rotation(t)}, the paper's error set "
        f"(gyro drift {_per_axis(g.bias, 'rate', 'deg/h')}, accelerometer bias {_per_axis(a.bias, 'acceleration', 'mGal')}, "
        f"white noise {_per_axis(g.noise, 'rate', 'deg/h')} and {_per_axis(a.noise, 'acceleration', 'mGal')}, "
        f"scale factor {_per_axis(g.scale_factor, 'ratio', 'ppm')} / {_per_axis(a.scale_factor, 'ratio', 'ppm')}, "
        f"platform angle error {to_unit(t.encoder_bias_rad, 'angle', 'arcmin'):g} arcmin).  Full SIL pipeline: "
        "simulated non-orthogonal IMU counts -> C navigation core (compensation with M^-1, s-frame mechanisation, "
        "modulation compensation) -> errors against the truth.  Reading the numbers, assumptions and the physics: "
        "docs/reproduction.md.",
        "",
        f"Wall time of the whole experiment: {wall_s:.0f} s ({runs} runs).",
        "",
    ]


def _table2_section(summary: list[dict], primary: tuple[str, str], setup) -> list[str]:
    lines = [
        "## Table 2: ours beside the paper's",
        "",
        f"Primary variant: **{primary[0]} model** (sensors follow Eq. 5), **{primary[1]} gyros**. "
        "max |error| over the run; Monte Carlo mean +- standard deviation over "
        f"{summary[0]['monte_carlo']['runs']} noise seeds.",
        "",
    ]
    rows = []
    for e in summary:
        mc = e["monte_carlo"]
        cells = [e["scheme"]]
        for k in TABLE_KEYS:
            cells.append(f"{e[k]:.2f} ({mc[k + '_mean']:.2f} +- {mc[k + '_std']:.1e})")
        cells.append(" / ".join(_fmt(e["paper"][k]) for k in TABLE_KEYS))
        rows.append(cells)
    lines.append(markdown_table(["scheme", *TABLE_HEADERS, "paper dVe / dVn / dPe / dPn"], rows))
    if "without_gyro_scale_factor" in summary[0]:
        rate = f"{to_unit(setup.turntable.rate_rad_s, 'rate', 'deg/s'):g} deg/s"
        lines += ["", "The same without the gyro scale-factor error (which, on a one-way rotation, acts on the "
                  f"table's own {rate}; see the budget):", ""]
        lines.append(markdown_table(
            ["scheme", *TABLE_HEADERS],
            [[e["scheme"]] + [_fmt(e["without_gyro_scale_factor"][k]) for k in TABLE_KEYS] for e in summary]))
    return lines


def _readings_section(summary: list[dict]) -> list[str]:
    lines = ["", "## Every reading", "",
             "The paper's text leaves two things open: whether the sensors follow Eq. 5 (paper model) or measure "
             "the projection of the input on their axis (physical model), and whether the gyros are installed "
             "non-orthogonally too.  All four readings (the orthogonal scheme has only two):", ""]
    rows = [[e["scheme"], v["model"], v["gyros"]] + [_fmt(v[k]) for k in TABLE_KEYS]
            for e in summary for v in e["variants"]]
    lines.append(markdown_table(["scheme", "model", "gyros", *TABLE_HEADERS], rows))
    lines += ["", "![velocity errors](fig2_velocity.png)", "", "![position errors](fig2_position.png)", "",
              "Physical model: ![physical position errors](physical_position.png)", ""]
    return lines


def _budget_why(setup) -> str:
    """Why the budget looks as it does, with the scenario's rate, scale factor and encoder error."""
    t, g = setup.turntable, setup.gyro
    rate = f"{to_unit(t.rate_rad_s, 'rate', 'deg/s'):g} deg/s"
    sf_rate = _per_axis([sf * t.rate_rad_s for sf in g.scale_factor], "rate", "deg/h")
    return ("Single-axis rotation modulates what lies across the rotation axis and nothing along it: the "
            "equivalent drift along the axis (each gyro's share of it is its weight in the third row of M^-1) "
            "and the scale-factor error times the table's own rate (a one-way continuous rotation at "
            f"{rate} reads {_per_axis(g.scale_factor, 'ratio', 'ppm')} as {sf_rate} about the axis) turn the "
            "heading steadily, and a heading error at rest couples through the earth rate into position.  The "
            f"{to_unit(t.encoder_bias_rad, 'angle', 'arcmin'):g} arcmin encoder error enters once, as an "
            "initial heading error of the IMU frame.")


def _budget_section(budgets: dict, setup) -> list[str]:
    lines = ["## Error budget", "",
             "Each error source alone (all others off), primary variant, nonlinear run beside the error "
             "equations (Eq. 9).  Max over the run of the horizontal position and velocity error.", ""]
    for scheme, rows_b in budgets.items():
        if not rows_b:
            continue
        lines += [f"### {scheme}", ""]
        lines.append(markdown_table(
            ["source", "dP_h max (n mile)", "Eq. 9 (n mile)", "dV_h max (m/s)"],
            [[r["source"], _fmt(r["dP_h_max_nmi"], 3),
              _fmt(r["eq9_dP_h_max_nmi"], 3) if "eq9_dP_h_max_nmi" in r else "(noise: see sigma below)",
              _fmt(r["dV_h_max_mps"], 3)] for r in rows_b]))
        lines.append("")
    if any(budgets.values()):
        top = {s: rows_b[0]["source"] for s, rows_b in budgets.items() if rows_b}
        lines += ["![error budget](budget.png)", "",
                  "What dominates: " + "; ".join(f"{s}: {src}" for s, src in top.items()) + ".",
                  _budget_why(setup), ""]
    return lines


def _error_model_section(agree: list[dict], noise: list[tuple[str, dict]]) -> list[str]:
    lines = ["## Error equations against the nonlinear runs", "",
             "Relative difference of the linear model's max errors from the nonlinear run's:", ""]
    lines.append(markdown_table(
        ["case", "dPe", "dPn", "dVe", "dVn"],
        [[a["case"]] + [f"{100 * a['rel_' + k]:+.2f} %" for k in ("dPe_max_nmi", "dPn_max_nmi", "dVe_max_mps", "dVn_max_mps")]
         for a in agree]))
    lines += ["", "![error model](error_model.png)", ""]
    if noise:
        lines += ["Noise alone, 1-sigma at the end of the run from the error equations' covariance: " + "; ".join(
            f"{k.split('/')[0]}: dPe {v['dPe_sigma_m']:.1f} m, dPn {v['dPn_sigma_m']:.1f} m" for k, v in noise) + ".", ""]
    return lines


def experiment_report(setup, primary: tuple[str, str], summary: list[dict], budgets: dict, agree: list[dict],
                      noise: list[tuple[str, dict]], wall_s: float, runs: int) -> str:
    """report.md of the 24 h experiment.  setup: the scenario of the primary
    variant (its values make the set-up text); summary, budgets, agree: the
    experiment's tables; noise: (case, 1-sigma at the end) of the Eq. 9 model."""
    lines = ["# Non-orthogonal single-axis rotating SINS: the paper's experiment, reproduced", ""]
    lines += _setup_paragraph(setup, wall_s, runs)
    lines += _table2_section(summary, primary, setup)
    lines += _readings_section(summary)
    lines += _budget_section(budgets, setup)
    lines += _error_model_section(agree, noise)
    lines += ["## Files", "",
              "- `table2.json` — the table above (one object per scheme, with the paper's values and every variant)",
              "- `budget.json`, `error_model.json` — the budget and the model comparison",
              "- `series/*.csv` — error time series of every variant (every 10 s; ENU; m, m/s, arcmin)",
              "- `fig2_*.png`, `physical_*.png`, `budget.png`, `error_model.png` — the plots", ""]
    return "\n".join(lines)
