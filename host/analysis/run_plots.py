"""Error plots of any run folder (`rins plot`): position, velocity, tilt and
heading errors against time, several runs overlaid (host/io/runs.load_run
reads SIL, replay and HIL folders).  Units chosen for the figures' size:
position in m, or n mile beyond 2 n mile; time in s, min or h."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np

from ..sim.units import NMI

FORMATS = (".png", ".svg", ".pdf")
FALLBACK = {"heading_error_arcmin": "phi_u_arcmin"}  # drawn dashed where a table lacks the first


def _time_axis(runs) -> tuple[float, str]:
    longest = max((float(np.max(r.errors["time_s"])) for r in runs if r.errors.rows), default=0.0)
    if longest > 2 * 3600:
        return 3600.0, "h"
    if longest > 600:
        return 60.0, "min"
    return 1.0, "s"


def _position_unit(runs) -> tuple[float, str]:
    biggest = max((float(np.max(np.abs(np.concatenate([r.errors["dPe_m"], r.errors["dPn_m"]]))))
                   for r in runs if r.errors.rows), default=0.0)
    return (NMI, "n mile") if biggest > 2 * NMI else (1.0, "m")


def plot_runs(runs: Sequence, path: Path, title: str | None = None) -> None:
    """One figure, 4 x 2 panels: east/north position, east/north velocity,
    east/north tilt (phi), heading and height errors; one colour per run."""
    t_scale, t_unit = _time_axis(runs)
    p_scale, p_unit = _position_unit(runs)
    panels = (
        ("dPe_m", p_scale, f"east position error ({p_unit})"),
        ("dPn_m", p_scale, f"north position error ({p_unit})"),
        ("dVe_mps", 1.0, "east velocity error (m/s)"),
        ("dVn_mps", 1.0, "north velocity error (m/s)"),
        ("phi_e_arcmin", 1.0, "tilt error phi_E (arcmin)"),
        ("phi_n_arcmin", 1.0, "tilt error phi_N (arcmin)"),
        ("heading_error_arcmin", 1.0, "heading error (arcmin; dashed: phi_U)"),
        ("dPu_m", 1.0, "height error (m)"),
    )
    fig, axes = plt.subplots(4, 2, figsize=(11, 10.5), sharex=True)
    for ax, (column, scale, label) in zip(axes.flat, panels):
        drawn = 0
        for k, run in enumerate(runs):
            e = run.errors
            # phi_U is the heading error to first order (docs/frames.md): tables without the heading have it
            name = column if column in e else FALLBACK.get(column)
            if name not in e:
                continue
            ax.plot(e["time_s"] / t_scale, e[name] / scale, linewidth=1.0, color=f"C{k % 10}",
                    linestyle="-" if name == column else "--", label=f"{run.name} ({run.kind})")
            drawn += 1
        if not drawn:
            ax.text(0.5, 0.5, "not in these runs", transform=ax.transAxes, ha="center", va="center", color="0.5")
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
    for ax in axes[-1]:
        ax.set_xlabel(f"time ({t_unit})")
    handles, labels = [], []
    for ax in axes.flat:  # every run once, from whichever panel drew it
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="upper center", ncol=min(len(labels), 3), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.965))
    fig.suptitle(title or "Navigation errors (estimate - truth, ENU)", y=0.995)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    fig.savefig(path, dpi=110)
    plt.close(fig)
