"""End-to-end training rate of BatchMeanREINFORCE's branch estimators, in one run.

Env-steps per second (``num_timesteps`` / wall time of ``learn``) at 1024 worlds of
agile, after a warm-up update (numba compilation), the median over repeats, for (the
repeats go on from where the last stopped, as training does: the worlds are not reset
between them, episodes end and reset on their own):

- ``gaussian-1``: the Gaussian MlpPolicy, K = 8 samples, one-step rewards (the paper's
  estimator, relative observation);
- ``moves-1``: HeadingChoicePolicy, every one of its 17 moves, one-step rewards;
- ``moves-h-baseline``: the same, h-step returns, the move held ``hold`` steps then the
  straight line;
- ``moves-h-policy``: the same, continued by the current policy itself;
- ``gaussian-h-baseline``: the Gaussian MlpPolicy, K = 8, h-step returns, the sample held
  ``hold`` steps then the straight line: the branch returns without the cost of the
  per-entity move scorer.

    python benchmarks/branch_learner.py [--worlds 1024] [--horizon 4] [--repeats 3] [--threads 1]
        [--out results/bench/branch_learner.csv]   # then: python scripts/results_tables.py

Absolute rates drift with the host: compare the rows of one run.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numba
import pandas as pd
import torch as th

from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.envs.vec_env import make_vec_env
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.domains import load_domain


def cases(horizon: int) -> dict[str, dict]:
    moves = dict(policy="HeadingChoicePolicy", observation="entities", policy_kwargs={"headings": 16})
    return {
        "gaussian-1": dict(policy="MlpPolicy", observation="relative", kwargs={"action_clipping": "radial"}),
        "moves-1": moves | dict(kwargs={}),
        "moves-h-baseline": moves
        | dict(kwargs=dict(branch_horizon=horizon, branch_continuation="baseline", branch_hold=2)),
        "moves-h-policy": moves | dict(kwargs=dict(branch_horizon=horizon, branch_continuation="policy")),
        "gaussian-h-baseline": dict(
            policy="MlpPolicy",
            observation="relative",
            kwargs=dict(
                action_clipping="radial",
                branch_horizon=horizon,
                branch_continuation="baseline",
                branch_hold=2,
            ),
        ),
    }


def rate(case: dict, worlds: int, n_steps: int, updates: int, repeats: int) -> list[float]:
    domain = load_domain("agile").replace(observation={"mode": case["observation"]}, reward={"mode": "score"})
    env = make_vec_env(domain, n_envs=worlds, seed=0, monitor=False)
    model = BatchMeanREINFORCE(
        case["policy"],
        env,
        n_steps=n_steps,
        seed=0,
        device="cpu",
        learning_rate=1e-3,
        normalize_advantage=True,
        policy_kwargs=case.get("policy_kwargs"),
        **case["kwargs"],
    )
    model.learn(worlds * n_steps)  # warm-up: compilation
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.learn(worlds * n_steps * updates, reset_num_timesteps=False)
        rates.append(worlds * n_steps * updates / (time.perf_counter() - start))
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", type=int, default=1024)
    parser.add_argument("--horizon", type=int, default=4)
    parser.add_argument("--n-steps", type=int, default=4)
    parser.add_argument("--updates", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cases", default=",".join(cases(4)))
    parser.add_argument("--threads", type=int, default=1, help="torch's and numba's threads")
    parser.add_argument("--out", type=Path, help="also write the table to this CSV")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    table = cases(args.horizon)
    print(f"{'case':<18} {'env-steps/s (median)':>22}  runs")
    rows = []
    for name in args.cases.split(","):
        rates = rate(table[name], args.worlds, args.n_steps, args.updates, args.repeats)
        runs = ", ".join(f"{r:,.0f}" for r in rates)
        print(f"{name:<18} {statistics.median(rates):>22,.0f}  {runs}", flush=True)
        rows.append(
            dict(case=name, worlds=args.worlds, horizon=args.horizon, threads=args.threads,
                 env_steps_per_s=round(statistics.median(rates)), runs=runs)
        )  # fmt: skip
    if args.out is not None:
        write(args.out, rows)


def write(out: Path, rows: list[dict]) -> None:
    """The table as a CSV, written whole (a temporary file, then renamed)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as path:
        pd.DataFrame(rows).to_csv(path, index=False)


if __name__ == "__main__":
    main()
