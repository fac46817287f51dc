"""The summary plot of a sweep: the max horizontal position error of every
point, by rotation scheme x error set (a box per group, the points on it),
and against each angle the design varies (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np

METRIC = "dP_h_max_nmi"
METRIC_LABEL = "max horizontal position error (n mile)"


def plot_summary(rows: list[dict], varied: list[str], path: Path, title: str) -> None:
    ok = [r for r in rows if r["status"] == "ok"]
    groups = sorted({(r["rotation"], r["errors"]) for r in rows})
    panels = 1 + len(varied)
    cols = min(3, panels)
    nrows = -(-panels // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.6 * cols, 3.8 * nrows), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax = axes[0, 0]
    data = [[r[METRIC] for r in ok if (r["rotation"], r["errors"]) == g] for g in groups]
    positions = np.arange(1, len(groups) + 1)
    shown = [i for i, d in enumerate(data) if d]
    if shown:
        ax.boxplot([data[i] for i in shown], positions=positions[shown], widths=0.5, showfliers=False)
    for i, d in enumerate(data):
        jitter = np.linspace(-0.15, 0.15, len(d)) if len(d) > 1 else np.zeros(len(d))
        ax.plot(positions[i] + jitter, d, ".", color=colours[i % len(colours)], alpha=0.6)
    ax.set_xticks(positions)
    ax.set_xticklabels([f"{rot}\n{err}" for rot, err in groups], fontsize=7)
    ax.set_ylabel(METRIC_LABEL, fontsize=8)
    ax.set_title("by rotation scheme / error set", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    for k, name in enumerate(varied, start=1):
        ax = axes[k // cols, k % cols]
        for i, g in enumerate(groups):
            pts = [r for r in ok if (r["rotation"], r["errors"]) == g]
            ax.plot([r[f"{name}_deg"] for r in pts], [r[METRIC] for r in pts], ".", color=colours[i % len(colours)],
                    alpha=0.7, label=f"{g[0]} / {g[1]}")
        ax.set_xlabel(f"{name} (deg)", fontsize=8)
        ax.set_ylabel(METRIC_LABEL, fontsize=8)
        ax.grid(True, alpha=0.3)
        if k == 1 and len(groups) > 1:
            ax.legend(fontsize=6, loc="best")
    for k in range(panels, nrows * cols):
        axes[k // cols, k % cols].axis("off")
    failed = len(rows) - len(ok)
    fig.suptitle(f"{title}: {len(ok)} points" + (f", {failed} failed or invalid (not shown)" if failed else ""),
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
