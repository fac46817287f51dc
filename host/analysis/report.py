"""Files a run leaves behind: CSV time series, PNG plots (matplotlib, Agg),
markdown.  Units at this edge: m/s, n mile, arcmin."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np

from ..io.table import write_table
from ..io.vocabulary import ERROR_COLUMNS, SIL_RESOLUTION
from ..sim.units import ARCMIN, ARCSEC, NMI, to_unit


def write_series(path: Path, series: dict[str, np.ndarray], metadata: dict | None = None) -> None:
    """An error series as a table of the output vocabulary (plain CSV header,
    sidecar JSON with the frame and units; host/io)."""
    columns = [c for c in ERROR_COLUMNS if c.name in series]
    write_table(path.with_suffix(""), columns, {c.name: series[c.name] for c in columns},
                resolution=SIL_RESOLUTION, metadata=metadata or {"kind": "sil", "name": path.stem})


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


def _spans_decades(values, decades: float = 2.0) -> bool:
    """Positive values whose largest is more than 10^decades times the smallest."""
    v = np.asarray([x for x in values if np.isfinite(x) and x > 0], dtype=float)
    return v.size > 1 and v.max() > 10.0**decades * v.min()


BUDGET_DECADES = 6  # a log budget axis spans at most this many decades below its largest bar


def plot_budget(budget: dict[str, list[dict]], path: Path, title: str) -> None:
    """Bar chart of each error source's contribution (max horizontal position
    error), one panel per scheme; a log axis when the sources span decades."""
    schemes = [s for s in budget if budget[s]]
    all_values = [r[k] for s in schemes for r in budget[s] for k in ("dP_h_max_nmi", "eq9_dP_h_max_nmi") if k in r]
    log = _spans_decades(all_values)
    # the axis starts a little below the smallest value, but no more than
    # BUDGET_DECADES below the largest: a source that small is nothing here
    largest = max(all_values, default=1.0)
    floor = max(min((v for v in all_values if v > 0), default=largest) / 3,
                largest * 10.0**-BUDGET_DECADES) if log else 0.0
    fig, axes = plt.subplots(len(schemes), 1, figsize=(9, 2.6 * len(schemes) + 0.8), squeeze=False, sharex=log)
    for ax, scheme in zip(axes[:, 0], schemes):
        rows = budget[scheme]
        names = [r["source"] for r in rows]
        nonlinear = np.array([r["dP_h_max_nmi"] for r in rows])
        linear = np.array([r.get("eq9_dP_h_max_nmi", np.nan) for r in rows])
        y = np.arange(len(names))
        if log:  # bars from a floor below the smallest value, so every source shows
            ax.barh(y - 0.2, np.maximum(nonlinear, floor) - floor, left=floor, height=0.4,
                    label="nonlinear run (source alone)")
            ax.barh(y + 0.2, np.maximum(np.nan_to_num(linear), floor) - floor, left=floor, height=0.4,
                    label="error equations (Eq. 9)", alpha=0.7)
            ax.set_xscale("log")
            ax.set_xlim(left=floor)
        else:
            ax.barh(y - 0.2, nonlinear, height=0.4, label="nonlinear run (source alone)")
            ax.barh(y + 0.2, linear, height=0.4, label="error equations (Eq. 9)", alpha=0.7)
        ax.set_yticks(y)
        ax.set_yticklabels(names, fontsize=8)
        ax.invert_yaxis()
        ax.set_title(scheme, fontsize=10)
        ax.grid(True, axis="x", alpha=0.3)
    axes[-1, 0].set_xlabel("max horizontal position error over the run (n mile" +
                           (f", log scale; below {floor:.0e} drawn at the axis)" if log else ")"))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=2, fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.975))
    fig.suptitle(title, y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.965))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_model_comparison(pairs: dict[str, tuple[dict, dict]], path: Path) -> None:
    """Position error of the nonlinear runs against the error-equation model,
    and below them the residual (nonlinear - Eq. 9) on the nonlinear run's instants."""
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True,
                             gridspec_kw={"height_ratios": (3, 3, 2, 2)})
    for k, (name, (nonlinear, linear)) in enumerate(pairs.items()):
        color = f"C{k % 10}"
        t = nonlinear["time_s"]
        for ax, res_ax, key, direction in zip(axes[:2], axes[2:], ("dPe_m", "dPn_m"), ("east", "north")):
            ax.plot(t / 3600, nonlinear[key] / NMI, linewidth=1.0, color=color, label=f"{name} (nonlinear)")
            ax.plot(linear["time_s"] / 3600, linear[key] / NMI, "--", color=color, linewidth=1.0,
                    label=f"{name} (Eq. 9)")
            ax.set_ylabel(f"{direction} position error (n mile)")
            residual = nonlinear[key] - np.interp(t, linear["time_s"], linear[key])
            res_ax.plot(t / 3600, residual, linewidth=1.0, color=color, label=name)
            res_ax.set_ylabel(f"{direction}: nonlinear - Eq. 9 (m)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=2)
    axes[-1].set_xlabel("time (h)")
    fig.suptitle("Nonlinear SIL runs (solid) against the linear error equations (dashed), and their residual")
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
        f"(gyro drift {_per_axis(g.bias, 'rate', 'deg/h')}, accelerometer bias "
        f"{_per_axis(a.bias, 'acceleration', 'mGal')}, "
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
    caveat = duration_caveat(setup.duration_s)
    if caveat:
        lines += [f"**Not comparable with the paper's column:** {caveat}.", ""]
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


def _self_alignment_section(summary: list[dict]) -> list[str]:
    """The primary variant told its attitude beside it started by self-alignment."""
    entries = [e for e in summary if "self_aligned" in e]
    if not entries:
        return []
    a0 = entries[0]["self_aligned"]["alignment"]
    lines = ["", "## Self-aligned start-up", "",
             "The same runs, the system told only its position: it aligns itself (inertial-frame coarse "
             f"alignment, then the Kalman filter on zero velocity with the table turning; docs/alignment.md), "
             f"reaching NAV at {a0['time_to_nav_s'] / 60:.0f} min, then navigates free for the same time; the "
             "table is over the free navigation from NAV on.  Heading and tilt errors of the IMU frame at NAV "
             "against the truth, and the filter's own sigma:", ""]
    rows = []
    for e in entries:
        sa, a = e["self_aligned"], e["self_aligned"]["alignment"]
        rows.append([e["scheme"], " / ".join(_fmt(e[k]) for k in TABLE_KEYS),
                     " / ".join(_fmt(sa[k]) for k in TABLE_KEYS),
                     f"{a['heading_error_rad'] / ARCSEC:+.1f} ({a['heading_sigma_rad'] / ARCSEC:.1f})",
                     f"{a['tilt_error_rad'][0] / ARCSEC:+.3f} / {a['tilt_error_rad'][1] / ARCSEC:+.3f} "
                     f"({a['tilt_sigma_rad'] / ARCSEC:.3f})",
                     f"{a['vehicle_heading_error_rad'] / ARCMIN:+.2f}"])
    lines.append(markdown_table(
        ["scheme", "attitude given: dVe / dVn / dPe / dPn", "self-aligned: dVe / dVn / dPe / dPn",
         "heading error at NAV, arcsec (sigma)", "tilt E / N, arcsec (sigma)", "vehicle heading, arcmin"], rows))
    lines += ["", "Why the difference: the fine alignment with the table turning estimates the residual gyro and "
              "accelerometer biases, the one along the rotation axis too (the unmodulated drift the budget shows "
              "dominating), and feeds them into the compensation before NAV; the given-attitude runs navigate with "
              "them uncompensated (`calibration = \"none\"`).  On a one-way rotation the gyro scale factor times "
              "the table's rate is a constant drift about the axis as well, and it is estimated with the axis bias.  "
              "The vehicle heading adds the encoder's error; the IMU frame, which navigates, does not see it.", ""]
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
        [[a["case"]] + [f"{100 * a['rel_' + k]:+.2f} %"
                        for k in ("dPe_max_nmi", "dPn_max_nmi", "dVe_max_mps", "dVn_max_mps")]
         for a in agree]))
    lines += ["", "![error model](error_model.png)", ""]
    if noise:
        lines += ["Noise alone, 1-sigma at the end of the run from the error equations' covariance: " + "; ".join(
            f"{k.split('/')[0]}: dPe {v['dPe_sigma_m']:.1f} m, dPn {v['dPn_sigma_m']:.1f} m" for k, v in noise)
            + ".", ""]
    return lines


def duration_caveat(duration_s: float, paper_s: float = 24 * 3600.0) -> str | None:
    """Why a run of another length than the paper's is not comparable with it, or None."""
    if abs(duration_s - paper_s) <= 1e-6 * paper_s:
        return None
    return (f"a {duration_s / 3600:g} h run: its maxima are not comparable with the paper's {paper_s / 3600:g} h "
            "values (the errors of a rotating INS grow over the Schuler and earth periods; run `rins experiment` "
            "without --duration for the paper's case)")


def _max_position_nmi(entry: dict) -> float:
    return max(entry["dPe_max_nmi"], entry["dPn_max_nmi"])


def verdict(summary: list[dict], duration_s: float) -> str:
    """The answer in one sentence: does a non-orthogonal installation beat the
    orthogonal one on the max position error, with the paper's sensor model
    and with the physical one (each with non-orthogonal gyros), beside what
    the paper's Table 2 says."""
    ortho = next(e for e in summary if e["key"] == "orthogonal")
    others = [e for e in summary if e is not ortho]
    parts = []
    for model, reading in (("paper", "the paper's sensor model (Eq. 5)"), ("physical", "the physical sensor model")):
        def value(e: dict, model: str = model) -> float:
            v = next(v for v in e["variants"] if v["model"] == model and v["gyros"] == "non-orthogonal")
            return _max_position_nmi(v)

        base = value(ortho)
        better = [e for e in others if value(e) < base]
        best = min(others, key=value)
        names = [e["scheme"] for e in better]
        share = ("every non-orthogonal scheme beats" if len(better) == len(others) else
                 "no non-orthogonal scheme beats" if not better else
                 f"only {' and '.join(names) if len(names) < 3 else ', '.join(names)} "
                 f"beat{'s' if len(names) == 1 else ''}")
        parts.append(f"with {reading} {share} the orthogonal one (max position error "
                     f"{min(value(e) for e in others):.3g} to {max(value(e) for e in others):.3g} n mile against "
                     f"{base:.3g}; best {best['scheme']})")
    paper_base = _max_position_nmi(ortho["paper"])
    paper_better = sum(_max_position_nmi(e["paper"]) < paper_base for e in others)
    paper = ("all three" if paper_better == len(others) else f"{paper_better} of {len(others)}")
    caveat = duration_caveat(duration_s)
    return (f"**Verdict** (over {duration_s / 3600:g} h, non-orthogonal gyros): " + "; ".join(parts)
            + f".  The paper's Table 2: {paper} beat the orthogonal scheme."
            + (f"  {caveat[0].upper() + caveat[1:]}." if caveat else ""))


def experiment_report(setup, primary: tuple[str, str], summary: list[dict], budgets: dict, agree: list[dict],
                      noise: list[tuple[str, dict]], wall_s: float, runs: int) -> str:
    """report.md of the 24 h experiment.  setup: the scenario of the primary
    variant (its values make the set-up text); summary, budgets, agree: the
    experiment's tables; noise: (case, 1-sigma at the end) of the Eq. 9 model."""
    lines = ["# Non-orthogonal single-axis rotating SINS: the paper's experiment, reproduced", ""]
    lines += [verdict(summary, setup.duration_s), ""]
    lines += _setup_paragraph(setup, wall_s, runs)
    lines += _table2_section(summary, primary, setup)
    lines += _self_alignment_section(summary)
    lines += _readings_section(summary)
    lines += _budget_section(budgets, setup)
    lines += _error_model_section(agree, noise)
    lines += ["## Files", "",
              "- `table2.json` — the table above (one object per scheme, with the paper's values, every variant "
              "and the self-aligned start-up)",
              "- `budget.json`, `error_model.json` — the budget and the model comparison",
              "- `series/*.csv` — error time series of every variant (every 10 s; ENU; m, m/s, arcmin; the sidecar "
              "`*.json` beside each says what the columns are, docs/outputs.md)",
              "- `fig2_*.png`, `physical_*.png`, `budget.png`, `error_model.png` — the plots", ""]
    return "\n".join(lines)
