"""Figures of results: the paper's learning curves (Figures 2-4). Matplotlib, Agg only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sb3_robosoccer.common.fileio import atomic_path

__all__ = ["plot_curves"]

_LABELS = {"collisions": "collisions per problem", "targets_reached": "targets reached", "score": "score"}


def plot_curves(curves: pd.DataFrame, domain: str, path: str | Path) -> Path:
    """Collisions, targets reached and score against training step, on one domain.

    The trained policy is the mean over its runs (training seeds) with a band from the
    lowest to the highest run when there are several; the baseline is a dashed line.

    :param curves: the long table of :func:`sb3_robosoccer.experiments.protocol.checkpoint_curves`
    """
    data = curves[curves.domain == domain]
    if data.empty:
        raise ValueError(f"no curves for domain {domain!r}")
    fig = Figure(figsize=(12, 3.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    runs = data[data.policy == "trained"].run.nunique()
    for ax, metric in zip(axes, _LABELS, strict=True):
        part = data[data.metric == metric]
        trained = part[part.policy == "trained"].groupby("training_step")["mean"]
        steps = np.array(sorted(trained.groups))
        mean = trained.mean().reindex(steps).to_numpy()
        ax.plot(
            steps,
            mean,
            color="tab:blue",
            marker="o",
            ms=3,
            label=f"trained (mean of {runs} run{'s' * (runs > 1)})",
        )
        if runs > 1:
            low, high = trained.min().reindex(steps), trained.max().reindex(steps)
            ax.fill_between(steps, low, high, color="tab:blue", alpha=0.2, label="range over runs")
        base = part[part.policy == "baseline"].groupby("training_step")["mean"].mean()
        if not base.empty:
            ax.axhline(float(base.iloc[0]), color="tab:red", ls="--", label="baseline (target-to-target)")
        ax.set_xlabel("training step")
        ax.set_title(_LABELS[metric])
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    n = int(data.n.iloc[0])
    fig.suptitle(f"{domain} domain: mean over {n} test problems per point")
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path
