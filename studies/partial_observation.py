"""What partial observation costs a model in agile_partial, and what the tracker wins back.

    python studies/partial_observation.py [--model default] [--seeds 0,1,2 --problems 50] \\
        [--out results/quality/partial_observation.csv]

Every row evaluates the model (``default``: the embedded one, acting as it does: its
shield) on the same problems of agile_partial, one sensing factor removed at a time
(``sensing``: which of the radius, noise and dropout are kept) and, with all three kept,
with the tracker (:mod:`sb3_robosoccer.sim.tracking`) at several settings (``tracking``:
``off`` or ``gain=G,coast=C``). The straight line's and the MPC's means on the same
problems give the share of the MPC's gain (``--mpc`` runs the MPC, slow; by default the
means of ``--mpc-mean`` and the straight line's from this run). Tuning seeds by default:
choose the tracker's settings here, report on the test seeds (10-12) with
``robosoccer quality``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import pandas as pd

from sb3_robosoccer.agents import models
from sb3_robosoccer.agents.adapters import ModelPolicy, domain_for_model
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.tracking import EntityTracker, parse_tracking

FACTORS = {  # the sensing kept: radius, noise, dropout
    "all three": {},
    "no noise": {"noise_std": 0.0},
    "no dropout": {"dropout": 0.0},
    "no radius": {"sensing_radius": None},
    "noise only": {"dropout": 0.0, "sensing_radius": None},
    "dropout only": {"noise_std": 0.0, "sensing_radius": None},
    "radius only": {"noise_std": 0.0, "dropout": 0.0},
}
TRACKING = ["gain=1,coast=0", "gain=1,coast=3", "gain=0.3,coast=3", "gain=0.2,coast=3", "gain=0.1,coast=3",
            "gain=0.2,coast=1", "gain=0.2,coast=5"]  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--problems", type=int, default=50)
    parser.add_argument("--mpc", action="store_true", help="run the MPC on these problems")
    parser.add_argument("--mpc-mean", type=float, default=134.093, help="the MPC's mean (tuning seeds 0-2)")
    parser.add_argument("--out", default="results/quality/partial_observation.csv")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    path = models.default_model_path() if args.model == "default" else Path(args.model)
    model = models.load_model(path)
    partial = load_domain("agile_partial")

    def score(policy, config) -> float:
        return float(evaluate(policy, config, seeds=seeds, problems=args.problems)["score"].mean())

    baseline = score(*make_policy("baseline", None, partial)[:2])
    mpc = score(*make_policy("mpc", None, partial)[:2]) if args.mpc else args.mpc_mean
    rows = []

    def add(sensing: str, tracking: str, policy: ModelPolicy, config) -> None:
        start = time.perf_counter()
        value = score(policy, config)
        rows.append(dict(sensing=sensing, tracking=tracking, score=value, baseline=baseline, mpc=mpc,
                         mpc_gain_captured=(value - baseline) / (mpc - baseline),
                         seconds=time.perf_counter() - start))  # fmt: skip
        print(f"{sensing:13s} {tracking:17s} {value:8.2f}  {rows[-1]['mpc_gain_captured']:.1%}", flush=True)

    for name, change in FACTORS.items():
        config = domain_for_model(
            dataclasses.replace(partial, observation=dataclasses.replace(partial.observation, **change)),
            model,
        )
        add(name, "off", ModelPolicy(model, "model"), config)
    config = domain_for_model(partial, model)
    for text in TRACKING:
        add(
            "all three",
            text,
            ModelPolicy(model, "model", tracker=EntityTracker(**parse_tracking(text))),
            config,
        )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_csv(pd.DataFrame(rows), args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
