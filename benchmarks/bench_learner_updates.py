"""The cost of the learner's updates, with the per-entity network run on the slots in view only.

A batch of several domains is padded to the largest domain's slot count (crowd's 44 in
``configs/train/heading_reinforce.yaml``), and about half of the slots are empty. With a
gradient, :class:`~sb3_robosoccer.policies.choice.HeadingChoicePolicy` runs ``phi`` on
the slots in view only; this script times one update's gradient passes
(``BatchMeanREINFORCE.train``: ``n_epochs`` passes of ``batch_size`` states over one
rollout) that way and with ``phi`` on every slot, in alternation on the same rollout so
that both columns share the host's drift, and one rollout (``collect_rollouts``) beside
them. Seconds per update: the median over ``--repeats``, after a warm-up update. Both
ways give the same scores (checked here, to 1e-5, on the rollout's states).

    NUMBA_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_learner_updates.py \\
        --out results/bench/learner_updates.csv
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from types import MethodType

import numba
import pandas as pd
import torch as th
from stable_baselines3.common.callbacks import CallbackList

from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.policies.choice import SLOT_MASK
from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT
from sb3_robosoccer.training.build import build_env, build_model
from sb3_robosoccer.training.config import builtin_train_config, load_train_config

#: (label, overrides of the learner's config): the 48 x 48 network it had, the wider one
#: on the same 4,096 states and 8 passes, and the config itself (16,384 states, 2 passes)
CASES = [
    (
        "48 x 48, 512 worlds, 8 passes",
        ["policy_kwargs.net_arch=[48, 48]", "n_envs=512", "hyperparams.n_epochs=8"],
    ),
    ("128 x 128, 512 worlds, 8 passes", ["n_envs=512", "hyperparams.n_epochs=8"]),
    ("128 x 128, 2048 worlds, 2 passes", []),
]


def _every_slot(self, inputs, own, mask):  # the policy's inference path, with a gradient
    return self._phi_every_slot(inputs, own)


def _time(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def measure(label: str, overrides: list[str], repeats: int) -> dict:
    config = load_train_config(builtin_train_config("heading_reinforce"), overrides)
    th.set_num_threads(config.torch_threads)
    env = build_env(config)
    model = build_model(config, env)
    model.learn(config.n_steps * env.num_envs)  # one rollout and one update: the warm-up
    policy = model.policy
    callback = CallbackList([])
    callback.init_callback(model)
    obs = model.rollout_buffer.get().observations
    with th.no_grad():
        reference = policy.logits(obs)
    scored = policy.logits(obs)
    assert th.allclose(scored.detach(), reference, atol=1e-5), "packed and every-slot scores differ"
    slots = obs[:, ENTITY_OWN:].reshape(len(obs), -1, ENTITY_SLOT)
    packed, every, rollout = [], [], []
    for _ in range(repeats):
        packed.append(_time(model.train))
        policy._per_entity = MethodType(_every_slot, policy)  # shadows the class's method
        every.append(_time(model.train))
        del policy._per_entity
        rollout.append(
            _time(lambda: model.collect_rollouts(env, callback, model.rollout_buffer, config.n_steps))
        )
    return dict(
        case=label,
        states_per_update=len(obs),
        gradient_steps=config.hyperparams["n_epochs"] * len(obs) // config.hyperparams["batch_size"],
        slots=slots.shape[1],
        slots_in_view=round(float((slots[..., SLOT_MASK] > 0.5).float().mean()), 3),
        every_slot_s=statistics.median(every),
        in_view_s=statistics.median(packed),
        speedup=statistics.median(every) / statistics.median(packed),
        rollout_s=statistics.median(rollout),
        repeats=repeats,
        torch_threads=config.torch_threads,
        numba_threads=numba.get_num_threads(),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    table = pd.DataFrame([measure(label, overrides, args.repeats) for label, overrides in CASES])
    print(table.to_string(index=False))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(args.out) as tmp:
            table.to_csv(tmp, index=False, float_format="%.4g")


if __name__ == "__main__":
    main()
