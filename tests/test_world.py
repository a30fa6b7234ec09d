"""Geometry, events and rewards of the batched world against hand computations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import build_state, world_with

from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.world import World


def step1(world: World, *actions):
    return world.step(np.asarray(actions, dtype=float).reshape(1, -1, 2))


def test_radial_clip_keeps_direction_and_caps_length():
    world = world_with(build_state([[1.0, 1.0]], [[8.0, 5.0]], agent_speed=[0.2]))
    step1(world, [3.0, 4.0])  # |a| = 5: direction kept, length capped at v_a
    np.testing.assert_allclose(world.state.agent_pos[0, 0], [1.12, 1.16])
    step1(world, [0.3, 0.4])  # |a| = 0.5 < 1: not clipped, half a step
    np.testing.assert_allclose(world.state.agent_pos[0, 0], [1.18, 1.24])


def test_actions_outside_the_box_are_clipped_radially_not_per_component():
    world = world_with(build_state([[4.0, 3.0]], [[8.0, 5.0]], agent_speed=[0.2]))
    events = step1(world, [5.0, 0.5])
    moved = world.state.agent_pos[0, 0] - [4.0, 3.0]
    assert events.step_length[0, 0] == pytest.approx(0.2)
    assert moved[1] / moved[0] == pytest.approx(0.1)  # per-component clipping would give 1


def test_positions_are_clipped_to_the_field():
    world = world_with(build_state([[0.05, 5.95]], [[8.0, 3.0]], agent_speed=[0.2]))
    step1(world, [-1.0, 0.0])
    assert world.state.agent_pos[0, 0, 0] == 0.0
    step1(world, [0.0, 1.0])
    assert world.state.agent_pos[0, 0, 1] == 6.0


def test_reaching_switches_to_the_next_target():
    # r_t + r_a = 0.35: from 1.5 m away... one step of 0.2 ends 0.3 from target 0.
    state = build_state([[1.5, 1.0]], [[2.0, 1.0], [5.0, 1.0]], agent_radius=[0.1], agent_speed=[0.2])
    world = world_with(state)
    events = step1(world, [1.0, 0.0])
    assert events.reached[0, 0]
    assert world.state.agent_progress[0, 0] == 1
    assert world.state.current_target[0, 0] == 1


def test_at_most_one_target_per_step():
    # Targets 0 and 1 overlap: after one step the agent is within reach of both, but only
    # target 0 counts now; target 1 counts on the next step, even standing still.
    state = build_state([[1.5, 1.0]], [[2.0, 1.0], [2.02, 1.0]], agent_radius=[0.1], agent_speed=[0.2])
    world = world_with(state, n_targets=2)
    events = step1(world, [1.0, 0.0])
    assert events.reached[0, 0] and world.state.agent_progress[0, 0] == 1
    events = step1(world, [0.0, 0.0])
    assert events.reached[0, 0] and world.state.agent_progress[0, 0] == 2 and world.state.done[0, 0]


def test_the_one_target_per_step_rule_is_written_down():
    import sb3_robosoccer.envs.robosoccer_env as env_module
    import sb3_robosoccer.sim.world as world_module

    page = (Path(__file__).resolve().parents[1] / "docs" / "world.md").read_text(encoding="utf-8")
    for text in (world_module.__doc__, env_module.RoboSoccerEnv.__doc__, page):
        flat = " ".join(text.split())
        assert "at most one target per step" in flat and "counts on a later step" in flat


def test_reaching_needs_the_reach_radius():
    # 0.36 m from the target after the step: r_t + r_a = 0.35, not reached.
    world = world_with(build_state([[1.44, 1.0]], [[2.0, 1.0]], agent_radius=[0.1], agent_speed=[0.2]))
    events = step1(world, [1.0, 0.0])
    assert not events.reached[0, 0]
    assert world.state.agent_progress[0, 0] == 0


def test_only_the_current_target_is_reached():
    # The agent passes over target 1 while target 0 is current: nothing happens.
    state = build_state([[3.0, 3.0]], [[8.0, 3.0], [3.1, 3.0]], agent_targets=[[0, 1]])
    world = world_with(state)
    events = step1(world, [0.0, 0.0])
    assert not events.reached[0, 0]


def test_collision_with_an_obstacle_is_strict_overlap():
    # Agent r 0.125, obstacle r 0.125 (exact binary fractions): collision below 0.25 m.
    state = build_state(
        [[2.0, 3.0]],
        [[8.0, 5.0]],
        agent_radius=[0.125],
        agent_speed=[0.25],
        obstacle_pos=[[2.5, 3.0]],
        obstacle_radius=[0.125],
    )
    world = world_with(state, n_obstacles=1)
    events = step1(world, [1.0, 0.0])  # moves to 2.25: 0.25 away, just touching
    assert not events.collided[0, 0]
    assert events.clearance[0, 0] == 0.0
    events = step1(world, [0.5, 0.0])  # 2.375: 0.125 away
    assert events.collided[0, 0]
    assert events.clearance[0, 0] == pytest.approx(-0.125)


def test_collision_with_a_teammate():
    state = build_state(
        [[2.0, 3.0], [2.5, 3.0]], [[8.0, 5.0]], agent_radius=[0.1, 0.12], agent_speed=[0.2, 0.2]
    )
    world = world_with(state, n_agents=2, n_obstacles=0)
    events = step1(world, [1.0, 0.0], [0.0, 0.0])  # 0.3 apart < 0.22? no; clearance 0.08
    assert not events.collided.any()
    assert events.clearance[0] == pytest.approx([0.08, 0.08])
    events = step1(world, [0.0, 0.0], [-1.0, 0.0])  # 0.1 apart < 0.22
    assert events.collided[0].tolist() == [True, True]


def test_chasing_obstacle_moves_toward_the_agent_by_its_speed():
    state = build_state(
        [[1.0, 3.0]],
        [[8.0, 5.0]],
        agent_speed=[0.2],
        obstacle_pos=[[5.0, 3.0], [1.1, 3.0], [7.0, 1.0]],
        obstacle_radius=[0.2, 0.2, 0.2],
        obstacle_chases=[0, 0, -1],
    )
    world = world_with(state, n_obstacles=3, obstacle_motion="chase")
    step1(world, [0.0, 1.0])  # the agent moves up; chasers aim at where it was
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [4.8, 3.0])
    np.testing.assert_allclose(world.state.obstacle_pos[0, 1], [1.0, 3.0])  # never past it
    np.testing.assert_allclose(world.state.obstacle_pos[0, 2], [7.0, 1.0])  # static


def _g(gap, beta1=1.0, beta2=100.0):
    return beta1 * gap if gap >= 0 else beta2 * gap


def test_reward_is_eq1_with_the_pre_switch_target():
    # One agent reaches target 0 this step; target 1 is an obstacle entity (not current
    # before the switch), target 0 is not. After the move: p = (1.7, 1).
    state = build_state(
        [[1.5, 1.0]],
        [[2.0, 1.0], [1.7, 2.0]],
        agent_radius=[0.1],
        agent_speed=[0.2],
        obstacle_pos=[[1.7, 0.7]],
        obstacle_radius=[0.25],
    )
    world = world_with(state, n_obstacles=1, n_targets=2)
    events = step1(world, [1.0, 0.0])
    assert events.reached[0, 0]
    p = np.array([1.7, 1.0])
    expected = (
        -10 * np.linalg.norm(p - [2.0, 1.0])  # D(u, v) to the target current before the switch
        + _g(np.linalg.norm(p - [1.7, 0.7]) - (0.25 + 0.1))  # obstacle, penetrating: beta2
        + _g(np.linalg.norm(p - [1.7, 2.0]) - (0.25 + 0.1))  # the other target: beta1
    )
    assert events.reward[0, 0] == pytest.approx(expected)
    assert expected < -10 * 0.3  # the penetration term is active


def test_reward_sums_over_the_n_closest_only():
    state = build_state(
        [[4.0, 3.0]],
        [[8.0, 3.0]],
        obstacle_pos=[[4.0, 3.5], [4.0, 4.0], [4.0, 5.0]],
        obstacle_radius=[0.2, 0.2, 0.2],
    )
    world = world_with(state, n_obstacles=3, n_targets=1, observation={"n_closest": 2})
    events = step1(world, [0.0, 0.0])
    expected = -10 * 4.0 + _g(0.5 - 0.3) + _g(1.0 - 0.3)
    assert events.reward[0, 0] == pytest.approx(expected)


def test_reward_coefficients_are_configurable():
    state = build_state([[4.0, 3.0]], [[8.0, 3.0]], obstacle_pos=[[4.0, 3.2]], obstacle_radius=[0.2])
    world = world_with(state, n_obstacles=1, n_targets=1, reward={"alpha": 2.0, "beta2": 7.0})
    events = step1(world, [0.0, 0.0])
    assert events.reward[0, 0] == pytest.approx(-2.0 * 4.0 + 7.0 * (0.2 - 0.3))


def test_score_reward_mode():
    state = build_state([[1.5, 1.0]], [[2.0, 1.0], [8.0, 1.0]], agent_speed=[0.2])
    world = world_with(state, n_obstacles=0, n_targets=2, reward={"mode": "score"})
    events = step1(world, [1.0, 0.0])
    # +10 for the target, + one step of progress toward the pre-switch target.
    assert events.reward[0, 0] == pytest.approx(10.0 + 1.0)


def test_done_agent_leaves_play():
    # Agent 0 reaches its only target in step 1; a chaser of agent 0 then stands still,
    # agent 0 neither moves nor collides nor blocks agent 1.
    state = build_state(
        [[1.8, 1.0], [5.0, 3.0]],
        [[2.0, 1.0]],
        agent_speed=[0.2, 0.2],
        obstacle_pos=[[1.0, 1.0]],
        obstacle_radius=[0.2],
        obstacle_chases=[0],
        agent_targets=[[0], [0]],
    )
    world = world_with(state, n_agents=2, n_targets=1, n_obstacles=1, obstacle_motion="chase")
    events = step1(world, [0.0, 0.0], [0.0, 0.0])
    assert events.reached[0].tolist() == [True, False]
    assert world.state.done[0].tolist() == [True, False]
    before = world.get_state()
    # Agent 1 drives onto agent 0; the obstacle would reach agent 0 if it still chased.
    world.state.agent_pos[0, 1] = [1.85, 1.0]
    world.state.obstacle_pos[0, 0] = [1.7, 1.0]
    events = step1(world, [1.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(world.state.agent_pos[0, 0], before.agent_pos[0, 0])  # did not move
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [1.7, 1.0])  # stands still
    assert not events.collided[0, 0]  # agent 0 is out of play
    assert not events.in_play[0, 0]
    assert events.reward[0, 0] == 0.0


def test_episode_ends_terminated_or_truncated():
    world = World("simple")
    world.reset(10, np.arange(4))
    for _ in range(world.config.horizon):
        events = world.step(baseline_actions(world.state))
        assert not (events.terminated & events.truncated).any()
    assert (events.terminated | events.truncated).all()
    assert (world.state.t == world.config.horizon).all()


def test_nan_and_infinite_actions_are_rejected_and_leave_the_state_alone():
    world = World("simple")
    world.reset(10, [0])
    before = world.get_state()
    for bad in (np.nan, np.inf, -np.inf):
        with pytest.raises(ValueError, match="finite"):
            world.step(np.array([[[bad, 0.0]]]))
    np.testing.assert_array_equal(world.state.agent_pos, before.agent_pos)
    assert world.state.t[0] == 0


def test_wrong_action_shape_is_an_error():
    world = World("large")
    world.reset(10, [0, 1])
    with pytest.raises(ValueError, match="shape"):
        world.step(np.zeros((2, 1, 2)))


def test_score_actions_equals_committed_steps_and_commits_nothing():
    world = World("large")
    world.reset(11, [3, 4])
    rng = np.random.default_rng(0)
    for _ in range(5):  # move into the episode first
        world.step(baseline_actions(world.state))
    candidates = rng.uniform(-1.5, 1.5, size=(2, 6, 3, 2))
    before = world.get_state()
    scores = world.score_actions(candidates)
    np.testing.assert_array_equal(world.state.agent_pos, before.agent_pos)
    for k in range(6):
        world.set_state(before)
        events = world.step(candidates[:, k])
        np.testing.assert_allclose(scores[:, k], events.reward)


def test_state_copy_is_independent():
    world = World("dynamic")
    world.reset(10, [0])
    saved = world.get_state()
    world.step(baseline_actions(world.state))
    assert not np.array_equal(saved.agent_pos, world.state.agent_pos)
    world.set_state(saved)
    np.testing.assert_array_equal(saved.agent_pos, world.state.agent_pos)


def test_reset_worlds_replaces_only_the_given_worlds():
    world = World("simple")
    world.reset(10, [0, 1, 2])
    for _ in range(3):
        world.step(baseline_actions(world.state))
    world.reset_worlds(np.array([1]), np.array([10]), np.array([7]))
    fresh = World("simple")
    fresh.reset(10, [7])
    np.testing.assert_array_equal(world.state.agent_pos[1], fresh.state.agent_pos[0])
    assert world.state.t.tolist() == [3, 0, 3]


@pytest.mark.parametrize("domain", ["simple", "dynamic", "large", "agile", "crowd", "agile_partial"])
@pytest.mark.parametrize("reward", ["paper", "score", "score-route"])
def test_first_agent_scores_equal_k_full_steps(domain, reward):
    """score_first_agent moves the world once; K copies stepped in full give the same rewards."""
    from sb3_robosoccer.sim.baselines import baseline_actions
    from sb3_robosoccer.sim.domains import load_domain
    from sb3_robosoccer.sim.world import World, score_first_agent

    mode, _, progress = reward.partition("-")
    config = load_domain(domain).replace(reward={"mode": mode, "progress": progress or "target"})
    world = World(config)
    world.reset(3, np.arange(6))
    rng = np.random.default_rng(0)
    for _ in range(25):  # states along the way: chases, patrols, reached targets, done agents
        K = 5
        candidates = rng.normal(0, 1.2, (6, K, 2))
        candidates[:, 0] = baseline_actions(world.state)[:, 0]
        joint = np.repeat(baseline_actions(world.state)[:, None], K, axis=1)
        joint[:, :, 0] = candidates
        full = world.score_actions(joint, observed=slice(0, 1))[..., 0]
        fast = score_first_agent(config, world.state, candidates, baseline_actions(world.state))
        np.testing.assert_array_equal(fast, full)
        world.step(baseline_actions(world.state) + rng.normal(0, 0.3, (6, config.n_agents, 2)))


def test_first_agent_scores_check_their_inputs():
    from sb3_robosoccer.sim.world import World, score_first_agent

    world = World("dynamic")
    world.reset(0, np.arange(2))
    actions = np.zeros((2, world.config.n_agents, 2))
    with pytest.raises(ValueError, match="candidates must have shape"):
        score_first_agent(world.config, world.state, np.zeros((2, 2)), actions)
    with pytest.raises(ValueError, match="finite"):
        score_first_agent(world.config, world.state, np.full((2, 3, 2), np.nan), actions)


def test_first_agent_scores_with_external_opponents_and_many_worlds():
    """External opponents' actions, and a batch big enough for the parallel kernels."""
    from sb3_robosoccer.sim import kernels
    from sb3_robosoccer.sim.baselines import baseline_actions, pursuit_actions
    from sb3_robosoccer.sim.domains import load_domain
    from sb3_robosoccer.sim.world import World, score_first_agent

    B, K = kernels.PARALLEL_MIN_WORLDS + 2, 3
    for config in (load_domain("dynamic").replace(obstacle_control="external"), load_domain("agile")):
        world = World(config)
        world.reset(1, np.arange(B))
        for _ in range(3):
            world.step(baseline_actions(world.state), obstacle_actions=pursuit_actions(world.state))
        opponents = pursuit_actions(world.state) if config.obstacle_control == "external" else None
        candidates = np.random.default_rng(1).normal(0, 1, (B, K, 2))
        joint = np.repeat(baseline_actions(world.state)[:, None], K, axis=1)
        joint[:, :, 0] = candidates
        rep = None if opponents is None else np.repeat(opponents[:, None], K, axis=1)
        full = world.score_actions(joint, observed=slice(0, 1), obstacle_actions=rep)[..., 0]
        fast = score_first_agent(config, world.state, candidates, baseline_actions(world.state), opponents)
        np.testing.assert_array_equal(fast, full)


def test_route_progress_adds_up_to_the_route_length():
    """The route reward's progress telescopes: over an episode of noisy straight-line
    play, with contacts and targets priced at 0, an agent's rewards add up to its route
    (start to its first target, then leg by leg) in step lengths, wherever within reach
    of each target it reaches it."""
    from sb3_robosoccer.planners.mpc import remaining_route
    from sb3_robosoccer.sim.baselines import baseline_actions
    from sb3_robosoccer.sim.domains import load_domain
    from sb3_robosoccer.sim.world import World

    config = load_domain("simple").replace(
        n_obstacles=0,
        reward={"mode": "score", "progress": "route", "target_bonus": 0.0, "collision_penalty": 0.0},
    )
    world = World(config)
    world.reset(4, np.arange(8))
    start = np.stack([remaining_route(world.state, np.full(8, a)) for a in range(config.n_agents)], 1)
    speed = world.state.agent_speed.copy()
    total = np.zeros_like(start)
    rng = np.random.default_rng(0)
    while not world.state.done.all():
        actions = baseline_actions(world.state) + rng.normal(0, 0.4, world.state.agent_pos.shape)
        events = world.step(actions)
        total += np.nan_to_num(events.reward)
    np.testing.assert_allclose(total, start / speed, rtol=0, atol=1e-9)
