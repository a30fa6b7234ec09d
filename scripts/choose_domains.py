"""How the beyond-paper domains' numbers were chosen: the straight line against the MPC
reference on the agile domain with its opponent rules added one at a time.

    python scripts/choose_domains.py --out results/headroom/domain_choice.csv

Seed 0 (a tuning seed, not a test seed), 30 problems per variant. Each row: the
variant's changes to ``agile``, the mean scores of the baseline and of the MPC with
their paired difference (95% interval), and whether the variant separates planners
(:func:`sb3_robosoccer.experiments.headroom.separates`).
"""

from __future__ import annotations

import argparse

import pandas as pd

from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.experiments.headroom import separates
from sb3_robosoccer.sim.domains import load_domain

PAPER_OPPONENTS = dict(
    obstacle_motion="chase",
    obstacle_speed=[1.0, 1.0],
    obstacle_delay=0,
    obstacle_turn_rate=None,
    obstacle_noise=0.0,
)
VARIANTS = [
    ("paper's chasers (agile's counts)", PAPER_OPPONENTS),
    ("+ slower: speed [0.6, 0.85]", {**PAPER_OPPONENTS, "obstacle_speed": [0.6, 0.85]}),
    ("+ late: delay 3", {**PAPER_OPPONENTS, "obstacle_speed": [0.6, 0.85], "obstacle_delay": 3}),
    (
        "+ turn rate 30, noise 0.1",
        {
            **PAPER_OPPONENTS,
            "obstacle_speed": [0.6, 0.85],
            "obstacle_delay": 3,
            "obstacle_turn_rate": 30.0,
            "obstacle_noise": 0.1,
        },
    ),  # fmt: skip
    ("agile (+ interceptors and patrols)", {}),
    ("agile at full speed [1, 1]", {"obstacle_speed": [1.0, 1.0]}),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/headroom/domain_choice.csv")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--problems", type=int, default=30)
    args = parser.parse_args()
    rows = []
    for label, change in VARIANTS:
        config = load_domain("agile").replace(**change) if change else load_domain("agile")
        frames = []
        for kind in ("baseline", "mpc"):
            policy, _, _ = make_policy(kind, None, config)
            frames.append(
                evaluate(policy, config, seeds=(args.seed,), problems=args.problems).assign(policy=kind)
            )
        episodes = pd.concat(frames, ignore_index=True)
        base = episodes[episodes.policy == "baseline"].score.mean()
        mpc = episodes[episodes.policy == "mpc"].score.mean()
        d = describe(paired_differences(episodes, "mpc", "baseline").score)
        rows.append(dict(variant=label, seed=args.seed, problems=args.problems, baseline=base, mpc=mpc,
                         gain=d["mean"], gain_ci95_low=d["ci95_low"], gain_ci95_high=d["ci95_high"],
                         separates=separates(mpc, base)))  # fmt: skip
        print(f"{label}: baseline {base:.1f}, mpc {mpc:.1f}, gain {d['mean']:.1f}")
    write_csv(pd.DataFrame(rows), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
