"""Figures of results: the paper's learning curves (Figures 2-4) and the adversarial
rounds. Matplotlib, Agg only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sb3_robosoccer.common.fileio import atomic_path

__all__ = ["plot_curves", "plot_rounds"]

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


#: The lines of :func:`plot_rounds`: (policy, opponents) -> label, colour, line style.
_ROUND_LINES = {
    ("planner", "learned"): ("planner vs the round's pursuers", "tab:blue", "-"),
    ("planner", "straight"): ("planner vs straight-line pursuers", "tab:blue", ":"),
    ("planner_before", "learned"): ("previous planner vs the round's pursuers", "tab:purple", "--"),
    ("straight_line", "learned"): ("straight line vs the round's pursuers", "tab:red", "-"),
    ("straight_line", "straight"): ("straight line vs straight-line pursuers", "tab:red", ":"),
}


def plot_rounds(table: pd.DataFrame, path: str | Path, title: str = "adversarial rounds") -> Path:
    """The score of every policy against every opponent per round, with 95% intervals.

    :param table: ``rounds.csv`` (:func:`sb3_robosoccer.experiments.rounds.rounds_table`)
    """
    fig = Figure(figsize=(7.5, 5.0), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for (policy, opponents), (label, color, style) in _ROUND_LINES.items():
        part = table[(table.policy == policy) & (table.opponents == opponents)].sort_values("round")
        if part.empty:
            continue
        rounds = part["round"].to_numpy()
        ax.plot(rounds, part.score, color=color, ls=style, marker="o", ms=4, label=label)
        ax.fill_between(rounds, part.score_ci95_low, part.score_ci95_high, color=color, alpha=0.12)
    ax.set_xlabel("round")
    ax.set_ylabel("score per problem (mean, 95% interval)")
    ax.set_xticks(sorted(table["round"].unique()))
    ax.grid(alpha=0.3)
    fig.legend(fontsize=8, loc="outside lower center", ncols=2)
    n = int(table.n.iloc[0]) if len(table) else 0
    ax.set_title(f"{title} ({n} test problems per point)", fontsize=10)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path
