"""Time one decision: SB3's ``model.predict`` against the numpy fast path (``FastPolicy``).

    taskset -c 0 python benchmarks/bench_inference.py --out results/bench/inference.csv

On one core (``OMP_NUM_THREADS=1``, ``torch.set_num_threads(1)``), for two models:

* ``default_model``: the embedded model (BatchMeanREINFORCE, radial clipping, relative
  observations: 57 -> 64 -> 64 -> 2, tanh);
* ``paper_44``: the paper-sized network (paper observations: 44 -> 64 -> 64 -> 2, tanh,
  component clipping), untrained, its action layer scaled up so most raw actions leave
  the Box and the clipping runs (the slower case of the single path).

Per model, microseconds per decision (per agent for batches) of: ``predict`` on one
observation, ``FastPolicy`` on one observation, ``FastPolicy`` on batches of 1, 64 and
1024 observations, and ``predict`` on a batch of 1024. The observations are those of
the agents of real problems (the simple domain, seed 10). Every figure is the median
(and the minimum) over ``--repeats`` runs, each timing enough calls to last about
``--run-ms`` milliseconds, after a warm-up.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import torch as th  # noqa: E402

import sb3_robosoccer  # noqa: E402
from sb3_robosoccer.agents.inference import FastPolicy  # noqa: E402
from sb3_robosoccer.agents.models import load_default_model  # noqa: E402
from sb3_robosoccer.evaluation.results import write_csv  # noqa: E402
from sb3_robosoccer.reinforce import BatchMeanREINFORCE  # noqa: E402
from sb3_robosoccer.sim.domains import load_domain  # noqa: E402
from sb3_robosoccer.sim.observation import observe  # noqa: E402
from sb3_robosoccer.sim.world import World  # noqa: E402


def agent_observations(mode: str, rows: int) -> np.ndarray:
    """Observations (rows, D) of the agents of the simple domain's problems (seed 10)."""
    config = load_domain("simple").replace(observation={"mode": mode})
    world = World(config)
    problems = -(-rows // 3)
    world.reset(np.full(problems, 10), np.arange(problems))
    obs = observe(config, world.state, world.entities())
    return obs.reshape(-1, obs.shape[-1])[:rows].copy()


def models() -> list[tuple[str, object, np.ndarray]]:
    default = load_default_model()
    paper_env = sb3_robosoccer.make_vec_env(load_domain("simple"), n_envs=1, seed=0)
    paper = BatchMeanREINFORCE("MlpPolicy", paper_env, seed=0, device="cpu")
    with th.no_grad():
        paper.policy.action_net.weight.mul_(300.0)
    return [
        ("default_model", default, agent_observations("relative", 1024)),
        ("paper_44", paper, agent_observations("paper", 1024)),
    ]


def per_call_us(fn: Callable[[], object], repeats: int, run_ms: float) -> tuple[float, float]:
    """Median and minimum microseconds per call over ``repeats`` timed runs."""
    fn()
    start = time.perf_counter()
    fn()
    once = max(time.perf_counter() - start, 1e-7)
    number = max(1, int(run_ms / 1e3 / once))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number * 1e6)
    return statistics.median(times), min(times)


def cases(model, fast: FastPolicy, obs: np.ndarray) -> list[tuple[str, int, Callable[[], object]]]:
    """(method, batch, the call to time) of one model."""
    one = obs[0]
    batches = {n: obs[:n] for n in (1, 64, 1024)}  # sliced beforehand: not timed
    return [
        ("sb3_predict_single", 1, lambda: model.predict(one, deterministic=True)),
        ("fast_single", 1, lambda: fast(one)),
        *((f"fast_batch_{n}", n, lambda b=b: fast(b)) for n, b in batches.items()),
        ("sb3_predict_batch_1024", 1024, lambda: model.predict(batches[1024], deterministic=True)),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=25)
    parser.add_argument("--run-ms", type=float, default=40.0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    rows = []
    for name, model, obs in models():
        fast = FastPolicy.from_model(model)
        expected, _ = model.predict(obs, deterministic=True)  # the fast path is the same policy
        np.testing.assert_allclose(fast(obs), expected, rtol=1e-5, atol=1e-6)
        for method, batch, fn in cases(model, fast, obs):
            median, minimum = per_call_us(fn, args.repeats, args.run_ms)
            rows.append(
                dict(
                    model=name,
                    obs_dim=obs.shape[1],
                    method=method,
                    batch=batch,
                    median_us_per_decision=median / batch,
                    min_us_per_decision=minimum / batch,
                    median_us_per_call=median,
                    repeats=args.repeats,
                )
            )
            print(f"{name:14s} {method:24s} {median / batch:9.3f} us/decision (min {minimum / batch:.3f})")
    table = pd.DataFrame(rows)
    us = table.set_index(["model", "method"]).median_us_per_decision
    for name in table.model.unique():
        single = us[name, "sb3_predict_single"] / us[name, "fast_single"]
        batched = us[name, "sb3_predict_batch_1024"] / us[name, "fast_batch_1024"]
        print(f"{name}: one decision {single:.0f}x faster than predict, a batch of 1024 {batched:.1f}x")
    table["machine"] = f"{platform.machine()}, {os.cpu_count()} cores, one thread"
    table["numpy"], table["torch"] = np.__version__, th.__version__
    if args.out:
        write_csv(table, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
