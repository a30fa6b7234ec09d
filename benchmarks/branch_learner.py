"""End-to-end training rate of BatchMeanREINFORCE's branch estimators, in one run.

Env-steps per second (``num_timesteps`` / wall time of ``learn``) at 1024 worlds of
agile, after a warm-up update (numba compilation), the median over repeats, for:

- ``gaussian-1``: the Gaussian MlpPolicy, K = 8 samples, one-step rewards (the paper's
  estimator, relative observation);
- ``moves-1``: HeadingChoicePolicy, every one of its 17 moves, one-step rewards;
- ``moves-h-baseline``: the same, h-step returns, the move held ``hold`` steps then the
  straight line;
- ``moves-h-policy``: the same, continued by the current policy itself.

    python benchmarks/branch_learner.py [--worlds 1024] [--horizon 4] [--repeats 3]

Absolute rates drift with the host: compare the rows of one run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch as th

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
        model.learn(worlds * n_steps * updates, reset_num_timesteps=True)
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
    args = parser.parse_args()
    th.set_num_threads(1)
    table = cases(args.horizon)
    print(f"{'case':<18} {'env-steps/s (median)':>22}  runs")
    for name in args.cases.split(","):
        rates = rate(table[name], args.worlds, args.n_steps, args.updates, args.repeats)
        runs = ", ".join(f"{r:,.0f}" for r in rates)
        print(f"{name:<18} {statistics.median(rates):>22,.0f}  {runs}", flush=True)


if __name__ == "__main__":
    main()
