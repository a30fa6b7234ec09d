"""The quality targets of learned policies, measured on every domain (``robosoccer quality``).

Every model (``default``: the embedded one) and the straight line run on the same
problems of every domain (a model with its own observation layout; the domain's sensing
kept). Rows per model and domain: the score, the paired difference against the straight
line with its 95% interval, and:

- (a) paper domains: whether that interval lies at or above 0 (``target_a_met``);
- (b) the share of the MPC's gain over the straight line the model captures
  (``mpc_gain_captured``, every domain the MPC's mean is known for; ``target_b_met`` at
  70 % in the beyond-paper domains), the MPC's means taken from
  the headroom table (``results/headroom/bench_headroom.csv``: the same 300 test
  problems, so use the test seeds here only to report, never to choose) or, with
  ``with_mpc``, from running the MPC on these problems;
- (c) with two or more models: per domain, each model against the first, paired.

Tune on seeds of your own (``seeds=[0]``); the test seeds 10-12 report.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.domains import PAPER_DOMAINS

__all__ = ["TEST_PROBLEMS", "TEST_SEEDS", "model_label", "quality_targets", "write_quality"]

#: The problems the headroom table's MPC means are for.
TEST_SEEDS = (10, 11, 12)
TEST_PROBLEMS = 100
#: The share of the MPC's gain that target (b) asks for.
TARGET_B_SHARE = 0.7


def model_label(model: str) -> str:
    """How the rows name a model: ``default_model`` for the embedded one, the folder of a
    run's ``model.zip`` (``runs/x/model.zip`` -> ``x``), else the file's stem
    (``tests/data/heading_dagger.zip`` -> ``heading_dagger``)."""
    if model == "default":
        return "default_model"
    path = Path(model)
    return path.parent.name if path.name == "model.zip" and path.parent.name else path.stem


def _episodes(kind: str, model: str | None, domain: str, seeds: list[int], problems: int, label: str):
    policy, config, _ = make_policy(kind, model, domain)
    return evaluate(policy, config, seeds=seeds, problems=problems).assign(policy=label)


def quality_targets(
    models: Sequence[str],
    domains: Sequence[str],
    seeds: Sequence[int] = TEST_SEEDS,
    problems: int = TEST_PROBLEMS,
    headroom: pd.DataFrame | None = None,
    with_mpc: bool = False,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The quality rows of every model on every domain, and every episode behind them.

    :param models: model files, or ``"default"`` for the embedded model; the first is
        what the others are compared with (c)
    :param domains: built-in domain names or domain YAML paths
    :param headroom: the headroom table (``bench_headroom.csv``), whose MPC means (b)
        uses when the problems are its own (seeds 10-12, 100 each)
    :param with_mpc: run the MPC on these problems for (b) instead (every domain)
    :param on_row: called with every row as soon as it is computed
    :return: (rows: one per model and domain; episodes: one per policy, domain, seed
        and problem)
    :raises ValueError: no models, or two models with the same label
    """
    if not models:
        raise ValueError("give at least one model")
    seeds = [int(s) for s in seeds]
    names = [model_label(m) for m in models]
    if len(set(names)) != len(names):
        raise ValueError(
            f"two models have the same label ({', '.join(names)}): rows are named by run folder or file name"
        )
    seeds_text = ",".join(str(s) for s in seeds)
    rows: list[dict[str, Any]] = []
    frames = []
    for domain in domains:
        runs = [_episodes("baseline", None, domain, seeds, problems, "baseline")]
        for name, path in zip(names, models, strict=True):
            model = None if path == "default" else path
            runs.append(_episodes("model", model, domain, seeds, problems, name))
        beyond = domain not in PAPER_DOMAINS
        if with_mpc:
            runs.append(_episodes("mpc", None, domain, seeds, problems, "mpc"))
        episodes = pd.concat(runs, ignore_index=True)
        frames.append(episodes)
        base = episodes[episodes.policy == "baseline"].score.mean()
        mpc = None
        if with_mpc:
            mpc = float(episodes[episodes.policy == "mpc"].score.mean())
        elif headroom is not None and seeds == list(TEST_SEEDS) and problems == TEST_PROBLEMS:
            hit = headroom[(headroom.domain == domain) & (headroom.policy == "mpc")]
            mpc = float(hit.score.iloc[0]) if len(hit) else None
        for name in names:
            d = describe(paired_differences(episodes, name, "baseline").score)
            row = dict(domain=domain, policy=name, seeds=seeds_text, problems=problems,
                       score=episodes[episodes.policy == name].score.mean(), baseline=base,
                       minus_baseline=d["mean"], ci95_low=d["ci95_low"],
                       ci95_high=d["ci95_high"])  # fmt: skip
            if domain in PAPER_DOMAINS:
                row["target_a_met"] = bool(d["ci95_low"] >= 0)
            if mpc is not None:
                row["mpc"] = mpc
                row["mpc_gain_captured"] = d["mean"] / (mpc - base)
            if mpc is not None and beyond:
                row["target_b_met"] = bool(row["mpc_gain_captured"] >= TARGET_B_SHARE)
            if name != names[0]:
                v = describe(paired_differences(episodes, name, names[0]).score)
                row |= {f"minus_{names[0]}": v["mean"], "vs_first_ci95_low": v["ci95_low"],
                        "vs_first_ci95_high": v["ci95_high"]}  # fmt: skip
            rows.append(row)
            if on_row is not None:
                on_row(row)
    return pd.DataFrame(rows), pd.concat(frames, ignore_index=True)


def write_quality(rows: pd.DataFrame, episodes: pd.DataFrame, out: str | Path) -> tuple[Path, Path]:
    """Write the rows to ``out`` and the episodes beside it (``quality.csv`` ->
    ``quality_episodes.csv``); return both paths."""
    out = Path(out)
    episodes_path = out.with_name(f"{out.stem}_episodes.csv")
    write_csv(rows, out)
    write_csv(episodes, episodes_path)
    return out, episodes_path
