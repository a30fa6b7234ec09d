"""How much of the branch learner's signal can the heading policy learn from its observation?

Collects states of a domain (agile by default; mostly the best branch played, 30% a
random move) on a tuning seed, scores every one of the 17 moves over h = 4 steps as
``configs/train/heading_reinforce.yaml`` does (held 2 steps, then straight), and fits a
fresh ``HeadingChoicePolicy`` by cross-entropy to ``softmax(A / 0.2)`` of the
normalised batch-mean advantages (minibatches of 1024). Prints, on held-out states of
another seed, how often the straight line is the best branch, and the regret (the best
branch's return minus the chosen move's) of the straight line and of the fitted policy;
at the end, both on the fitted states, and on the held-out ones by the gap to the
nearest opponent or teammate (under 2 step lengths, 2 to 5, farther).

    python studies/branch_fit.py [--steps 3000] [--train-seed 1] [--test-seed 2]
        [--domain agile] [--progress target] [--collision-penalty 1] [--network plain]
        [--net-arch 128,128] [--lookahead 4] [--model runs/tune/route/model.zip]
        [--mark-chasers] [--worlds 512] [--weights spread] [--lr 0.001] [--context]
        [--save runs/fit/model.zip --template runs/tune/ctx/model.zip] [--loss regression]

``--network embedded`` fits the embedded model's network (the shipped learner's:
``clearance``, ``progress``, ``pooling: maxsum``, 48 x 48) instead of the plain one;
``--progress`` and ``--collision-penalty`` are the score reward's (``reward.progress``,
``reward.collision_penalty``); ``--net-arch`` replaces the network's per-entity layers,
``--lookahead`` sets its ``lookahead`` (every move's least predicted gap over that many
steps, constant velocity and chasing, as inputs). ``--model PATH`` (repeatable) also
prints a trained heading policy's regret on the held-out states. ``--mark-chasers`` is an
oracle: every opponent that chases agent 0 has its ``opponent`` flag set to 2 in the
states fitted and held out, information the observation does not give, to measure how
much of the regret it would remove. ``--worlds`` sets how many worlds' first 40
decisions are fitted (512: 20,480 states). ``--weights spread`` weighs each state's
cross-entropy by the standard deviation of its 17 returns (over their mean): the states
where the choice costs more count more, as in the regret, rather than every state alike.
``--lr`` is Adam's learning rate (the shipped learner's, 0.001, by default).
``--loss regression`` fits the logits, centred per state, to ``A / 0.2`` by squared error
(every move's advantage, not only the best moves' share of the softmax): the same
policy at the optimum, a different use of a network that cannot fit every state.
``--context`` gives the network its pooled context between the entities
(``HeadingChoicePolicy(context=True)``). ``--save PATH --template MODEL`` writes the
fitted policy as a model file that ``robosoccer quality`` evaluates: MODEL's file (a
trained heading policy of the same network, whose observation settings it keeps) with
the fitted weights.

Not a test. The returns play out the opponents' actual heading noise, which the
observation does not show: the regret left after fitting bounds what any learner of
this policy can take from the signal.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch as th
from stable_baselines3.common.utils import obs_as_tensor

from sb3_robosoccer.agents.models import ROLLOUT_STATE, load_model
from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.envs.vec_env import make_vec_env
from sb3_robosoccer.policies import HeadingChoicePolicy
from sb3_robosoccer.policies.choice import OBSTACLE_KINDS, SLOT_MASK
from sb3_robosoccer.reinforce.buffers import batch_mean_advantages
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT, MOTION_CHASE, MOTION_INTERCEPT

NETWORKS = {
    "plain": {"headings": 16, "net_arch": [64, 64], "own_arch": [64]},
    "embedded": {
        "headings": 16,
        "net_arch": [48, 48],
        "own_arch": [64],
        "pooling": "maxsum",
        "clearance": True,
        "progress": True,
    },
}
BRANCHES = dict(horizon=4, gamma=0.95, continuation="baseline", hold=2)


def mark_chasers(obs: np.ndarray, state, length: float) -> np.ndarray:
    """``obs`` (agent 0's, ``entities``) with the ``opponent`` flag of every opponent
    that chases or intercepts agent 0 set to 2: what the observation does not say."""
    slots = obs[:, ENTITY_OWN:].reshape(len(obs), -1, ENTITY_SLOT)
    offsets = (state.obstacle_pos - state.agent_pos[:, :1]) * (2.0 / length)  # the slots' scale
    nearest = np.linalg.norm(slots[:, :, None, :2] - offsets[:, None], axis=-1).argmin(-1)
    kind = np.take_along_axis(state.obstacle_kind, nearest, 1)
    chases = np.take_along_axis(state.obstacle_chases, nearest, 1)
    mine = ((kind == MOTION_CHASE) | (kind == MOTION_INTERCEPT)) & (chases == 0)
    out = obs.copy()
    opponent = out[:, ENTITY_OWN + OBSTACLE_KINDS[0] :: ENTITY_SLOT]  # (n, S), a view of out
    opponent[(opponent > 0.5) & mine] = 2.0
    return out


def collect(config, policy: HeadingChoicePolicy, seed: int, n_envs: int, steps: int, marked: bool = False):
    """(observations, branch returns) of ``steps`` decisions of ``n_envs`` worlds;
    ``marked``: the observations with agent 0's chasers marked (:func:`mark_chasers`)."""
    env = make_vec_env(config, n_envs=n_envs, seed=seed, monitor=False)
    rng = np.random.default_rng(seed)
    obs, observations, returns = env.reset(), [], []
    for _ in range(steps):
        with th.no_grad():
            moves = policy.moves(obs_as_tensor(obs, "cpu")).numpy()
        scores = env.score_actions(moves, **BRANCHES)
        observations.append(mark_chasers(obs, env.world.state, config.field.length) if marked else obs.copy())
        returns.append(scores)
        pick = np.where(rng.random(n_envs) < 0.7, scores.argmax(-1), rng.integers(0, moves.shape[1], n_envs))
        obs, _, _, _ = env.step(moves[np.arange(n_envs), pick])
    return np.concatenate(observations), np.concatenate(returns)


def regret(returns: np.ndarray, chosen: np.ndarray) -> float:
    return float((returns.max(-1) - returns[np.arange(len(chosen)), chosen]).mean())


#: The bins of the nearest opponent's or teammate's gap, in the agent's step lengths.
GAP_BINS = (0.0, 2.0, 5.0, np.inf)


def nearest_gap(obs: np.ndarray) -> np.ndarray:
    """(n,) the gap to the nearest opponent or teammate in view, in the agent's step lengths."""
    slots = obs[:, ENTITY_OWN:].reshape(len(obs), -1, ENTITY_SLOT)
    kind = slots[..., OBSTACLE_KINDS[0]] + slots[..., OBSTACLE_KINDS[1]]  # as the shield's
    collides = (slots[..., SLOT_MASK] > 0.5) & (kind > 0.5)
    return np.where(collides, slots[..., 3], np.inf).min(1) / obs[:, 2]


def regret_by_gap(obs: np.ndarray, returns: np.ndarray, chosen: np.ndarray) -> None:
    """Where the regret lies: the straight line's and the policy's, by the nearest gap."""
    gap, straight = nearest_gap(obs), np.zeros(len(obs), dtype=np.int64)
    total = regret(returns, straight) * len(obs)
    for low, high in zip(GAP_BINS[:-1], GAP_BINS[1:], strict=True):
        inside = (gap >= low) & (gap < high) if low > 0 else gap < high
        if not inside.any():
            continue
        r_straight = regret(returns[inside], straight[inside])
        print(
            f"held out, nearest gap {low:g} to {high:g} steps: {inside.mean():.0%} of the states, "
            f"{r_straight * inside.sum() / total:.0%} of the straight line's regret; "
            f"regret of the straight line {r_straight:.3f}, of the fitted policy "
            f"{regret(returns[inside], chosen[inside]):.3f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3000, help="minibatches of the fit")
    parser.add_argument("--train-seed", type=int, default=1)
    parser.add_argument("--test-seed", type=int, default=2)
    parser.add_argument("--worlds", type=int, default=512, help="worlds whose 40 decisions are fitted")
    parser.add_argument("--domain", default="agile")
    parser.add_argument("--progress", default="target", choices=["target", "route"])
    parser.add_argument("--collision-penalty", type=float, default=1.0)
    parser.add_argument("--network", default="plain", choices=sorted(NETWORKS))
    parser.add_argument("--net-arch", default=None, help="per-entity layer widths, e.g. 128,128")
    parser.add_argument("--lookahead", type=int, default=None, help="the network's lookahead (steps)")
    parser.add_argument("--context", action="store_true", help="the network's pooled context (context=True)")
    parser.add_argument("--mark-chasers", action="store_true", help="mark agent 0's chasers (an oracle)")
    parser.add_argument("--lr", type=float, default=1e-3, help="Adam's learning rate")
    parser.add_argument("--weights", default="none", choices=["none", "spread"], help="per-state weights")
    parser.add_argument(
        "--loss", default="softmax", choices=["softmax", "regression"], help="the fit's loss (docstring)"
    )
    parser.add_argument("--model", action="append", default=[], help="a trained heading policy to score too")
    parser.add_argument("--save", default=None, help="save the fitted policy as a model file")
    parser.add_argument("--template", default=None, help="a trained model of the same network, for --save")
    args = parser.parse_args()
    if (args.save is None) != (args.template is None):
        parser.error("--save and --template go together")
    th.set_num_threads(1)
    th.manual_seed(0)
    reward = {"mode": "score", "progress": args.progress, "collision_penalty": args.collision_penalty}
    config = load_domain(args.domain).replace(observation={"mode": "entities"}, reward=reward)
    env = make_vec_env(config, n_envs=1, seed=0, monitor=False)
    network = dict(NETWORKS[args.network])
    if args.net_arch:
        network["net_arch"] = [int(width) for width in args.net_arch.split(",")]
    if args.lookahead is not None:
        network["lookahead"] = args.lookahead
    if args.context:
        network["context"] = True
    policy = HeadingChoicePolicy(env.observation_space, env.action_space, lambda _: 1e-3, **network)
    marked = args.mark_chasers
    train_obs, train_returns = collect(config, policy, args.train_seed, args.worlds, 40, marked)
    test_obs, test_returns = collect(config, policy, args.test_seed, 256, 40, marked)
    scaled = th.as_tensor(batch_mean_advantages(train_returns, True)).float() / 0.2
    target = th.softmax(scaled, 1)
    spread = th.as_tensor(train_returns.std(-1)).float()
    weight = spread / spread.mean() if args.weights == "spread" else th.ones(len(spread))
    x, x_test = th.as_tensor(train_obs).float(), th.as_tensor(test_obs).float()
    optimizer = th.optim.Adam(policy.parameters(), lr=args.lr)
    straight = np.zeros(len(test_obs), dtype=np.int64)
    print(f"states: {len(x)} to fit, {len(x_test)} held out")
    print(f"held out: the straight line is the best branch in {(test_returns.argmax(-1) == 0).mean():.0%}")
    print(f"held out: regret of the straight line {regret(test_returns, straight):.3f}")
    for step in range(args.steps + 1):
        batch = th.randint(0, len(x), (1024,))
        logits = policy.logits(x[batch])
        if args.loss == "regression":  # the centred logits to A / 0.2: the same softmax at the optimum
            centred = logits - logits.mean(-1, keepdim=True)
            loss = (weight[batch] * ((centred - scaled[batch]) ** 2).mean(-1)).mean()
        else:
            loss = -(weight[batch] * (target[batch] * th.log_softmax(logits, -1)).sum(-1)).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if step % 500 == 0:
            with th.no_grad():
                chosen = policy.logits(x_test).argmax(-1).numpy()
            held_out = regret(test_returns, chosen)
            print(f"minibatch {step:>5}: loss {loss.item():.3f}, held-out regret {held_out:.3f}")
    with th.no_grad():  # on the states it was fitted to: what the network holds at all
        fitted = policy.logits(x).argmax(-1).numpy()  # in blocks (HeadingChoicePolicy.logits)
    straight_fitted = regret(train_returns, np.zeros(len(x), dtype=np.int64))
    print(
        f"fitted states: regret of the straight line {straight_fitted:.3f}, "
        f"of the fitted policy {regret(train_returns, fitted):.3f}"
    )
    regret_by_gap(test_obs, test_returns, chosen)
    for path in args.model:  # a trained policy's deterministic moves (its shield, if any, off)
        with th.no_grad():
            moves = load_model(path).policy.logits(x_test).argmax(-1).numpy()
        print(f"held out: regret of {path} {regret(test_returns, moves):.3f}")
    if args.save:  # the template's model file (its observation and acting settings), these weights
        model = load_model(args.template)
        try:
            model.policy.load_state_dict(policy.state_dict())
        except RuntimeError:
            raise SystemExit(f"--template {args.template}: not a model of the fitted network") from None
        with atomic_path(args.save) as tmp:
            model.save(tmp, exclude=ROLLOUT_STATE)


if __name__ == "__main__":
    main()
