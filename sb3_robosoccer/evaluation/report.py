"""What ``robosoccer eval`` and ``compare-baseline`` produce: the tables, their files, their rows.

:func:`evaluation_report` runs one policy and :func:`comparison_report` a policy beside
the baseline, on the same problems; each returns a :class:`Report`, whose tables are
written with :meth:`Report.write` and shown (by the CLI, or a notebook) from
:meth:`Report.rows`. The CLI only parses its flags and prints.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_robosoccer.evaluation.results import (
    HIGHER_IS_BETTER,
    episodes_for_csv,
    paired_differences,
    summarize,
    timing_table,
    write_csv,
)
from sb3_robosoccer.evaluation.runner import run_policies

__all__ = [
    "EVAL_FILES",
    "report_files",
    "Report",
    "comparison_report",
    "evaluation_report",
    "fmt",
    "timing_lines",
    "tracker_line",
]

#: Every file an evaluation writes (eval, compare-baseline): one set replaces another whole.
EVAL_FILES = ["episodes.csv", "paired.csv", "summary.csv", "timing.csv", "trajectories.csv"]

Progress = Callable[[int, int], None]


def report_files(trajectories: bool = False, paired: bool = False) -> list[str]:
    """The files of an evaluation (``paired``: beside a reference, as compare-baseline)."""
    if paired:
        return ["episodes.csv", "paired.csv", "summary.csv", "timing.csv"]
    return ["episodes.csv", "summary.csv", "timing.csv"] + (["trajectories.csv"] if trajectories else [])


def fmt(value: float) -> str:
    """A number as shown in the tables: three significant digits, NaN as empty."""
    return "" if value != value else f"{value:.3g}"


@dataclass
class Report:
    """The tables of one evaluation run.

    :param policy: the evaluated policy's name
    :param episodes: one row per episode (and policy)
    :param summary: the metrics' statistics per policy, per seed and overall (``seed`` NaN)
    :param timing: the decision time per policy
    :param trajectories: every position at every step, when asked for
    :param paired: with a reference: the per-problem differences, policy minus reference
    :param differences: with a reference: the summary of ``paired``
    :param reference: the policy it is compared with (``baseline``), or ``None``
    """

    policy: str
    episodes: pd.DataFrame
    summary: pd.DataFrame
    timing: pd.DataFrame
    trajectories: pd.DataFrame | None = None
    paired: pd.DataFrame | None = None
    differences: pd.DataFrame | None = None
    reference: str | None = None

    @property
    def files(self) -> list[str]:
        """The names of the files :meth:`write` writes (:func:`report_files`)."""
        return report_files(self.trajectories is not None, self.reference is not None)

    def tables(self) -> dict[str, pd.DataFrame]:
        """Each file's table, in :attr:`files` order."""
        summary = self.summary
        if self.differences is not None:
            summary = pd.concat([self.summary, self.differences], ignore_index=True)
        tables = {"episodes.csv": episodes_for_csv(self.episodes), "paired.csv": self.paired}
        tables |= {"summary.csv": summary, "timing.csv": self.timing, "trajectories.csv": self.trajectories}
        return {name: tables[name] for name in self.files}

    def write(self, path: Callable[[str], str | Path]) -> list[Path]:
        """Write every file where ``path(name)`` says (a folder's staging area, or a folder)."""
        return [write_csv(table, path(name)) for name, table in self.tables().items()]

    def columns(self) -> list[str]:
        """The headers of :meth:`rows`."""
        if self.reference is None:
            return ["metric", "mean", "std", "95% CI"]
        return ["metric", self.policy, self.reference, "difference (95% CI)", "better"]

    def rows(self) -> list[list[str]]:
        """The overall results as text rows: per metric the statistics or, with a reference,
        both means, the paired difference and which is better (where the interval excludes 0)."""
        if self.reference is None:
            overall = self.summary[self.summary.seed.isna()]
            return [
                [r.metric, fmt(r.mean), fmt(r.std), f"{fmt(r.ci95_low)} .. {fmt(r.ci95_high)}"]
                for r in overall.itertuples()
            ]
        assert self.differences is not None
        means = self.summary[self.summary.seed.isna()].set_index(["policy", "metric"])["mean"]
        rows = []
        for r in self.differences[self.differences.seed.isna()].itertuples():
            if r.ci95_low > 0 or r.ci95_high < 0:
                better = self.policy if (r.mean > 0) == HIGHER_IS_BETTER[r.metric] else self.reference
            else:
                better = "no clear difference"
            rows.append(
                [
                    r.metric,
                    fmt(means.loc[(self.policy, r.metric)]),
                    fmt(means.loc[(self.reference, r.metric)]),
                    f"{fmt(r.mean)} ({fmt(r.ci95_low)} .. {fmt(r.ci95_high)})",
                    better,
                ]
            )
        return rows


def evaluation_report(
    policy: tuple,
    seeds: Sequence[int],
    problems: int,
    trajectories: bool = False,
    progress: Progress | None = None,
) -> Report:
    """Evaluate one policy (a :func:`~sb3_robosoccer.evaluation.factory.make_policy` triple)
    on ``problems`` problems of each seed."""
    episodes, paths = run_policies([policy], seeds, problems, trajectories=trajectories, progress=progress)
    return Report(policy[0].name, episodes, summarize(episodes), timing_table(episodes), trajectories=paths)


def comparison_report(
    policy: tuple,
    reference: tuple,
    seeds: Sequence[int],
    problems: int,
    progress: Progress | None = None,
) -> Report:
    """Evaluate a policy and a reference (the baseline) on the same problems, paired."""
    episodes, _ = run_policies([policy, reference], seeds, problems, trajectories=False, progress=progress)
    name, ref = policy[0].name, reference[0].name
    paired = paired_differences(episodes, name, ref)
    differences = summarize(paired.assign(policy=f"{name} - {ref}"))
    return Report(
        name,
        episodes,
        summarize(episodes),
        timing_table(episodes),
        paired=paired,
        differences=differences,
        reference=ref,
    )


def timing_lines(timing: pd.DataFrame) -> list[str]:
    """The decision time per policy, one line each."""
    return [
        f"decision time, {r.policy}: {r.decision_ms_per_agent_step:.4g} ms per agent-step "
        f"({r.policy_calls} batched calls over {r.agent_steps} agent-steps)"
        for r in timing.itertuples()
    ]


def tracker_line(policy: Any) -> str | None:
    """A line saying so when a model sees through its tracker (a partially observed domain)."""
    tracker = getattr(policy, "tracker", None)
    if tracker is None:
        return None
    return (
        f"{policy.name} sees through its tracker on this partially observed domain "
        f"(gain {tracker.gain:g}, coast {tracker.coast} steps: sb3_robosoccer.sim.tracking)"
    )
