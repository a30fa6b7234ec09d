"""Print the Markdown tables of docs/performance.md from a ``robosoccer bench`` folder.

    python scripts/bench_tables.py results/bench

Every table is a plain rendering of one CSV of the folder (numbers rounded for reading);
nothing is computed beyond ratios and the rounding.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd


def _n(x: float, digits: int = 0) -> str:
    return f"{x:,.{digits}f}"


def env_table(path: Path) -> str:
    env = pd.read_csv(path)
    lines = [
        "| domain | envs | ms / step | agent-steps/s | with resets: ms / step | with resets: agent-steps/s "
        "| DummyVecEnv env-steps/s | native / dummy |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in env.itertuples():
        lines.append(
            f"| {r.domain} | {_n(r.n_envs)} | {r.native_ms_per_step:.2f} | {_n(r.native_agent_steps_per_s)} "
            f"| {r.native_ms_per_step_with_resets:.2f} | {_n(r.native_agent_steps_per_s_with_resets)} "
            f"| {_n(r.dummy_env_steps_per_s)} | {r.speedup:.0f} |"
        )
    return "\n".join(lines)


def planners_table(path: Path) -> str:
    rows = pd.read_csv(path)
    lines = [
        "| domain | policy | targets reached | collisions | score | success | decision ms / agent-step "
        "| planned | failed plans | ms / plan |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows.to_dict("records"):
        if isinstance(r.get("note"), str):
            lines.append(f"| {r['domain']} | {r['policy']} | {r['note']} |||||||")
            continue
        planned = r.get("planned_share")
        extra = (
            f"{planned:.0%} | {r['failed_share_of_plans']:.1%} | {r['ms_per_plan']:.2f}"
            if planned == planned and planned is not None
            else "- | - | -"
        )
        lines.append(
            f"| {r['domain']} | {r['policy']} | {r['targets_reached']:.2f} / {r['targets_assigned']} "
            f"| {r['collisions']:.1f} | {r['score']:.1f} | {r['success']:.2f} "
            f"| {r['decision_ms']:.4f} | {extra} |"
        )
    return "\n".join(lines)


def scaling_table(path: Path) -> str:
    rows = pd.read_csv(path)
    lines = [
        "| vary | agents | obstacles | entities | ms / step | us / agent-step |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows.itertuples():
        lines.append(
            f"| {r.vary} | {r.n_agents} | {r.n_obstacles} | {r.n_entities} | {r.ms_per_step:.2f} "
            f"| {r.us_per_agent_step:.2f} |"
        )
    return "\n".join(lines)


def plain_table(path: Path) -> str:
    rows = pd.read_csv(path)
    lines = ["| " + " | ".join(rows.columns) + " |", "|" + "---|" * len(rows.columns)]
    for r in rows.itertuples(index=False):
        lines.append("| " + " | ".join(f"{v:.1f}" if isinstance(v, float) else str(v) for v in r) + " |")
    return "\n".join(lines)


def main(folder: str) -> int:
    root = Path(folder)
    for name, render in (
        ("bench_env.csv", env_table),
        ("bench_scaling.csv", scaling_table),
        ("bench_planners.csv", planners_table),
    ):
        if (root / name).is_file():
            print(f"{name}:\n\n{render(root / name)}\n")
    for name in ("bench_protocol.csv", "bench_memory.csv"):
        if (root / name).is_file():
            print(f"{name}:\n\n{plain_table(root / name)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "results/bench"))
