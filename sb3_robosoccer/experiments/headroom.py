"""The headroom table: how much better than the straight line a planner can do, per domain.

Every policy of :data:`HEADROOM_POLICIES` (the straight-line baseline, ORCA, RRT* to its
first solution, the true-model MPC reference, the embedded trained model) is evaluated
on the same test problems (seeds 10-12 x 100 by default) of every built-in domain. The
table gives, per domain and policy, the means of score, collisions and targets reached
with 95% t-intervals over the problems, the paired difference of score against the
baseline with its interval, and the decision time per agent-step in play.

A domain **separates planners** when the MPC's mean score beats the baseline's by at
least :data:`SEPARATION_POINTS` points and by at least :data:`SEPARATION_SHARE` of
``|baseline|`` (:func:`separates`). The MPC knows the opponents' rules (it rolls the
world's own transition forward), so its gain measures the room a domain leaves to
planning, not what a fair competitor achieves.

The cells (domain x policy) are independent: :func:`run_headroom` runs them through
:func:`sb3_robosoccer.experiments.tasks.run_tasks`, by default in a pool of worker processes, each
pinned to its own core, so the decision times stay those of one core.
``robosoccer bench --sections headroom --out results/headroom`` runs it and writes
``bench_headroom.csv`` (the table), ``headroom_episodes.csv`` (one row per problem and
policy), ``headroom.png`` and ``headroom.md`` (the README's table).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "HEADROOM_POLICIES",
    "SEPARATION_POINTS",
    "SEPARATION_SHARE",
    "headroom_markdown",
    "headroom_table",
    "plot_headroom",
    "run_headroom",
    "separates",
]

#: The policies of the table, in its order (``--policy`` values of ``robosoccer eval``).
HEADROOM_POLICIES: tuple[str, ...] = ("baseline", "orca", "rrtstar", "mpc", "model")
#: A domain separates planners when the MPC beats the baseline by this many points ...
SEPARATION_POINTS = 10.0
#: ... and by this share of the baseline's absolute mean score.
SEPARATION_SHARE = 0.2


def separates(mpc_score: float, baseline_score: float) -> bool:
    """Whether the MPC's mean score beats the baseline's by the separation margins."""
    gain = mpc_score - baseline_score
    return gain >= SEPARATION_POINTS and gain >= SEPARATION_SHARE * abs(baseline_score)


def _cell(domain: str, kind: str, seeds: Sequence[int], problems: int) -> pd.DataFrame:
    """One policy on the test problems of one domain: the eval episodes, with wall time."""
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import evaluate

    policy, config, model = make_policy(kind, None, domain)
    start = time.perf_counter()
    episodes = evaluate(policy, config, seeds=seeds, problems=problems)
    episodes["policy"] = kind
    episodes["wall_s"] = time.perf_counter() - start
    for key, value in model.items():
        episodes[key] = value
    return episodes


def run_headroom(
    domains: Sequence[str],
    policies: Sequence[str] = HEADROOM_POLICIES,
    seeds: Sequence[int] = (10, 11, 12),
    problems: int = 100,
    jobs: int | None = None,
    progress: Callable[[str], None] | None = None,
    backend: str = "process",
) -> pd.DataFrame:
    """Every policy on the same problems of every domain; the episodes of all cells.

    :param jobs: worker processes, each pinned to one core (default: every core)
    :param backend: how the cells run (:func:`sb3_robosoccer.experiments.tasks.run_tasks`): pinned
        local processes (the default: one core each, so decision times are comparable),
        ``"serial"`` or ``"ray"``
    :raises RuntimeError: a cell failed
    """
    from sb3_robosoccer.experiments.tasks import run_tasks

    cells = [(d, p) for d in domains for p in policies]

    def report(result: Any) -> None:
        if result.ok and progress is not None:
            domain, policy = cells[result.index]
            progress(f"headroom: {domain} {policy}: {result.value.wall_s.iloc[0]:.0f} s")

    args = [(*cell, list(seeds), problems) for cell in cells]
    results = run_tasks(_cell, args, backend, jobs=jobs, on_result=report)  # type: ignore[arg-type]
    for result in results:
        if not result.ok:
            domain, policy = cells[result.index]
            raise RuntimeError(f"headroom: {domain} {policy}: {result.error}")
    return pd.concat([r.value for r in results], ignore_index=True)


def headroom_table(episodes: pd.DataFrame, reference: str = "baseline") -> pd.DataFrame:
    """Per domain and policy: means and 95% intervals, the paired score difference against
    ``reference``, decision time, and for the MPC whether the domain separates planners."""
    from sb3_robosoccer.evaluation.results import metric_intervals, paired_interval

    rows = []
    for (domain, policy), group in episodes.groupby(["domain", "policy"], sort=False):
        row: dict[str, Any] = {"domain": domain, "policy": policy, "problems": len(group)}
        row |= metric_intervals(group)
        row |= paired_interval(episodes[episodes.domain == domain], policy, reference)
        row["decision_ms"] = float(group.decision_ms.iloc[0])
        row["wall_s"] = float(group.wall_s.iloc[0])
        rows.append(row)
    table = pd.DataFrame(rows)
    base = table[table.policy == reference].set_index("domain").score
    table["separates"] = [
        separates(r.score, base[r.domain]) if r.policy == "mpc" else np.nan for r in table.itertuples()
    ]
    return table


def headroom_markdown(table: pd.DataFrame) -> str:
    """The table as Markdown, one row per domain and policy (the README's table)."""
    lines = [
        "| domain | policy | score | collisions | targets | score − straight line "
        "| decision ms / agent-step |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]

    def ci(r: Any, metric: str, low: str, high: str) -> str:
        mean = getattr(r, metric)
        half = (getattr(r, high) - getattr(r, low)) / 2
        return f"{mean:.1f} ± {half:.1f}" if half == half else f"{mean:.1f}"

    for r in table.itertuples():
        name = r.policy
        if r.policy == "mpc":
            name += " (separates)" if bool(r.separates) else " (does not separate)"
        diff = (
            "" if r.policy == "baseline" else ci(r, "score_minus_baseline", "diff_ci95_low", "diff_ci95_high")
        )
        lines.append(
            f"| {r.domain} | {name} | {ci(r, 'score', 'score_ci95_low', 'score_ci95_high')} "
            f"| {ci(r, 'collisions', 'collisions_ci95_low', 'collisions_ci95_high')} "
            f"| {ci(r, 'targets_reached', 'targets_reached_ci95_low', 'targets_reached_ci95_high')} "
            f"| {diff} | {r.decision_ms:.4f} |"
        )
    return "\n".join(lines) + "\n"


def plot_headroom(table: pd.DataFrame, path: str | Path) -> Path:
    """Grouped bars: score per domain and policy, with 95% intervals (atomic write)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from sb3_robosoccer.common.fileio import atomic_path

    domains = list(dict.fromkeys(table.domain))
    policies = list(dict.fromkeys(table.policy))
    fig = Figure(figsize=(9, 4), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    width = 0.8 / len(policies)
    for k, policy in enumerate(policies):
        part = table[table.policy == policy].set_index("domain").reindex(domains)
        x = np.arange(len(domains)) + (k - (len(policies) - 1) / 2) * width
        err = np.vstack([part.score - part.score_ci95_low, part.score_ci95_high - part.score])
        ax.bar(x, part.score, width, yerr=err, capsize=2, label=policy, color=f"C{k}")
    ax.axhline(0, color="black", linewidth=0.6)
    ax.set_xticks(np.arange(len(domains)), domains)
    ax.set_ylabel("score per problem (10 x targets - collisions)")
    ax.set_title("Headroom: mean score on the test problems, 95% intervals")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, ncols=len(policies))
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path
