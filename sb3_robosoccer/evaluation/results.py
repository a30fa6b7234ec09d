"""Results as CSV for spreadsheets and pandas: summaries, paired comparisons, atomic writes.

Every CSV has one header row, snake_case column names, no index column, plain decimal
numbers and UTF-8, and is written atomically (a temporary file, then a rename), so an
interrupted run never leaves a truncated file. The commands write their folders through
:class:`sb3_robosoccer.common.outputs.OutputFolder` (a lock, staged files, a manifest).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.common.outputs import ResultsExistError

__all__ = [
    "HIGHER_IS_BETTER",
    "METRICS",
    "ResultsExistError",
    "episodes_for_csv",
    "paired_differences",
    "summarize",
    "timing_table",
    "t_quantile",
    "write_csv",
]

#: Per-problem metrics that summaries and comparisons cover.
METRICS: tuple[str, ...] = (
    "collisions",
    "targets_reached",
    "score",
    "success",
    "steps",
    "path_length",
    "min_clearance",
)
#: Which way is better, per metric (path length: shorter paths to the same targets).
HIGHER_IS_BETTER = {
    "collisions": False,
    "targets_reached": True,
    "score": True,
    "success": True,
    "steps": False,
    "path_length": False,
    "min_clearance": True,
}

_T975 = [12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281]


def t_quantile(df: int) -> float:
    """The 0.975 quantile of Student's t with ``df`` degrees of freedom (for 95% intervals).

    Exact to four decimals for ``df <= 10`` (a table), a Cornish-Fisher expansion beyond
    (error below 1e-3).
    """
    if df < 1:
        return math.nan
    if df <= len(_T975):
        return _T975[df - 1]
    z = 1.959964
    return (
        z
        + (z**3 + z) / (4 * df)
        + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)
        + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * df**3)
    )


_STATS = ("n", "mean", "std", "ci95_low", "ci95_high")


def _stats(values: pd.Series) -> dict[str, float]:
    x = values.astype(float).dropna().to_numpy()
    n = len(x)
    mean = float(x.mean()) if n else math.nan
    std = (0.0 if (x == x[0]).all() else float(x.std(ddof=1))) if n > 1 else math.nan  # no 1e-19 noise
    half = t_quantile(n - 1) * std / math.sqrt(n) if n > 1 else math.nan
    return {"n": n, "mean": mean, "std": std, "ci95_low": mean - half, "ci95_high": mean + half}


def describe(values: pd.Series) -> dict[str, float]:
    """``n``, ``mean``, ``std`` and the 95% t-interval ``ci95_low``, ``ci95_high`` of values."""
    return _stats(values)


def metric_intervals(
    episodes: pd.DataFrame, metrics: Iterable[str] = ("score", "collisions", "targets_reached")
) -> dict[str, float]:
    """One table row's means and 95% intervals: ``{m: mean, m_ci95_low, m_ci95_high}``
    for every metric ``m`` (the headroom and scaling tables)."""
    row: dict[str, float] = {}
    for metric in metrics:
        s = _stats(episodes[metric])
        row |= {metric: s["mean"], f"{metric}_ci95_low": s["ci95_low"], f"{metric}_ci95_high": s["ci95_high"]}
    return row


def paired_interval(episodes: pd.DataFrame, policy: str, reference: str) -> dict[str, float]:
    """The paired score difference of ``policy`` against ``reference`` on the same problems:
    ``{score_minus_<reference>: mean, diff_ci95_low, diff_ci95_high}``."""
    s = _stats(paired_differences(episodes, policy, reference)["score"])
    return {
        f"score_minus_{reference}": s["mean"],
        "diff_ci95_low": s["ci95_low"],
        "diff_ci95_high": s["ci95_high"],
    }


def summarize(episodes: pd.DataFrame, metrics: Iterable[str] = METRICS) -> pd.DataFrame:
    """Mean, std and 95% t-interval of every metric, per domain x policy x seed and overall.

    :return: long format, one row per (domain, policy, seed, metric); ``seed`` is an
        integer column (pandas ``Int64``), empty (``<NA>``) in the rows over every seed
        together, so ``summary[summary.seed == 10]`` and ``summary[summary.seed.isna()]``
        select what they say
    """
    rows = []
    metrics = [m for m in metrics if m in episodes]
    for (domain, policy), group in episodes.groupby(["domain", "policy"], sort=False):
        parts = [(int(seed), g) for seed, g in group.groupby("seed", sort=True)] + [(pd.NA, group)]
        for seed, part in parts:
            for metric in metrics:
                rows.append(
                    {
                        "domain": domain,
                        "policy": policy,
                        "seed": seed,
                        "metric": metric,
                        **_stats(part[metric]),
                    }
                )
    frame = pd.DataFrame(rows, columns=["domain", "policy", "seed", "metric", *_STATS])
    frame["seed"] = frame["seed"].astype("Int64")
    return frame


def episodes_for_csv(episodes: pd.DataFrame) -> pd.DataFrame:
    """The episodes as ``episodes.csv`` holds them: without the batch-wide ``decision_ms``
    (one value for every row, which :func:`timing_table` reports once)."""
    return episodes.drop(columns=["decision_ms"], errors="ignore")


def timing_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per policy: how long its calls took (``timing.csv``).

    ``decision_ms_per_agent_step`` is the policy's wall time over all its batched calls
    divided by the agent-steps in play: one measurement per evaluation, not per problem.
    """
    columns = ["domain", "policy", "problems", "policy_calls", "agent_steps", "policy_s"]
    rows = episodes.attrs.get("timing", [])
    table = pd.DataFrame(rows, columns=[*columns, "decision_ms"])
    return table.rename(columns={"decision_ms": "decision_ms_per_agent_step"})


def paired_differences(episodes: pd.DataFrame, policy: str, reference: str) -> pd.DataFrame:
    """Per problem, ``policy`` minus ``reference`` for every metric (identical problems).

    :raises ValueError: the two policies were not run on the same problems
    """
    keys = ["domain", "seed", "problem"]
    a = episodes[episodes.policy == policy].set_index(keys).sort_index()
    b = episodes[episodes.policy == reference].set_index(keys).sort_index()
    if not a.index.equals(b.index):
        raise ValueError(f"{policy!r} and {reference!r} were not run on the same problems")
    metrics = [m for m in METRICS if m in a]
    diff = a[metrics].astype(float) - b[metrics].astype(float)
    diff.insert(0, "reference", reference)
    diff.insert(0, "policy", policy)
    return diff.reset_index()


def write_csv(frame: pd.DataFrame, path: str | Path) -> Path:
    """Write a DataFrame as a spreadsheet-friendly CSV, atomically."""
    path = Path(path)
    out = frame.copy()
    for column in out.columns:  # booleans as 0/1: sums and means work in any sheet
        if out[column].dtype == bool:
            out[column] = out[column].astype(np.int8)
        elif isinstance(out[column].dtype, pd.BooleanDtype):
            out[column] = out[column].astype("Int8")
    with atomic_path(path) as tmp:
        # %.6f: plain decimals (never 1e-05), six of them: micrometres, microseconds
        out.to_csv(tmp, index=False, encoding="utf-8", float_format="%.6f", lineterminator="\n")
    return path
