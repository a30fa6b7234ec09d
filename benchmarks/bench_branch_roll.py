"""The cost of h-step branch returns with the shared roll kept from one decision to the next.

``sb3_robosoccer.sim.world.score_branches`` on 1,024 worlds, decision after decision as
a VecEnv takes them (agent 0 plays its first candidate, its teammates the straight
line, the worlds one step on): each decision is scored twice on the same state, with a
fresh roll and with the kept one (``World.branch_roll``), in alternation, so the two
columns share the host's drift. Microseconds per world: the median over ``--decisions``
decisions after a warm-up (numba compilation); both give the same numbers (checked here
on every decision, and bit for bit in ``tests/test_score_branches.py``).

    taskset -c 0 python benchmarks/bench_branch_roll.py --out results/bench/branch_roll.csv
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numba
import numpy as np
import pandas as pd

from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.world import World, score_branches

#: (domain, reward, K candidates, horizon h)
CASES = [
    ("agile", "paper", 8, 4),
    ("agile", "score", 8, 4),
    ("agile", "score", 17, 4),
    ("agile", "score", 8, 2),
    ("crowd", "score", 17, 4),
    ("dynamic", "paper", 8, 4),
]


def time_case(domain: str, reward: str, K: int, horizon: int, worlds: int, decisions: int) -> dict:
    config = load_domain(domain).replace(reward={"mode": reward})
    world = World(config)
    world.reset(100, np.arange(worlds))
    rng = np.random.default_rng(0)
    fresh, kept = [], []
    for decision in range(decisions + 2):
        candidates = rng.uniform(-1, 1, (worlds, K, 2))
        start = time.perf_counter()
        a = score_branches(config, world.state, candidates, horizon, 0.95, "hold", 1)
        middle = time.perf_counter()
        roll = world.branch_roll(horizon)
        b = score_branches(config, world.state, candidates, horizon, 0.95, "hold", 1, roll)
        end = time.perf_counter()
        if not np.array_equal(a, b):
            raise SystemExit(f"{domain}: the kept roll's returns differ from a fresh roll's")
        if decision >= 2:  # the first call compiles, the second is the first with a kept roll
            fresh.append(middle - start)
            kept.append(end - middle)
        joint = baseline_actions(world.state)
        joint[:, 0] = candidates[:, 0]
        world.step(joint)
    per_world = 1e6 / worlds
    f, k = statistics.median(fresh) * per_world, statistics.median(kept) * per_world
    return dict(
        domain=domain,
        reward=reward,
        candidates=K,
        horizon=horizon,
        delay=config.obstacle_delay,
        kept_steps=min(horizon - 1, config.obstacle_delay),
        fresh_us_per_world=round(f, 2),
        kept_us_per_world=round(k, 2),
        kept_vs_fresh=round(k / f, 2),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=1024)
    parser.add_argument("--decisions", type=int, default=30)
    parser.add_argument("--threads", type=int, default=1, help="numba's threads")
    parser.add_argument("--out", type=Path, help="also write the table to this CSV")
    args = parser.parse_args()
    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    rows = []
    for case in CASES:
        row = time_case(*case, worlds=args.worlds, decisions=args.decisions)
        print(", ".join(f"{k} {v}" for k, v in row.items()), flush=True)
        rows.append(row)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(args.out) as path:
            pd.DataFrame(rows).to_csv(path, index=False)


if __name__ == "__main__":
    main()
