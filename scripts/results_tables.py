"""The Markdown tables of ``results/``, rendered from the CSV files beside them.

    python scripts/results_tables.py            # (re)write every table below
    python scripts/results_tables.py --check    # exit 1 naming every table that is missing or stale

The README and the documentation pages include these files (or, in the README, copy
them verbatim), so every number in their tables comes from a CSV a command wrote. Each
table is a plain rendering of its CSV files: numbers are rounded for reading, and
nothing is computed beyond means, paired intervals already in the file, and ratios.
``tests/test_results_tables.py`` checks that every table exists and matches its CSV.

Some tables are written by the command that writes their CSV (``robosoccer bench
--sections headroom``: ``headroom.md``; ``robosoccer scaling``: ``scaling.md``;
``scripts/team_results.py``: the team tables); they are listed here too, rendered by
the same functions, so that ``--check`` covers them.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT))

import bench_tables  # noqa: E402
import team_results  # noqa: E402

from sb3_robosoccer.experiments.headroom import headroom_markdown  # noqa: E402
from sb3_robosoccer.experiments.scaling import scaling_markdown  # noqa: E402

PAPER_DOMAINS = ("simple", "dynamic", "large")
SUMMARY_METRICS = {
    "targets_reached": "targets reached",
    "collisions": "collisions",
    "score": "score",
    "success": "success",
}


def summary_table(path: Path) -> str:
    """A ``summary.csv`` (``robosoccer reproduce``): means with 95% intervals over every seed."""
    summary = pd.read_csv(path, dtype={"seed": str})
    pooled = summary.seed.isna() | (summary.seed == "all")
    overall = summary[pooled & summary.metric.isin(SUMMARY_METRICS)].copy()
    order = {d: i for i, d in enumerate(PAPER_DOMAINS)}
    overall["_d"] = overall.domain.map(order).fillna(len(order))
    overall["_p"] = overall.policy.eq("baseline")
    overall = overall.sort_values(["_d", "_p", "policy"], kind="stable")
    lines = ["| domain | policy | " + " | ".join(SUMMARY_METRICS.values()) + " |"]
    lines.append("|---|---|" + "---:|" * len(SUMMARY_METRICS))
    for (domain, policy), group in overall.groupby(["domain", "policy"], sort=False):
        cells = []
        for metric in SUMMARY_METRICS:
            row = group[group.metric == metric].iloc[0]
            half = (row.ci95_high - row.ci95_low) / 2
            cells.append(f"{row['mean']:.2f} ± {half:.2f}" if half == half else f"{row['mean']:.2f}")
        lines.append(f"| {domain} | {policy} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


LEARNING_NAMES = {
    "baseline": "baseline (straight at the target)",
    "untrained": "untrained network",
    "paper": "paper config",
    "default": "default config",
    "ppo": "PPO, same wall time, paper reward",
    "ppo_score": "PPO, same wall time, score reward",
}


def learning_table(quality: Path, times: Path) -> str:
    """``studies/learning_quality.py``: targets / collisions / score per policy and domain."""
    rows = pd.read_csv(quality)
    train = pd.read_csv(times).set_index("policy").wall_time_s
    lines = ["| policy | train s | " + " | ".join(PAPER_DOMAINS) + " |", "|---|---:|" + "---:|" * 3]
    for policy in dict.fromkeys(rows.policy):
        part = rows[rows.policy == policy].set_index("domain")
        cells = [
            f"{part.loc[d].targets_reached:.2f} / {part.loc[d].collisions:.1f} / {part.loc[d].score:.1f}"
            for d in PAPER_DOMAINS
        ]
        seconds = f"{train[policy]:.0f}" if policy in train.index else "-"
        lines.append(f"| {LEARNING_NAMES.get(policy, policy)} | {seconds} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _paired_cell(values: pd.Series) -> str:
    from sb3_robosoccer.evaluation.results import describe

    s = describe(values)
    return f"{s['mean']:+.2f} ({s['ci95_low']:+.2f} .. {s['ci95_high']:+.2f})"


def compare_table(folder: Path) -> str:
    """``robosoccer compare-baseline --out results/compare/D``: the paired differences, per domain."""
    metrics = ("score", "collisions", "targets_reached")
    lines = ["| domain | score | collisions | targets reached |", "|---|---:|---:|---:|"]
    for domain in PAPER_DOMAINS:
        paired = pd.read_csv(folder / domain / "paired.csv")
        lines.append(f"| {domain} | " + " | ".join(_paired_cell(paired[m]) for m in metrics) + " |")
    return "\n".join(lines) + "\n"


def quality_table(path: Path) -> str:
    """``robosoccer quality``: each model minus the baseline on the test problems, with the MPC's share."""
    rows = pd.read_csv(path)
    lines = [
        "| domain | model | score | straight line | minus straight line (95% CI) | share of the MPC's gain |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for r in rows.itertuples():
        share = f"{r.mpc_gain_captured:.0%}" if r.mpc_gain_captured == r.mpc_gain_captured else ""
        lines.append(
            f"| {r.domain} | {r.policy} | {r.score:.1f} | {r.baseline:.1f} "
            f"| {r.minus_baseline:+.1f} ({r.ci95_low:+.1f} .. {r.ci95_high:+.1f}) | {share} |"
        )
    return "\n".join(lines) + "\n"


def signal_table(folder: Path) -> str:
    """``results/learner/signal.sh``: the MPC on the learner's own candidates, minus the straight line."""
    lines = [
        "| domain | horizon | hold | route left at the end | MPC minus straight line (95% CI) "
        "| collisions minus straight line |",
        "|---|---:|---:|---|---:|---:|",
    ]
    for cell in sorted(folder.glob("*_h*_hold*/paired.csv")):
        domain, horizon, hold, route = re.fullmatch(
            r"(\w+?)_h(\d+)_hold(\d+)(_route)?", cell.parent.name
        ).groups()
        paired = pd.read_csv(cell)
        score, collisions = _paired_cell(paired.score), paired.collisions.mean()
        terminal = "yes" if route else "no"
        lines.append(f"| {domain} | {horizon} | {hold} | {terminal} | {score} | {collisions:+.1f} |")
    return "\n".join(lines) + "\n"


def contact_table(folder: Path) -> str:
    """``results/learner/contact.sh``: the restricted MPC at each price of a contact, minus the
    straight line."""
    lines = [
        "| domain | points per step in contact | MPC minus straight line (95% CI) "
        "| collisions minus straight line | steps minus straight line |",
        "|---|---:|---:|---:|---:|",
    ]
    cells = [
        (c, re.fullmatch(r"(\w+?)_c(\d+)", c.parent.name).groups()) for c in folder.glob("*_c*/paired.csv")
    ]
    for cell, (domain, price) in sorted(cells, key=lambda item: (item[1][0], int(item[1][1]))):
        paired = pd.read_csv(cell)
        lines.append(
            f"| {domain} | {price} | {_paired_cell(paired.score)} | {paired.collisions.mean():+.1f} "
            f"| {paired.steps.mean():+.1f} |"
        )
    return "\n".join(lines) + "\n"


def domain_choice_table(path: Path) -> str:
    """``scripts/choose_domains.py``: the MPC's gain over the straight line per opponent rule."""
    rows = pd.read_csv(path)
    lines = ["| variant | straight line | MPC | gain (95% CI) | separates |", "|---|---:|---:|---:|---|"]
    for r in rows.itertuples():
        lines.append(
            f"| {r.variant} | {r.baseline:.1f} | {r.mpc:.1f} | {r.gain:.1f} ({r.gain_ci95_low:.1f} .. "
            f"{r.gain_ci95_high:.1f}) | {'yes' if r.separates else 'no'} |"
        )
    return "\n".join(lines) + "\n"


def partial_observation_table(path: Path) -> str:
    """``studies/partial_observation.py``: the embedded model under each sensing limit and tracker."""
    rows = pd.read_csv(path)
    lines = ["| sensing kept | tracker | score | share of the MPC's gain |", "|---|---|---:|---:|"]
    for r in rows.itertuples():
        lines.append(f"| {r.sensing} | {r.tracking} | {r.score:.1f} | {r.mpc_gain_captured:.0%} |")
    return "\n".join(lines) + "\n"


def csv_table(path: Path, columns: dict[str, tuple[str, str]]) -> str:
    """Columns of a CSV as a table: ``{column: (header, format)}``, a format such as ``",.0f"``."""
    rows = pd.read_csv(path)
    numeric = [rows[c].dtype.kind in "fi" for c in columns]
    lines = ["| " + " | ".join(h for h, _ in columns.values()) + " |"]
    lines.append("|" + "".join("---:|" if n else "---|" for n in numeric))
    for r in rows.to_dict("records"):
        cells = [format(r[c], f) if f else str(r[c]) for c, (_, f) in columns.items()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


B = ROOT / "results" / "bench"
TRAINING = {
    "config": ("config", ""),
    "algorithm": ("algorithm", ""),
    "n_envs": ("worlds", ",d"),
    "env_steps_per_s": ("env-steps / s", ",.0f"),
}
BRANCH_LEARNER = {
    "case": ("estimator", ""),
    "worlds": ("worlds", ",d"),
    "threads": ("threads", "d"),
    "env_steps_per_s": ("env-steps / s (median)", ",.0f"),
    "runs": ("runs", ""),
}
#: the benchmark CSVs of results/bench rendered column by column
BENCH_COLUMNS: dict[str, dict[str, tuple[str, str]]] = {
    "world_step": {
        "what": ("what", ""),
        "n_worlds": ("worlds B", ",d"),
        "median_ms_per_step": ("median ms / step", ".2f"),
        "world_steps_per_s": ("world-steps / s", ",.0f"),
        "agent_steps_per_s": ("agent-steps / s", ",.0f"),
    },
    "eval": {
        "domain": ("domain", ""),
        "policy": ("policy", ""),
        "problems": ("problems", "d"),
        "median_s": ("median s", ".2f"),
        "decision_ms": ("policy ms / agent-step", ".4f"),
    },
    "inference": {
        "model": ("model", ""),
        "method": ("method", ""),
        "batch": ("batch", ",d"),
        "median_us_per_decision": ("us per decision", ".2f"),
    },
    "extractors": {
        "policy": ("policy", ""),
        "observation": ("observation", ""),
        "batch": ("batch", ",d"),
        "us_per_agent_median": ("us per agent, median", ".1f"),
    },
    "threads_load/bench_threads": {
        "domain": ("domain", ""),
        "n_envs": ("worlds", ",d"),
        "load": ("load", ""),
        "threads": ("setting", ""),
        "agent_steps_per_s": ("agent-steps / s", ",.0f"),
        "vs_one_thread": ("x one thread", ".2f"),
    },
    "motions/bench_motions": {
        "variant": ("variant", ""),
        "ms_per_step": ("ms / step", ".2f"),
        "agent_steps_per_s": ("agent-steps / s", ",.0f"),
        "cost_vs_paper": ("cost against the paper's chase", ".2f"),
    },
    "training/bench_training": TRAINING,
    "training_shared/bench_training": TRAINING,
    "training_copies/bench_training": TRAINING,
    "bench_protocol": {"what": ("what", ""), "wall_s": ("wall s", ".1f")},
    "branch_learner": BRANCH_LEARNER,
    "branch_learner_shared": BRANCH_LEARNER,
    "branch_learner_copies": BRANCH_LEARNER,
    "branch_roll": {
        "domain": ("domain", ""),
        "reward": ("reward", ""),
        "candidates": ("K", "d"),
        "horizon": ("h", "d"),
        "delay": ("delay", "d"),
        "kept_steps": ("steps kept", "d"),
        "fresh_us_per_world": ("fresh roll, us / world", ".2f"),
        "kept_us_per_world": ("kept roll, us / world", ".2f"),
        "kept_vs_fresh": ("kept / fresh", ".2f"),
    },
    "learner_updates": {
        "case": ("per-entity layers, worlds, passes", ""),
        "states_per_update": ("states", ",d"),
        "gradient_steps": ("gradient steps", "d"),
        "slots_in_view": ("slots in view", ".2f"),
        "every_slot_s": ("every slot, s / update", ".2f"),
        "in_view_s": ("slots in view, s / update", ".2f"),
        "speedup": ("speed-up", ".2f"),
        "rollout_s": ("rollout, s", ".2f"),
    },
}


def _scaling(folder: Path) -> str:
    table = pd.read_csv(folder / "scaling.csv", keep_default_na=True)
    table["observation_mode"] = table.observation_mode.fillna("")
    table["in_grid"] = table.in_grid.astype(bool)
    episodes = pd.read_csv(folder / "scaling_episodes.csv", usecols=["seed", "problem"])
    seeds = sorted(set(episodes.seed))
    return scaling_markdown(table, seeds, int(table.problems.max()))


def _team(kind: str, folder: Path) -> str:
    episodes = pd.read_csv(folder / "episodes.csv")
    paired = pd.read_csv(folder / "paired_summary.csv")
    render = team_results.compare_table if kind == "compare" else team_results.pursuit_table
    return render(episodes, paired)


def rounds_table(path: Path) -> str:
    """``results/team/rounds.csv`` (``robosoccer train --config rounds``): one row per round."""
    table = pd.read_csv(path).set_index(["round", "policy", "opponents"])

    def score(r: int, policy: str, opponents: str) -> str:
        if (r, policy, opponents) not in table.index:
            return "-"
        row = table.loc[(r, policy, opponents)]
        return f"{row.score:.1f}"

    def interval(r: int, policy: str, opponents: str, column: str, low: str, high: str) -> str:
        if (r, policy, opponents) not in table.index:
            return "-"
        row = table.loc[(r, policy, opponents)]
        return f"{row[column]:+.1f} ({row[low]:+.1f} .. {row[high]:+.1f})"

    lines = [
        "| round | planner vs the round's pursuers | straight line vs them | planner - straight line "
        "(95% CI) | previous planner vs them | planner vs straight-line pursuers | straight line vs "
        "straight-line pursuers | planner's loss to the round's pursuers (95% CI) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in sorted({key[0] for key in table.index}):
        cells = [
            score(r, "planner", "learned"),
            score(r, "straight_line", "learned"),
            interval(r, "planner", "learned", "score_minus_straight_line", "diff_ci95_low", "diff_ci95_high"),
            score(r, "planner_before", "learned"),
            score(r, "planner", "straight"),
            score(r, "straight_line", "straight"),
            interval(r, "planner", "learned", "loss_to_learned", "loss_ci95_low", "loss_ci95_high"),
        ]
        lines.append(f"| {r} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _with_newline(text: str) -> str:
    return text if text.endswith("\n") else text + "\n"


R = ROOT / "results"
#: every generated table: its path, and how it is rendered from the CSV files it was made from
TABLES: dict[Path, Callable[[], str]] = {
    R / "paper" / "summary.md": lambda: summary_table(R / "paper" / "summary.csv"),
    R / "default" / "summary.md": lambda: summary_table(R / "default" / "summary.csv"),
    R / "learning" / "quality.md": lambda: learning_table(
        R / "learning" / "quality.csv", R / "learning" / "train_times.csv"
    ),
    R / "compare" / "paired.md": lambda: compare_table(R / "compare"),
    R / "quality" / "quality.md": lambda: quality_table(R / "quality" / "quality.csv"),
    R / "headroom" / "domain_choice.md": lambda: domain_choice_table(R / "headroom" / "domain_choice.csv"),
    R / "quality" / "partial_observation.md": lambda: partial_observation_table(
        R / "quality" / "partial_observation.csv"
    ),
    R / "headroom" / "headroom.md": lambda: headroom_markdown(
        pd.read_csv(R / "headroom" / "bench_headroom.csv")
    ),
    R / "scaling" / "scaling.md": lambda: _scaling(R / "scaling"),
    R / "learner" / "signal.md": lambda: signal_table(R / "learner" / "signal"),
    R / "learner" / "contact.md": lambda: contact_table(R / "learner" / "contact"),
    R / "learner" / "tuning.md": lambda: quality_table(R / "learner" / "tuning.csv"),
    R / "learner" / "quality.md": lambda: quality_table(R / "learner" / "quality.csv"),
    R / "learner" / "shield.md": lambda: quality_table(R / "learner" / "shield.csv"),
    R / "learner" / "shield_plain.md": lambda: quality_table(R / "learner" / "shield_plain.csv"),
    R / "learner" / "geometry.md": lambda: quality_table(R / "learner" / "geometry.csv"),
    R / "learner" / "route.md": lambda: quality_table(R / "learner" / "route.csv"),
    R / "learner" / "seed2.md": lambda: quality_table(R / "learner" / "seed2.csv"),
    R / "learner" / "lookahead.md": lambda: quality_table(R / "learner" / "lookahead.csv"),
    R / "learner" / "wide.md": lambda: quality_table(R / "learner" / "wide.csv"),
    R / "learner" / "fresh.md": lambda: quality_table(R / "learner" / "fresh.csv"),
    R / "learner" / "lr.md": lambda: quality_table(R / "learner" / "lr.csv"),
    R / "learner" / "context.md": lambda: quality_table(R / "learner" / "context.csv"),
    R / "learner" / "fit.md": lambda: quality_table(R / "learner" / "fit.csv"),
    R / "learner" / "more.md": lambda: quality_table(R / "learner" / "more.csv"),
    R / "learner" / "team.md": lambda: quality_table(R / "learner" / "team.csv"),
    R / "learner" / "rollout.md": lambda: quality_table(R / "learner" / "rollout.csv"),
    R / "learner" / "branches.md": lambda: quality_table(R / "learner" / "branches.csv"),
    R / "learner" / "temperature.md": lambda: quality_table(R / "learner" / "temperature.csv"),
    R / "learner" / "price_lookahead.md": lambda: quality_table(R / "learner" / "price_lookahead.csv"),
    R / "learner" / "crowd_price.md": lambda: quality_table(R / "learner" / "crowd_price.csv"),
    R / "learner" / "dynamic_alone.md": lambda: quality_table(R / "learner" / "dynamic_alone.csv"),
    R / "learner" / "regression.md": lambda: quality_table(R / "learner" / "regression.csv"),
    R / "learner" / "regression_dynamic.md": lambda: quality_table(R / "learner" / "regression_dynamic.csv"),
    R / "learner" / "wide256_crowd.md": lambda: quality_table(R / "learner" / "wide256_crowd.csv"),
    R / "learner" / "look_hold.md": lambda: quality_table(R / "learner" / "look_hold.csv"),
    R / "learner" / "look_hold_dynamic.md": lambda: quality_table(R / "learner" / "look_hold_dynamic.csv"),
    R / "learner" / "crowd_weight.md": lambda: quality_table(R / "learner" / "crowd_weight.csv"),
    R / "team" / "compare" / "table.md": lambda: _team("compare", R / "team" / "compare"),
    R / "team" / "pursuit" / "table.md": lambda: _team("pursuit", R / "team" / "pursuit"),
    R / "team" / "rounds.md": lambda: rounds_table(R / "team" / "rounds.csv"),
    R / "bench" / "bench_env.md": lambda: _with_newline(
        bench_tables.env_table(R / "bench" / "bench_env.csv")
    ),
    R / "bench" / "bench_planners.md": lambda: _with_newline(
        bench_tables.planners_table(R / "bench" / "bench_planners.csv")
    ),
    R / "bench" / "bench_scaling.md": lambda: _with_newline(
        bench_tables.scaling_table(R / "bench" / "bench_scaling.csv")
    ),
}
TABLES.update(
    {
        B / f"{name}.md": (lambda name=name, columns=columns: csv_table(B / f"{name}.csv", columns))
        for name, columns in BENCH_COLUMNS.items()
    }
)


#: files that copy generated tables verbatim, between ``<!-- include: PATH ... -->`` and
#: ``<!-- end include -->`` (the READMEs: GitHub shows no includes)
COPIES = [ROOT / "README.md", R / "team" / "README.md"]
COPY = re.compile(r"(<!-- include: (\S+)[^\n]*-->\n)(.*?)(<!-- end include -->)", flags=re.S)


def with_copies(text: str) -> str:
    """``text`` with every marked copy of a generated table replaced by the table's current rendering."""

    def fresh(match: re.Match[str]) -> str:
        return match.group(1) + TABLES[ROOT / match.group(2)]() + match.group(4)

    return COPY.sub(fresh, text)


def stale() -> list[str]:
    """The tables (and copies of them) that are missing or differ from what their CSV files render to."""
    problems = []
    for path in COPIES:
        text = path.read_text(encoding="utf-8")
        if with_copies(text) != text:
            problems.append(
                f"{path.relative_to(ROOT)}: a copied table differs (run python scripts/results_tables.py)"
            )
    for path, render in TABLES.items():
        name = path.relative_to(ROOT)
        if not path.is_file():
            problems.append(f"{name}: missing")
        elif path.read_text(encoding="utf-8") != render():
            problems.append(f"{name}: differs from its CSV (run python scripts/results_tables.py)")
    return problems


def main(argv: list[str]) -> int:
    if argv[:1] == ["--check"]:
        problems = stale()
        for problem in problems:
            print(f"error: {problem}", file=sys.stderr)
        return 1 if problems else 0
    if argv:
        print("usage: python scripts/results_tables.py [--check]", file=sys.stderr)
        return 2
    for path, render in TABLES.items():
        text = render()
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            path.write_text(text, encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
    for path in COPIES:
        text = path.read_text(encoding="utf-8")
        if with_copies(text) != text:
            path.write_text(with_copies(text), encoding="utf-8")
            print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
