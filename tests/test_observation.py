"""Observation layout, order, padding, scaling and the teammates-as-obstacles rule."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_state, world_with

from sb3_robosoccer.sim.observation import observation_bounds, observation_size, observe, target_offset
from sb3_robosoccer.sim.world import World

S = 2.0 / 9.0  # length scale
C = np.array([4.5, 3.0])  # field centre


def obs_of(world: World) -> np.ndarray:
    return observe(world.config, world.state, world.entities())


def slots(obs: np.ndarray, n: int, width: int = 4, own: int = 4) -> np.ndarray:
    return obs[own:].reshape(n, width)


def test_paper_layout_has_44_numbers():
    for name in ("simple", "dynamic", "large"):
        world = World(name)
        world.reset(10, [0, 1])
        assert observation_size(world.config) == 44
        assert obs_of(world).shape == (2, world.config.n_agents, 44)
        assert obs_of(world).dtype == np.float32


def test_paper_features_are_scaled_and_sorted_closest_first():
    state = build_state(
        [[4.5, 3.0]],
        [[6.0, 3.0], [1.0, 1.0]],
        obstacle_pos=[[4.5, 5.0], [4.5, 3.5], [2.0, 3.0]],
        obstacle_radius=[0.3, 0.2, 0.4],
    )
    world = world_with(state, n_obstacles=3, n_targets=2, observation={"n_closest": 3})
    obs = obs_of(world)[0, 0]
    np.testing.assert_allclose(obs[:4], [0.0, 0.0, 1.5 * S, 0.0], atol=1e-6)
    s = slots(obs, 3)
    # distances 0.5, 2.0, 2.5 (obstacle 2); the other target at 4.03 m is fourth: cut.
    np.testing.assert_allclose(s[:, 3], np.array([0.5, 2.0, 2.5]) * S, rtol=1e-6)
    np.testing.assert_allclose(s[0], [0.0, 0.5 * S, 0.2 * S, 0.5 * S], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(s[2, :3], [(2.0 - 4.5) * S, 0.0, 0.4 * S], rtol=1e-5)


def test_padding_when_fewer_entities_than_slots():
    state = build_state([[1.0, 1.0]], [[8.0, 5.0]], obstacle_pos=[[2.0, 1.0]], obstacle_radius=[0.3])
    world = world_with(state, n_obstacles=1, n_targets=1, observation={"n_closest": 4})
    s = slots(obs_of(world)[0, 0], 4)
    diag = np.hypot(9, 6) * S
    np.testing.assert_allclose(s[1:], np.tile([0.0, 0.0, 0.0, diag], (3, 1)), rtol=1e-6)
    assert s[0, 2] > 0  # a real entity has a positive radius


def test_current_target_is_not_an_obstacle_but_the_others_are():
    state = build_state([[1.0, 1.0]], [[1.5, 1.0], [2.0, 1.0]], agent_targets=[[1, 0]])
    world = world_with(state, n_obstacles=0, n_targets=2, observation={"n_closest": 2})
    obs = obs_of(world)[0, 0]
    np.testing.assert_allclose(obs[2:4], (np.array([2.0, 1.0]) - C) * S, rtol=1e-6)  # current: target 1
    s = slots(obs, 2)
    np.testing.assert_allclose(s[0], [(1.5 - 4.5) * S, -2 * S, 0.25 * S, 0.5 * S], rtol=1e-5)
    assert s[1, 2] == 0.0  # only one target entity: padding


def test_teammates_are_obstacles_for_each_other_until_done():
    state = build_state(
        [[1.0, 1.0], [1.4, 1.0], [3.0, 1.0]],
        [[8.0, 5.0]],
        agent_radius=[0.1, 0.12, 0.14],
        agent_speed=[0.2] * 3,
        agent_targets=[[0], [0], [0]],
    )
    world = world_with(state, n_agents=3, n_obstacles=0, n_targets=1, observation={"n_closest": 2})
    obs = obs_of(world)[0]
    # agent 0 sees agent 1 (0.4 m), then agent 2 (2 m), with their radii
    np.testing.assert_allclose(slots(obs[0], 2)[:, 2:], [[0.12 * S, 0.4 * S], [0.14 * S, 2.0 * S]], rtol=1e-5)
    # agent 1 sees agent 0 first; agent 2 sees agent 1 then agent 0
    np.testing.assert_allclose(slots(obs[1], 2)[0, 2], 0.1 * S, rtol=1e-5)
    np.testing.assert_allclose(slots(obs[2], 2)[:, 2], [0.12 * S, 0.1 * S], rtol=1e-5)
    # once agent 1 is done it is no obstacle any more
    world.state.agent_progress[0, 1] = 1
    world.set_state(world.state)
    s = slots(obs_of(world)[0, 0], 2)
    np.testing.assert_allclose(s[0, 2], 0.14 * S, rtol=1e-5)
    assert s[1, 2] == 0.0


def test_relative_mode_layout():
    state = build_state(
        [[4.0, 3.0]], [[5.0, 3.0]], agent_radius=[0.1], obstacle_pos=[[4.0, 3.5]], obstacle_radius=[0.2]
    )
    world = world_with(state, n_obstacles=1, n_targets=1, observation={"mode": "relative", "n_closest": 2})
    obs = obs_of(world)[0, 0]
    assert obs.shape == (observation_size(world.config),) == (17,)
    np.testing.assert_allclose(obs[2:5], [1.0 * S, 0.0, 1.0 * S], rtol=1e-5, atol=1e-7)
    s = obs[7:].reshape(2, 5)
    np.testing.assert_allclose(s[0], [0.0, 0.5 * S, 0.2 * S, 0.2 * S, 1.0], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(s[1], [0.0, 0.0, 0.0, np.hypot(9, 6) * S, 0.0], rtol=1e-5)
    np.testing.assert_allclose(target_offset(world.config, obs), [S, 0.0], rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("mode", ["paper", "relative"])
@pytest.mark.parametrize("name", ["simple", "large"])
def test_observations_stay_inside_the_bounds(name, mode):
    world = World(name)
    world.config = world.config.replace(observation={"mode": mode})
    world.reset(12, np.arange(8))
    low, high = observation_bounds(world.config)
    rng = np.random.default_rng(5)
    for _ in range(60):
        obs = obs_of(world)
        assert (obs >= low).all() and (obs <= high).all()
        world.step(rng.uniform(-2, 2, size=(8, world.config.n_agents, 2)))


@pytest.mark.parametrize("mode", ["paper", "relative"])
def test_observing_some_agents_equals_slicing_all(mode):
    world = World("large")
    world.config = world.config.replace(observation={"mode": mode})
    world.reset(11, np.arange(5))
    for _ in range(30):
        world.step(np.random.default_rng(3).uniform(-1, 1, (5, 3, 2)))
    full = obs_of(world)
    for agents in (slice(0, 1), slice(1, 3)):
        part = observe(world.config, world.state, world.entities(), agents=agents)
        np.testing.assert_array_equal(part, full[:, agents])
