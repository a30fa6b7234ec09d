"""The world's kernels on one thread against every thread (numba's ``prange``).

    python benchmarks/bench_threads.py --out results/bench/threads.csv

For the large and agile domains and B = 1024 and 4096 worlds: milliseconds per step of
the native VecEnv (``make_vec_env``: the world step of every agent, the observation of
the controlled one, infos; no automatic reset within the timed steps) and of
``World.step`` plus ``observe`` of every agent, with 1 and with all of numba's threads
(``numba.set_num_threads``); medians of ``--repeats`` runs of 20 steps after a warm-up,
the two thread counts interleaved run by run (the host's speed drifts),
numpy and torch on one thread. The numbers the kernels give do not depend on the
thread count (``tests/test_kernels.py``).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402

import numba  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from sb3_robosoccer import World, make_vec_env  # noqa: E402
from sb3_robosoccer.evaluation.results import write_csv  # noqa: E402
from sb3_robosoccer.experiments.bench import median_time  # noqa: E402
from sb3_robosoccer.sim.baselines import baseline_actions  # noqa: E402
from sb3_robosoccer.sim.observation import observe  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/bench/threads.csv")
    parser.add_argument("--repeats", type=int, default=7)  # 8 x 20 steps: within one horizon
    args = parser.parse_args()
    most = numba.config.NUMBA_NUM_THREADS
    rows = []
    for domain in ("large", "agile"):
        for B in (1024, 4096):
            venv = make_vec_env(domain, n_envs=B, seed=0, monitor=False)
            venv.reset()
            acts = np.random.default_rng(0).uniform(-1, 1, (B, 2)).astype(np.float32)
            world = World(domain)
            world.reset(0, np.arange(B))
            joint = baseline_actions(world.state)
            start = world.get_state()

            def world_step(world: World = world, joint: np.ndarray = joint) -> None:
                world.step(joint)
                observe(world.config, world.state, world.entities())

            # Interleaved, so that the machine's drift (a shared host) hits both alike.
            times: dict[int, tuple[list[float], list[float]]] = {1: ([], []), most: ([], [])}
            for _ in range(args.repeats):
                for threads in (1, most):
                    numba.set_num_threads(threads)
                    venv.reset()
                    vec, _ = median_time(lambda venv=venv, acts=acts: venv.step(acts), 20, 1)
                    world.set_state(start)
                    step, _ = median_time(world_step, 20, 1)
                    times[threads][0].append(vec)
                    times[threads][1].append(step)
            for threads, (vecs, steps) in times.items():
                vec, step = statistics.median(vecs), statistics.median(steps)
                A = world.config.n_agents
                rows.append(dict(domain=domain, n_worlds=B, threads=threads, vec_ms=vec * 1e3,
                                 vec_agent_steps_per_s=B * A / vec, world_observe_ms=step * 1e3))  # fmt: skip
            numba.set_num_threads(most)
    table = pd.DataFrame(rows)
    one = table[table.threads == 1].set_index(["domain", "n_worlds"])
    table["vec_speedup"] = [one.loc[(r.domain, r.n_worlds), "vec_ms"] / r.vec_ms for r in table.itertuples()]
    table["world_speedup"] = [
        one.loc[(r.domain, r.n_worlds), "world_observe_ms"] / r.world_observe_ms for r in table.itertuples()
    ]
    print(table.to_string(index=False))
    write_csv(table, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
