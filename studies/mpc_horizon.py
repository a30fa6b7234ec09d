"""How much of the MPC reference's gain needs its horizon? MPC variants on tuning seeds.

Evaluates :class:`~sb3_robosoccer.planners.mpc.MPCPolicy` with other rollout lengths,
holds and candidate counts beside the straight line, paired per problem, on problems of
seeds that are not the test seeds (default: seed 0, 50 problems). The variant with
``horizon 1, hold 1`` is the one-step greedy planner: the 18 headings (and the straight
line and the warm start) scored by one step of the true world, plus the route left.

    python studies/mpc_horizon.py --domains agile,crowd,dynamic --out /tmp/mpc_horizon.csv

Not a test. Each row: the variant's mean score minus the straight line's, its 95%
interval, its share of the default MPC's gain on the same problems, and the wall time.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd

from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.planners.mpc import MPCPolicy
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy

#: (horizon, hold, candidates): the default first, then shorter horizons and fewer candidates.
VARIANTS = ((20, 5, 18), (10, 5, 18), (5, 5, 18), (1, 1, 18), (20, 1, 18), (20, 5, 8))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", default="agile,crowd,dynamic")
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--problems", type=int, default=50)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    for domain in args.domains.split(","):
        base = evaluate(TargetToTargetPolicy(), domain, seeds=seeds, problems=args.problems).assign(
            policy="baseline"
        )
        default_gain = None
        for horizon, hold, candidates in VARIANTS:
            start = time.perf_counter()
            mpc = MPCPolicy(domain, candidates=candidates, horizon=horizon, hold=hold)
            name = f"mpc_h{horizon}_hold{hold}_k{candidates}"
            episodes = evaluate(mpc, domain, seeds=seeds, problems=args.problems).assign(policy=name)
            wall = time.perf_counter() - start
            d = describe(paired_differences(pd.concat([base, episodes]), name, "baseline").score)
            default_gain = d["mean"] if default_gain is None else default_gain
            rows.append(
                dict(
                    domain=domain, horizon=horizon, hold=hold, candidates=candidates,
                    minus_baseline=round(d["mean"], 2), ci95_low=round(d["ci95_low"], 2),
                    ci95_high=round(d["ci95_high"], 2), share_of_default=round(d["mean"] / default_gain, 3),
                    wall_s=round(wall, 1),
                )
            )  # fmt: skip
            print(rows[-1], flush=True)
    if args.out is not None:
        write_csv(pd.DataFrame(rows), args.out)


if __name__ == "__main__":
    main()
