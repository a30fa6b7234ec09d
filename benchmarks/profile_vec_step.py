"""Where one ``make_vec_env`` step goes: its parts timed one by one.

    taskset -c 0 python benchmarks/profile_vec_step.py --domain large --n-envs 1024

Times, on the state reached after a few random steps, the pieces ``RoboSoccerVecEnv.step``
is made of: the teammates' baseline actions (``joint_action``), the world step
(``transition``, of which the N-closest selection is the part that grows with the
observed agents), the controlled agent's observation, SB3's list of ``info`` dicts, SB3's
pass over them (``BaseAlgorithm._update_info_buffer``, which every SB3 algorithm makes
after every step), and the whole step. Medians of ``--repeats`` runs of ``--steps``
calls each. Timed alone, without ``cProfile``, whose overhead on every Python call
makes the Python-level parts look several times larger than they are.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
from collections import deque  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402
from stable_baselines3.common.base_class import BaseAlgorithm  # noqa: E402

from sb3_robosoccer import make_vec_env  # noqa: E402
from sb3_robosoccer.envs.core import joint_action, step_infos  # noqa: E402
from sb3_robosoccer.experiments.bench import median_time  # noqa: E402
from sb3_robosoccer.sim.observation import observe  # noqa: E402
from sb3_robosoccer.sim.world import transition  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="large")
    parser.add_argument("--n-envs", type=int, default=1024)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)

    n = args.n_envs
    venv = make_vec_env(args.domain, n, seed=0, monitor=False)
    venv.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (n, 2)).astype(np.float32)
    for _ in range(5):
        venv.step(actions)
    world = venv.world
    config, state = world.config, world.state
    joint = joint_action(state, actions.astype(np.float64))
    nxt, events, entities = transition(config, state, joint, observed=slice(0, 1))
    infos, dones = step_infos(events, nxt), np.zeros(n, dtype=bool)
    buffers = SimpleNamespace(ep_info_buffer=deque(maxlen=100), ep_success_buffer=deque(maxlen=100))
    parts = {
        "teammates' baseline actions (joint_action)": lambda: joint_action(state, actions.astype(np.float64)),
        "world step, controlled agent observed (transition)": lambda: transition(
            config, state, joint, observed=slice(0, 1)
        ),
        "world step, no agent observed (no N-closest selection)": lambda: transition(
            config, state, joint, observed=slice(0, 0)
        ),
        "world step, every agent observed": lambda: transition(config, state, joint),
        "observation of the controlled agent (observe)": lambda: observe(config, nxt, entities, slice(0, 1)),
        "SB3 infos, a dict per env (step_infos)": lambda: step_infos(events, nxt),
        "SB3's pass over them (BaseAlgorithm._update_info_buffer)": lambda: BaseAlgorithm._update_info_buffer(
            buffers, infos, dones
        ),
        "the whole VecEnv step": lambda: venv.step(actions),
    }
    print(f"{args.domain}, {n} envs, median ms of {args.repeats} runs of {args.steps} calls")
    for name, call in parts.items():
        print(f"{1e3 * median_time(call, args.steps, args.repeats)[0]:8.3f}  {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
