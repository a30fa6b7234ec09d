"""Time one batched world step (move, events, rewards and observations) and one env step.

Run on one core, as docs/performance.md reports it:

    taskset -c 0 python benchmarks/bench_world.py --out results/bench/world_step.csv

Each cell is the median over ``--repeats`` timed runs of ``--steps`` steps each, after a
warm-up; the worlds are reset to fresh problems before every run, and the actions are
the baseline's (so agents reach targets and leave play as in a real episode).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from sb3_robosoccer import RoboSoccerEnv, TargetToTargetPolicy, World  # noqa: E402
from sb3_robosoccer.common.fileio import atomic_path  # noqa: E402
from sb3_robosoccer.experiments.bench import machine_line  # noqa: E402
from sb3_robosoccer.sim.observation import observe  # noqa: E402


def time_world(domain: str, n_worlds: int, steps: int, repeats: int) -> list[float]:
    """Seconds per batched step (observations included), one value per repeat."""
    world = World(domain)
    policy = TargetToTargetPolicy(domain)
    out = []
    for r in range(repeats + 1):
        world.reset(1000 + r, np.arange(n_worlds))
        actions = [policy.act(world.state)]  # baseline actions, computed outside the timing
        start = time.perf_counter()
        for _ in range(steps):
            world.step(actions[0])
            observe(world.config, world.state, world.entities())
        elapsed = (time.perf_counter() - start) / steps
        if r:  # the first run warms up
            out.append(elapsed)
    return out


def time_env(domain: str, steps: int, repeats: int) -> list[float]:
    env = RoboSoccerEnv(domain)
    action = np.array([0.6, 0.8], dtype=np.float32)
    out = []
    for r in range(repeats + 1):
        env.reset(seed=r)
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        elapsed = (time.perf_counter() - start) / steps
        if r:
            out.append(elapsed)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="large")
    parser.add_argument("--batch-sizes", default="1,64,1024,4096")
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=None, help="CSV file for the medians")
    args = parser.parse_args(argv)

    agents = World(args.domain).config.n_agents
    rows = []
    for b in (int(x) for x in args.batch_sizes.split(",")):
        runs = time_world(args.domain, b, args.steps, args.repeats)
        med = statistics.median(runs)
        rows.append(
            dict(
                what="world.step+observe",
                domain=args.domain,
                n_worlds=b,
                median_ms_per_step=med * 1e3,
                min_ms_per_step=min(runs) * 1e3,
                world_steps_per_s=b / med,
                agent_steps_per_s=b * agents / med,
            )
        )
    runs = time_env(args.domain, args.steps * 4, args.repeats)
    med = statistics.median(runs)
    rows.append(
        dict(
            what="RoboSoccerEnv.step",
            domain=args.domain,
            n_worlds=1,
            median_ms_per_step=med * 1e3,
            min_ms_per_step=min(runs) * 1e3,
            world_steps_per_s=1 / med,
            agent_steps_per_s=1 / med,  # one controlled agent
        )
    )
    table = pd.DataFrame(rows)
    print(machine_line(f"median of {args.repeats} runs x {args.steps} steps"))
    print(table.to_markdown(index=False, floatfmt=".4g") if _has_tabulate() else table.to_string(index=False))
    if args.out:
        with atomic_path(args.out) as tmp:
            table.to_csv(tmp, index=False)
        print(f"wrote {args.out}")
    return 0


def _has_tabulate() -> bool:
    try:
        import tabulate  # noqa: F401
    except ImportError:
        return False
    return True


if __name__ == "__main__":
    sys.exit(main())
