"""Sanity check of BatchMeanREINFORCE: does the learner learn on the simple domain?

Trains branch mode twice on the same envs and seed, the paper's setting taken literally
(per-component clipping, raw advantages, learning rate 8e-3) and the setting that
``SPEC.md`` found to learn (radial clipping, per-state normalized advantages, 1e-3),
then evaluates each deterministically on test problems 0-19 of seed 10, beside the
target-to-target baseline and the untrained policy:

    python benchmarks/reinforce_sanity.py --updates 500 --n-envs 8
    python benchmarks/reinforce_sanity.py --obs relative --n-steps 25 --updates 300

Not a test: it prints a table and, with ``--out``, writes it as CSV. One torch thread
(the MLP is tiny; more threads only add overhead).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch as th
from stable_baselines3.common.env_util import make_vec_env

from sb3_robosoccer import RoboSoccerEnv, TargetToTargetPolicy
from sb3_robosoccer.envs.vec_env import make_vec_env as native_vec_env
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.domains import DomainConfig, load_domain

SETTINGS: dict[str, dict[str, Any]] = {
    "paper": dict(action_clipping="component", normalize_advantage=False, learning_rate=8e-3),
    "tuned": dict(action_clipping="radial", normalize_advantage=True, learning_rate=1e-3),
}


def evaluate(policy: Any, config: DomainConfig, seed: int, problems: int) -> dict[str, float]:
    """Mean targets reached and collisions of the controlled agent over problems 0..n-1."""
    env = RoboSoccerEnv(config)
    targets, collisions = [], []
    for i in range(problems):
        obs, _ = env.reset(seed=seed, options={"problem": i})
        reached = collided = 0
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            reached += info["targets_reached"]
            collided += info["collisions"]
            done = terminated or truncated
        targets.append(reached)
        collisions.append(collided)
    return {"targets": float(np.mean(targets)), "collisions": float(np.mean(collisions))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=500, help="gradient updates per setting")
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--n-steps", type=int, default=1, help="decisions per env per update")
    parser.add_argument("--obs", choices=["paper", "relative"], default="paper", help="observation mode")
    parser.add_argument("--settings", nargs="+", choices=list(SETTINGS), default=list(SETTINGS))
    parser.add_argument(
        "--vec-env",
        choices=["native", "dummy"],
        default="native",
        help="the batched RoboSoccerVecEnv, or SB3's DummyVecEnv of RoboSoccerEnv (same numbers, slower)",
    )
    parser.add_argument("--seed", type=int, default=0, help="training seed")
    parser.add_argument("--eval-seed", type=int, default=10)
    parser.add_argument("--problems", type=int, default=20)
    parser.add_argument("--out", type=Path, default=None, help="CSV file for the table")
    args = parser.parse_args()
    th.set_num_threads(1)

    config = load_domain("simple").replace(observation={"mode": args.obs})
    baseline = evaluate(TargetToTargetPolicy(config), config, args.eval_seed, args.problems)
    rows = [{"policy": "baseline", **baseline}]
    for name in args.settings:
        if args.vec_env == "native":
            env = native_vec_env(config, n_envs=args.n_envs, seed=args.seed)
        else:
            env = make_vec_env(
                RoboSoccerEnv, n_envs=args.n_envs, seed=args.seed, env_kwargs=dict(domain=config)
            )
        model = BatchMeanREINFORCE(
            "MlpPolicy", env, n_steps=args.n_steps, seed=args.seed, device="cpu", **SETTINGS[name]
        )
        if name == args.settings[0]:
            untrained = evaluate(model, config, args.eval_seed, args.problems)
            rows.append({"policy": "untrained", **untrained})
        start = time.perf_counter()
        model.learn(total_timesteps=args.updates * args.n_steps * args.n_envs)
        seconds = time.perf_counter() - start
        result = evaluate(model, config, args.eval_seed, args.problems)
        rows.append({"policy": name, **result, "updates": model._n_updates, "train_s": round(seconds, 1)})

    table = pd.DataFrame(rows)
    print(
        f"simple domain, obs {args.obs}, {args.n_envs} envs x {args.n_steps} decisions per update; "
        f"eval: seed {args.eval_seed}, problems 0-{args.problems - 1}, deterministic"
    )
    print(table.to_string(index=False))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
