"""Issue 11's quality targets for learned policies, measured as a benchmark.

    python scripts/quality_targets.py --model default --model runs/x/model.zip \\
        --out results/quality/quality.csv [--seeds 10,11,12 --problems 100]

Every model (``default``: the embedded one) and the straight line run on the same
problems of every built-in domain (a model with its own observation layout; the
domain's sensing kept). Rows per model and domain: the score, the paired difference
against the straight line with its 95% interval, and:

- (a) paper domains: whether that interval lies at or above 0;
- (b) beyond-paper domains: the share of the MPC's gain over the straight line the model
  captures, the MPC's means taken from ``results/headroom/bench_headroom.csv`` (the same
  300 test problems; so use the test seeds here only to report, never to choose);
- (c) with two or more models: per domain, each model against the first, paired.

Tune on seeds of your own (``--seeds 0``); the test seeds 10-12 report.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS, PAPER_DOMAINS


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", required=True, help="a model file, or 'default'")
    parser.add_argument("--seeds", default="10,11,12")
    parser.add_argument("--problems", type=int, default=100)
    parser.add_argument("--domains", default=",".join(BUILTIN_DOMAINS))
    parser.add_argument("--headroom", default="results/headroom/bench_headroom.csv")
    parser.add_argument("--out", default="results/quality/quality.csv")
    parser.add_argument(
        "--with-mpc", action="store_true",
        help="run the MPC on these problems for (b) (for tuning seeds: the headroom table has only 10-12)",
    )  # fmt: skip
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    names = [("default_model" if m == "default" else Path(m).parent.name or Path(m).stem) for m in args.model]
    headroom = pd.read_csv(args.headroom) if Path(args.headroom).is_file() else None
    rows, frames = [], []
    for domain in args.domains.split(","):
        episodes = []
        policy, config, _ = make_policy("baseline", None, domain)
        episodes.append(
            evaluate(policy, config, seeds=seeds, problems=args.problems).assign(policy="baseline")
        )
        for name, path in zip(names, args.model, strict=True):
            policy, config, _ = make_policy("model", None if path == "default" else path, domain)
            episodes.append(evaluate(policy, config, seeds=seeds, problems=args.problems).assign(policy=name))
        if args.with_mpc and domain not in PAPER_DOMAINS:
            policy, config, _ = make_policy("mpc", None, domain)
            episodes.append(
                evaluate(policy, config, seeds=seeds, problems=args.problems).assign(policy="mpc")
            )
        episodes = pd.concat(episodes, ignore_index=True)
        frames.append(episodes)
        base = episodes[episodes.policy == "baseline"].score.mean()
        mpc = None
        if args.with_mpc and domain not in PAPER_DOMAINS:
            mpc = float(episodes[episodes.policy == "mpc"].score.mean())
        elif headroom is not None and seeds == [10, 11, 12] and args.problems == 100:
            hit = headroom[(headroom.domain == domain) & (headroom.policy == "mpc")]
            mpc = float(hit.score.iloc[0]) if len(hit) else None
        for name in names:
            d = describe(paired_differences(episodes, name, "baseline").score)
            row = dict(domain=domain, policy=name, seeds=args.seeds, problems=args.problems,
                       score=episodes[episodes.policy == name].score.mean(), baseline=base,
                       minus_baseline=d["mean"], ci95_low=d["ci95_low"],
                       ci95_high=d["ci95_high"])  # fmt: skip
            if domain in PAPER_DOMAINS:
                row["target_a_met"] = bool(d["ci95_low"] >= 0)
            elif mpc is not None:
                row["mpc"] = mpc
                row["mpc_gain_captured"] = d["mean"] / (mpc - base)
                row["target_b_met"] = bool(row["mpc_gain_captured"] >= 0.7)
            if name != names[0]:
                v = describe(paired_differences(episodes, name, names[0]).score)
                row |= {f"minus_{names[0]}": v["mean"], "vs_first_ci95_low": v["ci95_low"],
                        "vs_first_ci95_high": v["ci95_high"]}  # fmt: skip
            rows.append(row)
            print({k: (round(v, 2) if isinstance(v, float) else v) for k, v in row.items()})
    write_csv(pd.DataFrame(rows), args.out)
    out = Path(args.out)  # quality.csv -> quality_episodes.csv, x.csv -> x_episodes.csv
    write_csv(pd.concat(frames, ignore_index=True), out.with_name(f"{out.stem}_episodes.csv"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
