"""The MPC reference planner: actions, determinism, memory, that it plans with the world's
own transition, that it is no worse than the baseline, and its options (the CLI:
``test_cli_planners.py``)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_state, rollout

from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.runner import evaluate, evaluate_state
from sb3_robosoccer.planners import make_planner, planner_options
from sb3_robosoccer.planners.mpc import MPCPolicy, hash_uniform, remaining_route
from sb3_robosoccer.sim import world as world_module
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy, baseline_actions
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.world import World

SMALL = dict(candidates=6, horizon=6, hold=3)


def test_actions_have_the_team_shape_and_are_finite():
    actions = rollout(MPCPolicy("dynamic", **SMALL), "dynamic", [0, 1], steps=5)
    assert actions.shape == (5, 2, 3, 2)
    assert np.isfinite(actions).all()
    assert (np.hypot(actions[..., 0], actions[..., 1]) <= 1.0 + 1e-12).all()


def test_deterministic_for_a_seed_and_independent_of_the_batch():
    a = rollout(MPCPolicy("dynamic", **SMALL, seed=3), "dynamic", [0, 1])
    b = rollout(MPCPolicy("dynamic", **SMALL, seed=3), "dynamic", [0, 1])
    np.testing.assert_array_equal(a, b)
    alone = rollout(MPCPolicy("dynamic", **SMALL, seed=3), "dynamic", [1])
    np.testing.assert_allclose(a[:, 1], alone[:, 0], atol=1e-12)
    other = rollout(MPCPolicy("dynamic", **SMALL, seed=4), "dynamic", [0, 1])
    assert not np.array_equal(a, other)  # the seed moves the headings


def test_repeated_calls_agree_and_the_memory_follows_the_problem():
    world = World("dynamic")
    world.reset(5, [0, 1])
    policy = MPCPolicy("dynamic", **SMALL, commit=3)
    for _ in range(4):
        world.step(policy(None, world.state))
    np.testing.assert_array_equal(policy(None, world.state), policy(None, world.state))
    fresh = MPCPolicy("dynamic", **SMALL, commit=3)
    other = world.state.copy()
    other.problem[:] = 7  # another problem: plans of the old one are not reused
    np.testing.assert_array_equal(policy(None, other), fresh(None, other))


def test_done_agents_get_zero_actions():
    state = build_state([[2.0, 3.0], [4.0, 3.0]], [[7.0, 3.0]], progress=[1, 0])
    policy = MPCPolicy("simple", **SMALL)
    actions = policy(None, state)
    assert actions.shape == (1, 2, 2)
    np.testing.assert_array_equal(actions[0, 0], [0.0, 0.0])
    assert np.hypot(*actions[0, 1]) == pytest.approx(1.0)
    assert policy.decisions == 1 and policy.plans == 1  # only the agent in play plans


def test_it_plans_with_the_worlds_transition(monkeypatch):
    # A static disc between agent and target: the straight line collides, the MPC's
    # rollouts (the world's own step) see it and go around from the first steps on.
    state = build_state([[1.0, 3.0]], [[5.0, 3.0]], obstacle_pos=[[2.5, 3.0]], obstacle_radius=[0.4])
    domain = load_domain("simple").replace(n_targets=1, n_obstacles=1)
    assert evaluate_state(TargetToTargetPolicy(), domain, state).iloc[0].collisions > 0
    calls = []
    real = world_module.transition

    def counting(config, s, actions, observed=slice(None)):
        calls.append((s.n_worlds, observed))
        return real(config, s, actions, observed)

    monkeypatch.setattr("sb3_robosoccer.planners.mpc.transition", counting)
    policy = MPCPolicy(domain, candidates=8, horizon=12, hold=4)
    first = policy(None, state)
    assert len(calls) == 12 and all(n == 8 and obs == slice(0, 0) for n, obs in calls)  # one per step
    assert abs(first[0, 0, 1]) > 0.1  # not straight at the target
    row = evaluate_state(policy, domain, state).iloc[0]
    assert row.collisions == 0 and row.targets_reached == 1 and row.min_clearance >= 0


def test_no_worse_than_the_baseline_in_the_dynamic_domain():
    mpc = evaluate(MPCPolicy("dynamic", candidates=8, horizon=10), "dynamic", seeds=(5,), problems=3)
    base = evaluate(TargetToTargetPolicy(), "dynamic", seeds=(5,), problems=3)
    assert mpc.score.sum() >= base.score.sum()
    assert (mpc.policy == "mpc").all() and (mpc.decision_ms > 0).all()


def test_hold_is_cut_to_the_horizon():
    assert MPCPolicy("simple", horizon=3).hold == 3


def test_commit_replans_every_few_steps_and_cem_runs():
    policy = MPCPolicy("dynamic", **SMALL, commit=3, cem_iterations=1)
    rollout(policy, "dynamic", [0], steps=6)
    assert policy.decisions == 18 and policy.plans == 6  # 3 agents, replanning at steps 0 and 3
    assert policy.world_steps == 6 * 2 * 6 * 6  # plans x rounds x candidates x horizon


def test_remaining_route_follows_the_targets_in_order():
    state = build_state([[1.0, 1.0]], [[4.0, 1.0], [4.0, 5.0], [1.0, 5.0]], agent_targets=[[0, 1, 2]])
    assert remaining_route(state, np.array([0]))[0] == pytest.approx(3.0 + 4.0 + 3.0)
    state.agent_progress[:] = 2
    assert remaining_route(state, np.array([0]))[0] == pytest.approx(np.hypot(0.0, 4.0))
    state.agent_progress[:] = 3
    assert remaining_route(state, np.array([0]))[0] == 0.0


def test_hash_uniform_is_a_fixed_function_in_the_unit_interval():
    u = hash_uniform(1, np.arange(1000), 7)
    assert ((u >= 0) & (u < 1)).all() and 0.45 < u.mean() < 0.55
    np.testing.assert_array_equal(u, hash_uniform(1, np.arange(1000), 7))
    assert not np.array_equal(u, hash_uniform(2, np.arange(1000), 7))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(candidates=2), "candidates"),
        (dict(horizon=0), "horizon"),
        (dict(hold=0), "hold"),
        (dict(horizon=5, commit=6), "commit"),
        (dict(rollout="stop"), "rollout"),
        (dict(cem_iterations=-1), "cem_iterations"),
        (dict(elite_fraction=0.0), "elite_fraction"),
        (dict(gamma=1.5), "gamma"),
        (dict(terminal_weight=-1.0), "terminal_weight"),
        (dict(collision_weight=-1.0), "collision_weight"),
    ],
)
def test_parameters_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MPCPolicy("simple", **kwargs)


def test_planner_options_are_typed_by_the_signature():
    opts = planner_options("mpc", ["candidates=8", "gamma=0.9", "rollout=hold", "cem-iterations=1"])
    assert opts == dict(candidates=8, gamma=0.9, rollout="hold", cem_iterations=1)
    assert planner_options("orca", ["avoid_targets=false", "chasers=ignore"]) == dict(
        avoid_targets=False, chasers="ignore"
    )
    policy = make_planner("mpc", "simple", seed=2, **opts)
    assert policy.candidates == 8 and policy.seed == 2 and policy.rollout == "hold"
    for items, match in [
        (["horizon"], "expected key=value"),
        (["depth=3"], "unknown planner option 'depth' for mpc: expected one of candidates, horizon"),
        (["horizon=ten"], "expected an integer"),
        (["gamma=x"], "expected a number"),
        (["rollout=stop"], "expected one of baseline, hold"),
        (["seed=3"], "--planner-seed"),
        (["horizon=3", "horizon=4"], "twice"),
    ]:
        with pytest.raises(ValueError, match=match):
            planner_options("mpc", items)


def test_make_policy_builds_the_mpc():
    policy, _, files = make_policy("mpc", None, "dynamic", planner_seed=4, planner_options={"horizon": 7})
    assert isinstance(policy, MPCPolicy) and policy.horizon == 7 and policy.seed == 4
    assert files["model_file"] == ""
    with pytest.raises(ValueError, match="planning time"):
        make_policy("mpc", None, "dynamic", planning_ms=5.0)


def test_collision_weight_prices_a_contact_in_the_rollouts():
    world = World(load_domain("dynamic"))
    world.reset(0, np.arange(4))
    for _ in range(30):  # the chasers catch up with some agents
        world.step(baseline_actions(world.state))
    K, H = 3, 4
    actions = np.random.default_rng(0).uniform(-1, 1, (4, K, H, 2))
    own, hold = np.ones((4, K, H), dtype=bool), np.full((4, K, 2), np.nan)
    rows, agent = np.arange(4), np.zeros(4, dtype=np.int64)
    scores = {
        w: MPCPolicy(
            "dynamic", candidates=K, horizon=H, gamma=1.0, terminal_weight=0.0, collision_weight=w
        )._rollouts(world.state, rows, agent, actions, own, hold)
        for w in (0.0, 1.0, 3.0)
    }
    contacts = scores[0.0] - scores[1.0]  # agent-steps in contact per rollout
    assert (contacts > 0).any() and (contacts >= 0).all()
    np.testing.assert_allclose(scores[0.0] - scores[3.0], 3.0 * contacts)
