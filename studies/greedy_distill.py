"""Distil the one-step greedy planner into a network over observations (an experiment).

The teacher, per decision of the controlled agent: H + 1 candidates, the straight line
and H full-speed headings evenly spaced around the circle, each scored by one step of
the true world with the score-aligned reward (``score_actions``: 10 per target, -1 per
step in collision, +1 per step length of progress); its action is the best (ties: the
straight line). With ``--teacher-horizon h`` > 1 every candidate is held for h steps and
scored by the discounted (0.97) sum of its rewards: the MPC's held headings without its
warm start. ``studies/mpc_horizon.py`` measures what such a one-step planner
captures of the MPC's gain.

The student, an MLP (256 x 256, tanh) over the observation of the controlled agent:

- ``--loss classify``: H + 1 logits, cross-entropy on the teacher's choice;
- ``--loss q``: H + 1 outputs regressed on the candidates' scores (squared error).

It acts by its largest output: the straight line (from the observation's target
offset) or that heading. DAgger's data collection: ``--rounds`` rounds of
``--steps-per-round`` decisions of 256 worlds, the teacher acting in round r with
probability 0.5^r and the student otherwise, every label aggregated; after every round
``--grad-steps`` Adam steps (lr 1e-3) on minibatches of 1024. Each round prints, on its
new labels before the student trains on them, how often the teacher and the student
turn off the straight line and the share of the teacher's turns the student makes too
(the turn recall). Then evaluated beside the straight line on problems of the tuning
seeds (default seed 0, 50 problems per domain).

    python studies/greedy_distill.py --obs entities --loss classify --out /tmp/distill.csv

Not a test and not a shipped learner: a prototype whose numbers are in
``results/quality/README.md``. One torch and (set ``NUMBA_NUM_THREADS=1``) one numba thread.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch as th

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy, baseline_actions
from sb3_robosoccer.sim.domains import DomainConfig, load_domain

WORLDS = 256


def domain(name: str, obs: str) -> DomainConfig:
    """The domain with the student's observation and the score-aligned reward: ``relative``
    or ``entities`` of the 10 closest for the MLP, every entity for ``sets``."""
    observation = {
        "relative": {"mode": "relative"},
        "entities": {"mode": "entities", "max_entities": 10},
        "sets": {"mode": "entities"},
    }[obs]
    return load_domain(name).replace(observation=observation, reward={"mode": "score"})


class EntityChoiceNet(th.nn.Module):
    """Scores of the H + 1 choices as ``psi(own) + max_e phi(own, entity_e)``: each entity
    (masked slots left out) scores every choice by the same network, so it takes any
    number of entities; the max over entities picks the most threatening one per choice."""

    def __init__(self, choices: int, own: int = 13, slot: int = 13, width: int = 128) -> None:
        super().__init__()
        self.own, self.slot = own, slot
        self.phi = th.nn.Sequential(
            th.nn.Linear(own + slot, width), th.nn.ReLU(), th.nn.Linear(width, width), th.nn.ReLU(),
            th.nn.Linear(width, choices),
        )  # fmt: skip
        self.psi = th.nn.Sequential(th.nn.Linear(own, 64), th.nn.ReLU(), th.nn.Linear(64, choices))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        own = obs[:, : self.own]
        slots = obs[:, self.own :].reshape(len(obs), -1, self.slot)
        mask = slots[..., -1] > 0.5
        pair = th.cat([own[:, None].expand(-1, slots.shape[1], -1), slots], -1)
        per_entity = self.phi(pair).masked_fill(~mask[..., None], -1e9)
        pooled = per_entity.max(1).values
        pooled = th.where(mask.any(1, keepdim=True), pooled, th.zeros_like(pooled))
        return self.psi(own) + pooled


class Student:
    """The network as a team policy: every agent's largest output, decoded to an action."""

    name = "student"

    def __init__(self, net: th.nn.Module, headings: np.ndarray, target_index: tuple[int, int]) -> None:
        self.net, self.headings, self.target_index = net, headings, list(target_index)

    def choose(self, obs: np.ndarray) -> np.ndarray:
        with th.no_grad():
            return self.net(th.as_tensor(obs, dtype=th.float32)).argmax(1).numpy()

    def decode(self, obs: np.ndarray, choice: np.ndarray) -> np.ndarray:
        offset = obs[:, self.target_index].astype(np.float64)
        norm = np.linalg.norm(offset, axis=1, keepdims=True)
        straight = np.where(norm > 0, offset / np.maximum(norm, 1e-12), 0.0)
        return np.where((choice == 0)[:, None], straight, self.headings[np.maximum(choice - 1, 0)])

    def __call__(self, obs: np.ndarray, state: object) -> np.ndarray:
        B, A, D = obs.shape
        flat = obs.reshape(B * A, D)
        return self.decode(flat, self.choose(flat)).reshape(B, A, 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-domain", default="agile")
    parser.add_argument(
        "--obs", choices=("relative", "entities", "sets"), default="entities",
        help="sets: every entity, and the per-entity network (EntityChoiceNet) instead of the MLP",
    )  # fmt: skip
    parser.add_argument("--loss", choices=("classify", "q"), default="classify")
    parser.add_argument("--headings", type=int, default=16)
    parser.add_argument("--teacher-horizon", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--steps-per-round", type=int, default=100)
    parser.add_argument("--grad-steps", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0, help="training seed (torch, numpy, the worlds)")
    parser.add_argument("--domains", default="agile,crowd,dynamic")
    parser.add_argument("--eval-seeds", default="0")
    parser.add_argument("--problems", type=int, default=50)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--save", type=Path, default=None, help="write the student's weights (torch.save)")
    parser.add_argument(
        "--load", type=Path, default=None,
        help="evaluate a student written by --save (its observation, loss, headings) instead of training",
    )  # fmt: skip
    args = parser.parse_args()
    saved = None
    if args.load is not None:
        saved = th.load(args.load, weights_only=False)
        for key in (
            "train_domain",
            "obs",
            "loss",
            "headings",
            "teacher_horizon",
            "rounds",
            "grad_steps",
            "seed",
        ):
            setattr(args, key, saved["args"][key])
    th.set_num_threads(1)
    th.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    H = args.headings
    angle = 2 * np.pi * np.arange(H) / H
    headings = np.stack([np.cos(angle), np.sin(angle)], -1)
    target_index = (2, 3) if args.obs == "relative" else (6, 7)  # (dx_t, dy_t): observation.py

    venv = make_vec_env(
        domain(args.train_domain, args.obs), n_envs=WORLDS, seed=1000 + args.seed, monitor=False
    )
    obs = venv.reset()
    if args.obs == "sets":
        net: th.nn.Module = EntityChoiceNet(H + 1)
    else:
        net = th.nn.Sequential(
            th.nn.Linear(obs.shape[1], 256),
            th.nn.Tanh(),
            th.nn.Linear(256, 256),
            th.nn.Tanh(),
            th.nn.Linear(256, H + 1),
        )
    student = Student(net, headings, target_index)
    optimizer = th.optim.Adam(net.parameters(), lr=1e-3)
    data_obs, data_choice, data_scores, recalls = [], [], [], []
    if saved is not None:
        net.load_state_dict(saved["state_dict"])
    start = time.perf_counter()
    for r in range(args.rounds if saved is None else 0):
        for _ in range(args.steps_per_round):
            candidates = np.concatenate(
                [baseline_actions(venv.world.state)[:, :1], np.broadcast_to(headings, (WORLDS, H, 2))], 1
            )
            if args.teacher_horizon > 1:
                scores = venv.score_actions(candidates, horizon=args.teacher_horizon, gamma=0.97)
            else:
                scores = venv.score_actions(candidates)
            choice = np.argmax(scores, axis=1)
            data_obs.append(obs.copy())
            data_choice.append(choice)
            data_scores.append(scores.astype(np.float32))
            follow = rng.random(WORLDS) < 0.5**r
            played = np.where(follow, choice, student.choose(obs))
            obs, _, _, _ = venv.step(candidates[np.arange(WORLDS), played])
        X = th.as_tensor(np.concatenate(data_obs))
        Y = th.as_tensor(np.concatenate(data_choice))
        S = th.as_tensor(np.concatenate(data_scores))
        # The round's new labels, before the student has trained on them.
        new = slice(len(X) - WORLDS * args.steps_per_round, len(X))
        with th.no_grad():
            predicted = net(X[new]).argmax(1)
        y = Y[new]
        recall = ((predicted == y) & (y > 0)).sum().item() / max(1, (y > 0).sum().item())
        for _ in range(args.grad_steps):
            i = th.as_tensor(rng.integers(len(X), size=1024))
            out = net(X[i])
            if args.loss == "q":
                loss = ((out - S[i]) ** 2).mean()
            else:
                loss = th.nn.functional.cross_entropy(out, Y[i])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        teacher_turns, student_turns = (y > 0).float().mean(), (predicted > 0).float().mean()
        print(
            f"round {r}: {len(X)} labels; on the new ones, before training on them: the teacher turns "
            f"off the straight line {teacher_turns:.3f}, the student {student_turns:.3f}, "
            f"the same turn {recall:.3f}; loss {loss.item():.3f}, {time.perf_counter() - start:.0f} s",
            flush=True,
        )
        recalls.append(recall)
    train_s = time.perf_counter() - start if saved is None else saved.get("train_s", float("nan"))
    if args.save is not None:
        args.save.parent.mkdir(parents=True, exist_ok=True)
        th.save({"state_dict": net.state_dict(), "args": vars(args), "train_s": train_s}, args.save)
    seeds = [int(s) for s in args.eval_seeds.split(",")]
    rows = []
    for name in args.domains.split(","):
        config = domain(name, args.obs)
        episodes = pd.concat(
            [
                evaluate(TargetToTargetPolicy(), config, seeds=seeds, problems=args.problems).assign(
                    policy="baseline"
                ),
                evaluate(student, config, seeds=seeds, problems=args.problems).assign(policy="student"),
            ]
        )
        d = describe(paired_differences(episodes, "student", "baseline").score)
        rows.append(
            dict(
                domain=name, train_domain=args.train_domain, obs=args.obs, loss=args.loss, headings=H,
                teacher_horizon=args.teacher_horizon,
                rounds=args.rounds, grad_steps=args.grad_steps, seed=args.seed, train_s=round(train_s, 1),
                minus_baseline=round(d["mean"], 2), ci95_low=round(d["ci95_low"], 2),
                ci95_high=round(d["ci95_high"], 2),
                last_round_turn_recall=round(recalls[-1], 3) if recalls else None,
            )
        )  # fmt: skip
        print(rows[-1], flush=True)
    if args.out is not None:
        write_csv(pd.DataFrame(rows), args.out)


if __name__ == "__main__":
    main()
