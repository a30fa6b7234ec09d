"""Two policies of a scaling run, paired per cell: where does one beat the other?

    python scripts/scaling_paired.py results/scaling default_model mlp_relative_simple \\
        --out results/scaling/paired_default_model_vs_mlp_relative_simple.csv

Reads ``scaling_episodes.csv`` of a ``robosoccer scaling`` run (every policy ran on the
same problems of a cell) and writes, per cell, the mean paired score difference A - B
with its 95% interval, the entities per agent and the slots each policy saw, and
whether the interval lies above or below 0. Prints the counts.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv


def paired_cells(episodes: pd.DataFrame, table: pd.DataFrame, a: str, b: str) -> pd.DataFrame:
    """Per cell of ``episodes`` (``scaling_episodes.csv``), A - B paired, with the cell's
    counts from ``table`` (``scaling.csv``)."""
    table = table.set_index(["domain", "policy"])
    rows = []
    for domain, cell in episodes.groupby("domain", sort=False):
        d = describe(paired_differences(cell, a, b).score)
        rows.append(
            {
                "domain": domain,
                "agents": int(table.loc[(domain, a), "agents"]),
                "opponents": int(table.loc[(domain, a), "opponents"]),
                "entities_per_agent": int(table.loc[(domain, a), "entities_per_agent"]),
                f"slots_{a}": table.loc[(domain, a), "observation_slots"],
                f"slots_{b}": table.loc[(domain, b), "observation_slots"],
                "problems": int(d["n"]),
                "a_minus_b": d["mean"],
                "ci95_low": d["ci95_low"],
                "ci95_high": d["ci95_high"],
                "a_better": bool(d["ci95_low"] > 0),
                "b_better": bool(d["ci95_high"] < 0),
            }
        )
    return pd.DataFrame(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="the folder of a robosoccer scaling run")
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    out = paired_cells(
        pd.read_csv(args.run / "scaling_episodes.csv"), pd.read_csv(args.run / "scaling.csv"), args.a, args.b
    )
    print(out.round(2).to_string(index=False))
    a_wins, b_wins = int(out.a_better.sum()), int(out.b_better.sum())
    print(f"{args.a} better in {a_wins} of {len(out)} cells, {args.b} in {b_wins}")
    if args.out is not None:
        write_csv(out, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
