"""The numbers of results/team/: team-trained against single-agent-trained policies, and
the learned planner against learned pursuers.

    python scripts/team_results.py compare --runs results/team/runs --out results/team/compare
    python scripts/team_results.py pursuit --pursuers results/team/runs/pursuers/model.zip \
        --out results/team/pursuit

``compare``: for every training domain with runs ``DOMAIN_team`` and ``DOMAIN_single`` in
``--runs``, both final models and the baseline on the test problems (seeds 10, 11, 12 x
100) of every built-in domain; per problem, team minus single (paired); ``episodes.csv``,
``paired_summary.csv`` and ``table.md``.

``pursuit``: the agile domain with external opponents (``obstacle_control: external``);
the embedded default model (the learned planner) and the straight line, each against
straight-line pursuers (:func:`~sb3_robosoccer.sim.baselines.pursuit_actions`) and against
the learned pursuers; per problem, planner minus straight line under each opponent, and
learned minus straight-line pursuers under each policy.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robosoccer.agents.opponents import state_policy
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import HIGHER_IS_BETTER, paired_differences, summarize, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS, load_domain

SEEDS, PROBLEMS = (10, 11, 12), 100
METRICS = ("score", "targets_reached", "collisions")


def _run(kind: str, path: str | None, domain, name: str, opponents=None) -> pd.DataFrame:
    policy, config, _ = make_policy(kind, path, domain)
    policy.name = name
    return evaluate(policy, config, SEEDS, PROBLEMS, opponents=opponents)


def _paired_rows(episodes: pd.DataFrame, a: str, b: str, **labels: str) -> list[dict]:
    paired = summarize(paired_differences(episodes, a, b).assign(policy=f"{a} - {b}"), METRICS)
    rows = []
    for row in paired[paired.seed.isna()].itertuples():  # the rows over every seed
        excludes_zero = row.ci95_low > 0 or row.ci95_high < 0
        better = (a if (row.mean > 0) == HIGHER_IS_BETTER[row.metric] else b) if excludes_zero else "neither"
        rows.append(
            {
                **labels,
                "domain": row.domain,
                "comparison": f"{a} - {b}",
                "metric": row.metric,
                "n": row.n,
                "mean": row.mean,
                "ci95_low": row.ci95_low,
                "ci95_high": row.ci95_high,
                "better": better,
            }
        )
    return rows


def _means(episodes: pd.DataFrame) -> pd.DataFrame:
    return episodes.groupby(["domain", "policy"], sort=False)[list(METRICS)].mean().reset_index()


def compare(runs: Path, out: Path) -> None:
    frames, rows = [], []
    trained = sorted(p.name[: -len("_team")] for p in runs.glob("*_team") if (p / "model.zip").is_file())
    for train_domain in trained:
        team, single = (
            runs / f"{train_domain}_team" / "model.zip",
            runs / f"{train_domain}_single" / "model.zip",
        )
        for domain in BUILTIN_DOMAINS:
            episodes = pd.concat(
                [
                    _run("model", str(team), domain, "team"),
                    _run("model", str(single), domain, "single"),
                    _run("baseline", None, domain, "baseline"),
                ],
                ignore_index=True,
            ).assign(trained_on=train_domain)
            frames.append(episodes)
            rows += _paired_rows(episodes, "team", "single", trained_on=train_domain)
            print(f"trained on {train_domain}, evaluated on {domain}: done", flush=True)
    episodes = pd.concat(frames, ignore_index=True)
    paired = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(episodes, out / "episodes.csv")
    write_csv(paired, out / "paired_summary.csv")
    table = compare_table(episodes, paired)
    (out / "table.md").write_text(table, encoding="utf-8")
    print(table, end="")


def compare_table(episodes: pd.DataFrame, paired: pd.DataFrame) -> str:
    """``compare/table.md`` from its ``episodes.csv`` and ``paired_summary.csv``."""
    means = (
        episodes.groupby(["trained_on", "domain", "policy"], sort=False)[list(METRICS)]
        .mean()
        .unstack("policy")
    )
    lines = [
        "| trained on | evaluated on | score: team | single | baseline | team - single (95% CI) | better |",
        "|---|---|---:|---:|---:|---:|---|",
    ]
    for row in paired[paired.metric == "score"].itertuples():
        m = means.loc[(row.trained_on, row.domain)]
        lines.append(
            f"| {row.trained_on} | {row.domain} | {m[('score', 'team')]:.1f} | "
            f"{m[('score', 'single')]:.1f} | "
            f"{m[('score', 'baseline')]:.1f} | {row.mean:+.1f} ({row.ci95_low:+.1f} .. {row.ci95_high:+.1f}) "
            f"| {row.better} |"
        )
    return "\n".join(lines) + "\n"


def pursuit(pursuers: Path, out: Path) -> None:
    domain = load_domain("agile").replace(obstacle_control="external")
    learned = state_policy(pursuers, domain, "opponents")
    frames, rows = [], []
    for opponent, policy in (("straight_pursuers", None), ("learned_pursuers", learned)):
        episodes = pd.concat(
            [
                _run("model", None, domain, "planner", opponents=policy),
                _run("baseline", None, domain, "straight_line", opponents=policy),
            ],
            ignore_index=True,
        ).assign(opponents=opponent)
        frames.append(episodes)
        rows += _paired_rows(episodes, "planner", "straight_line", opponents=opponent)
    episodes = pd.concat(frames, ignore_index=True)
    for name in ("planner", "straight_line"):
        both = episodes[episodes.policy == name].copy()
        both["policy"] = both["opponents"]
        rows += _paired_rows(both, "learned_pursuers", "straight_pursuers", opponents=f"policy {name}")
    paired = pd.DataFrame(rows)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(episodes, out / "episodes.csv")
    write_csv(paired, out / "paired_summary.csv")
    table = pursuit_table(episodes, paired)
    (out / "table.md").write_text(table, encoding="utf-8")
    print(table, end="")


def pursuit_table(episodes: pd.DataFrame, paired: pd.DataFrame) -> str:
    """``pursuit/table.md`` from its ``episodes.csv`` and ``paired_summary.csv``."""
    means = episodes.groupby(["opponents", "policy"], sort=False)[list(METRICS)].mean()
    lines = [
        "| opponents | policy | score | targets reached | collisions |",
        "|---|---|---:|---:|---:|",
    ]
    for (opp, pol), m in means.iterrows():
        lines.append(f"| {opp} | {pol} | {m.score:.1f} | {m.targets_reached:.2f} | {m.collisions:.1f} |")
    lines += ["", "| paired (per problem) | metric | mean (95% CI) | better |", "|---|---|---:|---|"]
    for row in paired.itertuples():
        lines.append(
            f"| {row.comparison}, {row.opponents} | {row.metric} | {row.mean:+.2f} "
            f"({row.ci95_low:+.2f} .. {row.ci95_high:+.2f}) | {row.better} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare")
    c.add_argument("--runs", type=Path, default=Path("results/team/runs"))
    c.add_argument("--out", type=Path, default=Path("results/team/compare"))
    p = sub.add_parser("pursuit")
    p.add_argument("--pursuers", type=Path, required=True)
    p.add_argument("--out", type=Path, default=Path("results/team/pursuit"))
    args = parser.parse_args()
    if args.command == "compare":
        compare(args.runs, args.out)
    else:
        pursuit(args.pursuers, args.out)


if __name__ == "__main__":
    main()
