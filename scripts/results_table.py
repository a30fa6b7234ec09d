"""Print a Markdown table of a summary.csv (means over every seed): the README's tables.

python scripts/results_table.py results/paper/summary.csv
"""

from __future__ import annotations

import sys

import pandas as pd

METRICS = {
    "targets_reached": "targets reached",
    "collisions": "collisions",
    "score": "score",
    "success": "success",
}


def main(path: str) -> int:
    summary = pd.read_csv(path, dtype={"seed": str})
    pooled = summary.seed.isna() | (summary.seed == "all")  # "all": files written before the typed seed
    overall = summary[pooled & summary.metric.isin(METRICS)].copy()
    order = {d: i for i, d in enumerate(["simple", "dynamic", "large"])}
    overall["_d"] = overall.domain.map(order).fillna(len(order))
    overall["_p"] = overall.policy.eq("baseline")
    overall = overall.sort_values(["_d", "_p", "policy"], kind="stable")
    print("| domain | policy | " + " | ".join(METRICS.values()) + " |")
    print("|---|---|" + "---:|" * len(METRICS))
    for (domain, policy), group in overall.groupby(["domain", "policy"], sort=False):
        cells = []
        for metric in METRICS:
            row = group[group.metric == metric].iloc[0]
            half = (row.ci95_high - row.ci95_low) / 2
            cells.append(f"{row['mean']:.2f} ± {half:.2f}" if half == half else f"{row['mean']:.2f}")
        print(f"| {domain} | {policy} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
