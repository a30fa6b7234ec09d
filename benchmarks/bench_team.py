"""Team VecEnv against the ecosystem route (PettingZoo ParallelEnv -> SuperSuit), same run.

    python benchmarks/bench_team.py --out results/team/bench_team.csv

Both routes hold B copies of a domain with every agent a slot (B x A slots) and take the
same random actions (episodes end at the horizon, so resets and problem generation are
in both); the rate is agent-steps (slot steps) per second of ``step``, measured for
``--seconds`` after a warm-up step, one thread. On a shared machine the rounds alternate
between the routes (``--rounds``) and each route keeps its best round. Writes one CSV
row per (domain, B, route) and prints the speed-up.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np
import pandas as pd

from sb3_robosoccer import make_team_vec_env
from sb3_robosoccer.envs.pettingzoo_env import make_supersuit_vec_env


def rate(venv, seconds: float, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    venv.reset()
    actions = rng.uniform(-1, 1, (64, venv.num_envs, 2)).astype(np.float32)
    venv.step(actions[0])  # warm-up (compiled kernels are cached on disk)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        venv.step(actions[steps % 64])
        steps += 1
    return steps * venv.num_envs / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", default="large,agile")
    parser.add_argument("--worlds", default="64,256,1024")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", default="results/team/bench_team.csv")
    args = parser.parse_args()
    rows = []
    for domain in args.domains.split(","):
        for B in (int(b) for b in args.worlds.split(",")):
            routes = (make_team_vec_env(domain, B, seed=10), make_supersuit_vec_env(domain, B, seed=10))
            best = [0.0, 0.0]
            for _ in range(args.rounds):
                for k, venv in enumerate(routes):
                    best[k] = max(best[k], rate(venv, args.seconds))
            native, ecosystem = best
            for route, value in (("team_vec_env", native), ("supersuit", ecosystem)):
                rows.append(
                    {"domain": domain, "worlds": B, "route": route, "agent_steps_per_s": round(value)}
                )
            print(
                f"{domain:8s} B={B:5d}  team {native:10.0f}/s  supersuit {ecosystem:8.0f}/s  "
                f"x{native / ecosystem:.1f}"
            )
    frame = pd.DataFrame(rows)
    frame["machine"] = f"{platform.machine()} {os.cpu_count()} cores, python {platform.python_version()}"
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    frame.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
