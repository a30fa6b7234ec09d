"""score_branches (one shared roll of the world) against stepping a copy of every world per branch."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sb3_robosoccer.envs.core import score_controlled, score_copies
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.world import BranchRoll, World, check_branches, score_branches, transition

DOMAINS = ["simple", "dynamic", "large", "agile", "crowd", "agile_partial"]
BRANCHES = [(2, "hold", 1), (4, "baseline", 2), (6, "baseline", 1), (3, "hold", 3)]


def _world(domain: str, reward: str, delay: int | None, seed: int) -> World:
    """A world of 24 problems some steps in, with states near every end a branch can meet:
    agents on their last target or done, agent 0 within reach of its target, and the
    episode's last steps."""
    rng = np.random.default_rng(seed)
    mode, _, progress = reward.partition("-")  # "score-route": the score reward along the route
    config = load_domain(domain).replace(reward={"mode": mode, "progress": progress or "target"})
    if delay is not None:
        config = config.replace(obstacle_delay=delay)
    world = World(config)
    world.reset(seed, np.arange(24))
    for _ in range(int(rng.integers(1, 20))):
        noise = rng.normal(0, 0.5, (24, config.n_agents, 2))
        world.state, _, _ = transition(config, world.state, baseline_actions(world.state) + noise)
    state = world.state
    M = state.agent_targets.shape[-1]
    progress = state.agent_progress.copy()
    progress[::3] = M - 1  # every agent on its last target
    progress[1::5, 1:] = M  # teammates done
    progress[2::7] = M  # all done but agent 0 ...
    progress[2::7, 0] = M - 1  # ... which is on its last target
    t = state.t.copy()
    t[::4] = config.horizon - 2
    pos = state.agent_pos.copy()
    near = np.arange(0, 24, 2)  # agent 0 a third of a step from its current target
    rows = np.arange(24)
    target = state.target_pos[rows, state.agent_targets[rows, 0, np.minimum(progress[:, 0], M - 1)]]
    pos[near, 0] = target[near] + state.agent_speed[near, 0, None] / 3
    world.state = dataclasses.replace(state, agent_progress=progress, t=t, agent_pos=pos)
    return world


@pytest.mark.parametrize("domain", DOMAINS)
@pytest.mark.parametrize("reward", ["score", "paper", "score-route"])
def test_the_shared_roll_gives_the_copies_numbers_bit_for_bit(domain, reward):
    for delay, seed in [(None, 1), (0, 2), (1, 3), (5, 4)]:
        world = _world(domain, reward, delay, seed)
        candidates = np.random.default_rng(seed).normal(0, 1, (24, 5, 2))
        for horizon, continuation, hold in BRANCHES:
            full = score_copies(world, candidates, horizon, 0.9, continuation, hold)
            fast = score_branches(world.config, world.state, candidates, horizon, 0.9, continuation, hold)
            where = f"delay {delay}, {horizon} {continuation} {hold}"
            np.testing.assert_array_equal(fast, full, err_msg=where)


def test_the_branches_meet_the_ends_they_are_built_for():
    """The states of the test above include branches that end early (so the bit-for-bit
    match covers finishing, truncation and a finished agent's stopped chasers)."""
    world = _world("agile", "score", None, 1)
    candidates = np.random.default_rng(1).normal(0, 1, (24, 5, 2))
    state = world.state.repeat(5)
    joint = baseline_actions(state)
    joint[:, 0] = candidates.reshape(-1, 2)
    _, events, _ = transition(world.config, state, joint, observed=slice(0, 1))
    assert events.reached[:, 0].any() and events.truncated.sum() == 0
    ends = np.zeros(24 * 5, dtype=bool)
    for _ in range(3):
        state, events, _ = transition(world.config, state, baseline_actions(state), observed=slice(0, 1))
        ends |= events.terminated | events.truncated
    assert ends.any() and not ends.all()


def test_score_controlled_takes_the_shared_roll_and_steps_copies_for_a_policy(monkeypatch):
    from sb3_robosoccer.envs import core

    world = _world("dynamic", "score", None, 5)
    candidates = np.random.default_rng(5).normal(0, 1, (24, 3, 2))
    called = []
    monkeypatch.setattr(core, "score_copies", lambda *a, **k: called.append(a) or np.zeros((24, 3)))
    score_controlled(world, candidates, 3, 0.9, "baseline", 1)
    assert not called
    score_controlled(world, candidates, 3, 0.9, lambda obs: np.zeros((len(obs), 2)), 1)
    assert len(called) == 1


def test_score_branches_refuses_what_it_cannot_share():
    world = World(load_domain("dynamic").replace(obstacle_control="external"))
    world.reset(0, np.arange(2))
    with pytest.raises(ValueError, match="external opponents"):
        score_branches(world.config, world.state, np.zeros((2, 3, 2)), 3)
    world = World("dynamic")
    world.reset(0, np.arange(2))
    for kwargs, match in [
        (dict(horizon=0), "horizon"),
        (dict(horizon=3, continuation="policy"), "continuation"),
        (dict(horizon=3, hold=4), "hold"),
    ]:
        with pytest.raises(ValueError, match=match):
            score_branches(world.config, world.state, np.zeros((2, 3, 2)), **kwargs)
    with pytest.raises(ValueError, match="shape"):
        score_branches(world.config, world.state, np.zeros((3, 3, 2)), 3)
    with pytest.raises(ValueError, match="finite"):
        score_branches(world.config, world.state, np.full((2, 3, 2), np.nan), 3)


def _step(world: World, candidates: np.ndarray) -> None:
    """One step of the world as a VecEnv takes it: agent 0 plays its first candidate,
    its teammates the straight line."""
    joint = baseline_actions(world.state)
    joint[:, 0] = candidates[:, 0]
    world.step(joint)


@pytest.mark.parametrize("domain", DOMAINS)
def test_a_kept_roll_gives_a_fresh_rolls_numbers_decision_after_decision(domain):
    """Through replaced worlds, a state edited in place, finished agents and truncation."""
    for (delay, seed), horizon in zip([(None, 1), (1, 2), (3, 3), (5, 4)], [4, 2, 6, 3], strict=True):
        world = _world(domain, "paper", delay, seed)
        rng = np.random.default_rng(seed)
        for decision in range(8):
            candidates = rng.normal(0, 1, (24, 5, 2))
            kept = score_branches(world.config, world.state, candidates, horizon, 0.9, "baseline", 1,
                                  roll=world.branch_roll(horizon))  # fmt: skip
            fresh = score_branches(world.config, world.state, candidates, horizon, 0.9, "baseline", 1)
            np.testing.assert_array_equal(kept, fresh, err_msg=f"delay {delay}, decision {decision}")
            _step(world, candidates)
            if decision == 2:
                world.put(np.arange(0, 24, 5), world.make_state(np.full(5, 9), np.arange(5)))
            if decision == 4:
                world.state.obstacle_pos[1::4] += 0.01
                world.state.agent_pos[2::4, 1:] -= 0.01


def test_the_kept_roll_is_what_the_next_call_reads():
    """Spoil the kept steps and the next call's numbers change (it did not roll them
    again); a state set from outside drops the roll."""
    world = _world("agile", "paper", None, 1)
    assert world.config.obstacle_delay == 3
    candidates = np.random.default_rng(1).normal(0, 1, (24, 5, 2))
    roll = world.branch_roll(4)
    assert roll.steps == 3
    score_branches(world.config, world.state, candidates, 4, 0.9, "hold", 1, roll=roll)
    _step(world, candidates)
    fresh = score_branches(world.config, world.state, candidates, 4, 0.9, "hold", 1)
    opponents = roll.arrays[5]
    opponents[:, 1:] += 0.3
    spoiled = score_branches(world.config, world.state, candidates, 4, 0.9, "hold", 1, roll=roll)
    assert (spoiled != fresh).any()
    opponents[:, 1:] -= 0.3
    assert world.branch_roll(4) is roll
    world.state = world.state.copy()
    assert world.branch_roll(4) is not roll
    for other, match in [
        (BranchRoll(world.config, 3, 4, 4), "roll is for 3 worlds"),
        (BranchRoll(load_domain("crowd"), 24, 4, 4), "of domain 'crowd'"),
        (world.branch_roll(4), "over 4 steps"),
    ]:
        with pytest.raises(ValueError, match=match):
            score_branches(world.config, world.state, candidates, 3, roll=other)


def test_training_with_the_kept_roll_trains_the_same_weights(monkeypatch):
    """BatchMeanREINFORCE with 6-step held branches (3 steps kept) on the native VecEnv, through
    episode ends and resets: the same weights as with a fresh roll at every decision."""
    import torch as th

    from sb3_robosoccer.envs.vec_env import make_vec_env
    from sb3_robosoccer.reinforce import BatchMeanREINFORCE

    config = load_domain("agile").replace(horizon=12, observation={"mode": "relative"})

    def trained() -> dict[str, th.Tensor]:
        env = make_vec_env(config, n_envs=8, seed=3, monitor=False)
        model = BatchMeanREINFORCE(
            "MlpPolicy", env, n_steps=8, n_action_samples=4, branch_horizon=6, seed=0, device="cpu"
        )
        model.learn(8 * 8 * 4)  # 32 decisions per world: episodes of 12 steps end and reset
        return {k: v.clone() for k, v in model.policy.state_dict().items()}

    kept = trained()
    monkeypatch.setattr(World, "branch_roll", lambda self, horizon: None)
    fresh = trained()
    assert kept.keys() == fresh.keys()
    for name in kept:
        assert th.equal(kept[name], fresh[name]), name


@pytest.mark.parametrize(
    ("horizon", "continuation", "hold"), [(0, "hold", 1), (4, "policy", 1), (4, "hold", 0), (2, "hold", 3)]
)
def test_branch_arguments_out_of_range_are_named(horizon, continuation, hold):
    with pytest.raises(
        ValueError, match=rf"continuation hold or baseline .* got {horizon}, '{continuation}', {hold}"
    ):
        check_branches(horizon, continuation, hold)
    check_branches(4, "baseline", 2)
    check_branches(4, print, 2, policies=True)  # a callable continues where policies may
    with pytest.raises(ValueError, match="continuation hold, baseline or a policy"):
        check_branches(4, "policy", 2, policies=True)
