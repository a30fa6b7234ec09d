"""Learning quality: train configs, then evaluate them next to the baseline and an untrained policy.

    python studies/learning_quality.py --out results/learning

trains ``paper`` and ``default`` (seed 10), then PPO on the paper reward and on the
score-aligned reward, each for the wall-clock time the default config took, and
evaluates every policy, the baseline and an untrained policy (the default config's
network before training) decentrally on 100 problems of seed 10 of each domain.
Writes ``OUT/quality.csv`` (one row per policy and domain: means over the problems),
``OUT/train_times.csv``, and prints a Markdown table. ``--variant "NAME:KEY=VALUE;KEY=VALUE"``
adds a config variant (``default`` with overrides) for tuning experiments, and
``--only`` restricts the runs (for example ``--only default,variants``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd
import torch as th

from sb3_robosoccer.agents.adapters import ModelPolicy, domain_for_model
from sb3_robosoccer.common.config import plain
from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.training.build import build_env, build_model
from sb3_robosoccer.training.config import ALGORITHMS, builtin_train_config, load_train_config
from sb3_robosoccer.training.run import train

METRICS = ["targets_reached", "collisions", "score", "success", "min_clearance"]


def evaluate_model(name: str, model, seed: int, problems: int) -> list[dict]:
    rows = []
    for domain in ("simple", "dynamic", "large"):
        config = domain_for_model(domain, model)
        frame = evaluate(ModelPolicy(model, name), config, seeds=[seed], problems=problems)
        rows.append({"policy": name, "domain": domain, **frame[METRICS].mean().to_dict()})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/learning"))
    parser.add_argument("--seed", type=int, default=10, help="training seed")
    parser.add_argument("--eval-seed", type=int, default=10)
    parser.add_argument("--problems", type=int, default=100)
    parser.add_argument("--only", default="paper,default,ppo,ppo_score,untrained,baseline,variants")
    parser.add_argument("--variant", action="append", default=[], help="NAME:key=value;key=value")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    only = set(args.only.split(","))
    runs = args.out / "runs"
    rows: list[dict] = []
    times: list[dict] = []

    def run(name: str, config_name: str, overrides: list[str]) -> float:
        config = load_train_config(builtin_train_config(config_name), [f"seed={args.seed}", *overrides])
        result = train(config, runs / name, force=True)
        model = ALGORITHMS[config.algorithm].load(result.model_path, device="cpu")
        rows.extend(evaluate_model(name, model, args.eval_seed, args.problems))
        times.append(
            dict(
                policy=name,
                training_steps=result.training_steps,
                env_steps=result.num_timesteps,
                wall_time_s=result.wall_time_s,
                overrides=" ".join(overrides),
            )
        )
        print(f"{name}: {result.training_steps} training steps in {result.wall_time_s:.1f} s", flush=True)
        return result.wall_time_s

    if "baseline" in only:
        for domain in ("simple", "dynamic", "large"):
            frame = evaluate(TargetToTargetPolicy(), domain, seeds=[args.eval_seed], problems=args.problems)
            rows.append({"policy": "baseline", "domain": domain, **frame[METRICS].mean().to_dict()})
    if "untrained" in only:
        config = load_train_config(builtin_train_config("default"), [f"seed={args.seed}"])
        model = build_model(config, build_env(config))
        model.robosoccer_observation = plain(config.domain_config().observation)
        rows.extend(evaluate_model("untrained", model, args.eval_seed, args.problems))
    if "paper" in only:
        run("paper", "paper", [])
    budget = None
    if "default" in only:
        budget = run("default", "default", [])
    if "variants" in only:
        for spec in args.variant:
            name, _, sets = spec.partition(":")
            run(name, "default", [s for s in sets.split(";") if s])
    if budget is not None:
        limit = [f"max_wall_time_s={budget}", "training_steps=100000"]
        if "ppo" in only:
            run("ppo", "ppo", limit)
        if "ppo_score" in only:
            run("ppo_score", "ppo", [*limit, "domain_overrides.reward.mode=score"])

    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / "quality.csv") as tmp:
        table.to_csv(tmp, index=False)
    with atomic_path(args.out / "train_times.csv") as tmp:
        pd.DataFrame(times).to_csv(tmp, index=False)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(pd.DataFrame(times).to_string(index=False))
    return 0


if __name__ == "__main__":
    start = time.perf_counter()
    code = main()
    print(f"total {time.perf_counter() - start:.0f} s")
    sys.exit(code)
