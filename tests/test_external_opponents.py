"""Opponents as agents: the ``external`` motion, the pursuit reward, the opponents' observations."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_robosoccer import World, baseline_actions
from sb3_robosoccer.sim.baselines import pursuit_actions
from sb3_robosoccer.sim.domains import DomainError, load_domain
from sb3_robosoccer.sim.kernels import MOTION_EXTERNAL
from sb3_robosoccer.sim.observation import (
    observe_opponents,
    opponent_observation_bounds,
    opponent_observation_size,
)
from sb3_robosoccer.sim.world import pursuit_rewards, transition


def external(name: str = "dynamic", **changes):
    return load_domain(name).replace(obstacle_control="external", **changes)


def test_pursuit_actions_on_external_opponents_move_as_the_builtin_chase():
    builtin, ext = World("dynamic"), World(external())
    builtin.reset(10, np.arange(20))
    ext.reset(10, np.arange(20))
    assert (ext.state.obstacle_kind == MOTION_EXTERNAL).all()
    for _ in range(200):
        builtin.step(baseline_actions(builtin.state))
        ext.step(baseline_actions(ext.state), obstacle_actions=pursuit_actions(ext.state))
    np.testing.assert_allclose(ext.state.obstacle_pos, builtin.state.obstacle_pos, atol=1e-9)
    np.testing.assert_array_equal(ext.state.agent_progress, builtin.state.agent_progress)


def test_external_move_is_the_radially_clipped_action_times_the_step_and_stops_when_its_agent_is_done():
    config = external()
    world = World(config)
    world.reset(10, [0])
    state = world.state
    O = config.n_obstacles
    actions = np.tile([[3.0, 4.0]], (1, O, 1))  # length 5: clipped to a unit step along (0.6, 0.8)
    nxt, _, _ = transition(config, state, np.zeros((1, 3, 2)), obstacle_actions=actions)
    expected = np.clip(state.obstacle_pos + state.obstacle_step[..., None] * [0.6, 0.8], 0, [9.0, 6.0])
    np.testing.assert_allclose(nxt.obstacle_pos, expected, atol=1e-12)
    done = state.copy()
    done.agent_progress[:] = config.n_targets  # every agent done: their pursuers stand still
    nxt, _, _ = transition(config, done, np.zeros((1, 3, 2)), obstacle_actions=actions)
    np.testing.assert_array_equal(nxt.obstacle_pos, state.obstacle_pos)


def test_patrols_get_an_agent_and_every_opponent_becomes_external():
    world = World(external("agile"))
    world.reset(10, np.arange(5))
    assert (world.state.obstacle_kind == MOTION_EXTERNAL).all()
    assert (world.state.obstacle_chases >= 0).all()
    assert (world.state.obstacle_step > 0).all()


def test_external_needs_actions_of_the_right_shape():
    config = external()
    world = World(config)
    world.reset(10, [0])
    with pytest.raises(ValueError, match="obstacle_actions"):
        world.step(np.zeros((1, 3, 2)))
    with pytest.raises(ValueError, match="shape"):
        world.step(np.zeros((1, 3, 2)), obstacle_actions=np.zeros((1, 2, 2)))
    with pytest.raises(ValueError, match="finite"):
        world.step(np.zeros((1, 3, 2)), obstacle_actions=np.full((1, 10, 2), np.nan))


def test_static_opponents_cannot_be_external():
    with pytest.raises(DomainError, match="obstacle_control"):
        load_domain("simple").replace(obstacle_control="external")
    with pytest.raises(DomainError, match="obstacle_control"):
        load_domain("dynamic").replace(obstacle_control="remote")


def test_pursuit_reward_by_hand():
    config = external(reward={"pursuit_contact": 2.0, "pursuit_progress": 0.5})
    world = World(config)
    world.reset(10, [0])
    state = world.state
    actions = pursuit_actions(state)
    nxt, events, _ = transition(config, state, np.zeros((1, 3, 2)), obstacle_actions=actions)
    reward, contact = pursuit_rewards(config, state, nxt, events.in_play)
    for o in range(config.n_obstacles):
        c = state.obstacle_chases[0, o]
        before = np.linalg.norm(state.obstacle_pos[0, o] - state.agent_pos[0, c])
        after = np.linalg.norm(nxt.obstacle_pos[0, o] - nxt.agent_pos[0, c])
        hit = after < state.obstacle_radius[0, o] + state.agent_radius[0, c]
        assert contact[0, o] == hit
        expected = 2.0 * hit + 0.5 * (before - after) / state.obstacle_step[0, o]
        assert reward[0, o] == pytest.approx(expected)
    done = state.copy()
    done.agent_progress[:] = config.n_targets
    nxt, events, _ = transition(config, done, np.zeros((1, 3, 2)), obstacle_actions=actions)
    assert (pursuit_rewards(config, done, nxt, events.in_play)[0] == 0).all()


def test_opponent_observations_lie_in_their_bounds_and_read_right():
    config = external("agile")
    world = World(config)
    world.reset(11, np.arange(10))
    low, high = opponent_observation_bounds(config)
    for t in range(60):
        obs = observe_opponents(config, world.state)
        assert obs.shape == (10, 12, opponent_observation_size(config)) == (10, 12, 25)
        assert ((obs >= low) & (obs <= high)).all(), t
        world.step(baseline_actions(world.state), obstacle_actions=pursuit_actions(world.state))
    s = 2 / 9.0
    state = world.state
    obs = observe_opponents(config, state)
    c = state.obstacle_chases[0, 0]
    np.testing.assert_allclose(
        obs[0, 0, 4:6], (state.agent_pos[0, c] - state.obstacle_pos[0, 0]) * s, rtol=1e-5
    )
    np.testing.assert_allclose(obs[0, 0, 2], state.obstacle_radius[0, 0] * s, rtol=1e-6)


def test_single_agent_envs_run_external_opponents_straight_at_their_agents():
    from sb3_robosoccer import RoboSoccerEnv, make_vec_env

    builtin, ext = RoboSoccerEnv("dynamic"), RoboSoccerEnv(external())
    a, _ = builtin.reset(seed=10, options={"problem": 2})
    b, _ = ext.reset(seed=10, options={"problem": 2})
    for _ in range(50):
        np.testing.assert_allclose(a, b, atol=1e-6)
        action = np.array([0.3, -0.8], dtype=np.float32)
        np.testing.assert_allclose(
            builtin.score_actions(np.ones((3, 2))), ext.score_actions(np.ones((3, 2))), rtol=1e-9
        )
        a, *_ = builtin.step(action)
        b, *_ = ext.step(action)
    venv = make_vec_env(external(), n_envs=2, seed=10)
    venv.reset()
    venv.step(np.zeros((2, 2), dtype=np.float32))
