"""The ``entities`` observation mode: layout, kinds, mask, padding, sensing, adapters."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_state, world_with

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.observation import observation_bounds, observation_size, observe
from sb3_robosoccer.sim.world import World

S = 2.0 / 9.0
OWN, SLOT = 13, 13
KINDS = ["opponent", "teammate", "current", "next", "other"]


def split(obs):
    return obs[:OWN], obs[OWN:].reshape(-1, SLOT)


def scene(**observation):
    """Agent 0 at (2, 3) with teammate 1 at (3, 3); one opponent at (2, 4) moving +x;
    targets 0 (current), 1 (next), 2 at x = 5, 6, 7."""
    state = build_state(
        [[2.0, 3.0], [3.0, 3.0]],
        [[5.0, 3.0], [6.0, 3.0], [7.0, 3.0]],
        obstacle_pos=[[2.0, 4.0]],
        obstacle_radius=[0.3],
        obstacle_chases=[0],
    )
    state.obstacle_vel[0, 0] = [0.1, 0.0]
    return world_with(
        state, n_agents=2, n_targets=3, n_obstacles=1, observation={"mode": "entities", **observation}
    )


def test_layout_kinds_and_features_by_hand():
    world = scene()
    assert observation_size(world.config) == OWN + SLOT * 5  # 1 opponent + 1 teammate + 3 targets
    own, slots = split(observe(world.config, world.state, world.entities())[0, 0])
    expected = [(2 - 4.5) * S, 0, 0.2 * S, 0.1 * S, 0, 0, 3 * S, 0, 3 * S, 4 * S, 0, 4 * S, 1]
    np.testing.assert_allclose(own, expected, rtol=1e-6, atol=1e-7)
    kinds = [KINDS[int(np.argmax(s[7:12]))] for s in slots]
    assert kinds == ["opponent", "teammate", "current", "next", "other"]  # closest first, ties by index
    expected = [0, S, S, (1 - 0.3 - 0.1) * S, 0.3 * S, 0.1 * 10 * S, 0]
    np.testing.assert_allclose(slots[0, :7], expected, rtol=1e-6, atol=1e-7)
    assert (slots[:, 12] == 1).all()


def test_more_slots_than_entities_are_padding_fewer_keep_the_closest():
    world = scene(max_entities=7)
    _, slots = split(observe(world.config, world.state, world.entities())[0, 0])
    diag = np.hypot(9, 6) * S
    np.testing.assert_allclose(slots[5:], [[0, 0, diag, diag] + [0] * 9] * 2, rtol=1e-6)
    world = scene(max_entities=2)
    _, slots = split(observe(world.config, world.state, world.entities())[0, 0])
    assert [KINDS[int(np.argmax(s[7:12]))] for s in slots] == ["opponent", "teammate"]


def test_a_done_teammate_leaves_the_slots_and_sensing_applies():
    world = scene()
    world.state.agent_progress[0, 1] = 3  # teammate done
    world.set_state(world.state)
    _, slots = split(observe(world.config, world.state, world.entities())[0, 0])
    assert slots[:, 8].sum() == 0 and slots[:, 12].sum() == 4
    world = scene(sensing_radius=1.5)
    _, slots = split(observe(world.config, world.state, world.entities())[0, 0])
    assert slots[:, 12].sum() == 2  # the teammate and the opponent, 1 m away


@pytest.mark.parametrize("name", ["simple", "large", "crowd", "agile_partial"])
def test_observations_stay_inside_the_bounds(name):
    config = load_domain(name).replace(observation={"mode": "entities"})
    world = World(config)
    world.reset(3, np.arange(16))
    low, high = observation_bounds(config)
    rng = np.random.default_rng(0)
    for _ in range(40):
        world.step(rng.uniform(-1.5, 1.5, (16, config.n_agents, 2)))
        obs = observe(config, world.state, world.entities())
        assert ((obs >= low) & (obs <= high)).all()


def test_vec_env_and_gymnasium_env_serve_entities():
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    env = gym.make(
        "sb3_robosoccer:RoboSoccerAgile-v0",
        domain={"name": "e", "n_agents": 3, "observation": {"mode": "entities"}},
    )
    check_env(env.unwrapped, skip_render_check=True)
    venv = make_vec_env(load_domain("agile").replace(observation={"mode": "entities"}), n_envs=4, seed=0)
    assert venv.reset().shape == (4, OWN + SLOT * load_domain("agile").n_entities)
