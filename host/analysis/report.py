"""Files a run leaves behind: CSV time series, PNG plots (matplotlib, Agg),
markdown.  Units at this edge: m/s, n mile, arcmin."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..sim.units import ARCMIN, NMI  # noqa: E402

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


def write_series(path: Path, series: dict[str, np.ndarray]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    columns = [c for c in SERIES_COLUMNS if c in series]
    data = np.column_stack([series[c] for c in columns])
    with open(path, "w", newline="") as handle:
        handle.write("# navigation error = solution - truth; ENU; phi: attitude error (C_est = (I - [phi x]) C_true)\n")
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in data:
            writer.writerow([f"{x:.9g}" for x in row])


def write_series_csv(path: Path, result, every: int = 1) -> None:
    write_series(path, series_from_result(result, every))


def read_series(path: Path) -> dict[str, np.ndarray]:
    with open(path) as handle:
        lines = [line for line in handle if not line.startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}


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
