"""Batched inference of the set and graph features extractors, as ``eval`` runs them.

    taskset -c 0 python benchmarks/bench_extractors.py --out results/bench/extractors.csv

On one core (one torch thread): an SB3 PPO policy (``MlpPolicy``, net_arch [128]) with
each features extractor of :mod:`sb3_robosoccer.policies` with its default sizes, on
the ``entities`` observations of 1024 agents of the crowd domain (44 entity slots; the
agents of 205 problems of seed 0), the 10-closest MLP (relative mode) for reference, and
the heading policy (:class:`~sb3_robosoccer.policies.HeadingChoicePolicy`, its default
sizes, as DAgger trains it with ``configs/train/heading.yaml``; and with ``pooling:
maxsum``, as ``configs/train/heading_maxsum.yaml`` trains it), and the embedded model's
own network (``default_model``: its ``policy_kwargs``, on the 44 slots; the time does not
depend on the weights).
Per extractor, microseconds per agent of ``model.predict(obs (1024, D),
deterministic=True)`` (what :class:`~sb3_robosoccer.agents.adapters.ModelPolicy` calls for
these models), the median and minimum over ``--repeats`` runs after a warm-up.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import torch as th  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

from sb3_robosoccer import make_vec_env  # noqa: E402
from sb3_robosoccer.agents.models import load_default_model  # noqa: E402
from sb3_robosoccer.dagger import DAgger  # noqa: E402
from sb3_robosoccer.evaluation.results import write_csv  # noqa: E402
from sb3_robosoccer.policies import EXTRACTORS  # noqa: E402
from sb3_robosoccer.sim.domains import load_domain  # noqa: E402
from sb3_robosoccer.sim.observation import observe  # noqa: E402
from sb3_robosoccer.sim.world import World  # noqa: E402


def observations(mode: str, n: int = 1024) -> np.ndarray:
    config = load_domain("crowd").replace(observation={"mode": mode})
    world = World(config)
    world.reset(0, np.arange((n + 4) // 5))
    for _ in range(20):
        world.step(np.ones((world.n_worlds, 5, 2)))
    obs = observe(config, world.state, world.entities())
    return obs.reshape(-1, obs.shape[-1])[:n]


def time_predict(model: PPO | DAgger, obs: np.ndarray, repeats: int) -> tuple[float, float]:
    model.predict(obs, deterministic=True)
    runs = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.predict(obs, deterministic=True)
        runs.append((time.perf_counter() - start) / len(obs) * 1e6)
    return statistics.median(runs), min(runs)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/bench/extractors.csv")
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = []
    cases = (
        [("mlp_10_closest", "relative", None)]
        + [(name, "entities", cls) for name, cls in EXTRACTORS.items()]
        + [("heading_choice", "entities", "heading"), ("heading_choice_maxsum", "entities", "heading_maxsum")]
        + [("default_model", "entities", "default")]
    )
    for name, mode, cls in cases:
        env = make_vec_env(load_domain("crowd").replace(observation={"mode": mode}), n_envs=1, seed=0)
        model: PPO | DAgger
        if cls in ("heading", "heading_maxsum", "default"):
            kwargs = {"pooling": "maxsum"} if cls == "heading_maxsum" else {}
            if cls == "default":  # the embedded model's network, on crowd's 44 slots
                kwargs = dict(load_default_model().policy_kwargs)
            model = DAgger(
                "HeadingChoicePolicy", env, expert="greedy", policy_kwargs=kwargs, device="cpu", seed=0
            )
        else:
            kwargs = {"net_arch": [128]} | ({"features_extractor_class": cls} if cls else {})
            model = PPO("MlpPolicy", env, policy_kwargs=kwargs, device="cpu", seed=0)
        obs = observations(mode)
        median, best = time_predict(model, obs, args.repeats)
        rows.append(dict(policy=name, observation=mode, batch=len(obs), obs_dim=obs.shape[1],
                         us_per_agent_median=median, us_per_agent_min=best))  # fmt: skip
        print(f"{name}: {median:.2f} us per agent (min {best:.2f})")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_csv(pd.DataFrame(rows), args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
