"""Partial observability: sensing radius, seeded position noise, dropout (every mode)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import build_state, world_with

from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import World

S = 2.0 / 9.0
DIAG = np.hypot(9, 6) * S
OWN, WIDTH = {"paper": 4, "relative": 7}, {"paper": 4, "relative": 5}


def scene(**observation):
    """An agent at (4.5, 3) with obstacles 0.5, 2.0 and 2.5 m away and a target 4 m away."""
    state = build_state(
        [[4.5, 3.0]],
        [[6.0, 3.0], [1.0, 1.0]],
        obstacle_pos=[[4.5, 5.0], [4.5, 3.5], [2.0, 3.0]],
        obstacle_radius=[0.3, 0.2, 0.4],
    )
    return world_with(state, n_obstacles=3, n_targets=2, observation={"n_closest": 4, **observation})


def slots(world):
    mode = world.config.observation.mode
    obs = observe(world.config, world.state, world.entities())[0, 0]
    return obs[: OWN[mode]], obs[OWN[mode] :].reshape(-1, WIDTH[mode])


@pytest.mark.parametrize("mode", ["paper", "relative"])
def test_entities_beyond_the_sensing_radius_are_padding(mode):
    own_full, full = slots(scene(mode=mode))
    own, seen = slots(scene(mode=mode, sensing_radius=2.2))
    np.testing.assert_array_equal(own, own_full)
    np.testing.assert_array_equal(seen[:2], full[:2])  # 0.5 m and 2.0 m: seen
    pad = [0, 0, 0, DIAG] + ([0] if mode == "relative" else [])
    np.testing.assert_allclose(seen[2:], [pad, pad], rtol=1e-6)


@pytest.mark.parametrize("mode", ["paper", "relative"])
def test_noise_moves_the_reported_positions_and_distances(mode):
    _, exact = slots(scene(mode=mode))
    world = scene(mode=mode, noise_std=0.05)
    own, noisy = slots(world)
    assert not np.allclose(noisy[:, :2], exact[:, :2])
    np.testing.assert_allclose(noisy[:, :2], exact[:, :2], atol=6 * 0.05 * S)
    np.testing.assert_array_equal(noisy[:, 2], exact[:, 2])  # radii are exact
    dx, dy = noisy[:, 0], noisy[:, 1]  # the agent sits at the field centre: both modes are relative
    if mode == "paper":
        np.testing.assert_allclose(noisy[:, 3], np.hypot(dx, dy), rtol=1e-5)
    else:
        gap = np.hypot(dx, dy) - noisy[:, 2] - 0.1 * S
        np.testing.assert_allclose(noisy[:, 3], gap, rtol=1e-4, atol=1e-6)
    np.testing.assert_array_equal(slots(world)[1], noisy)  # a repeated call: the same noise


def test_noise_is_fixed_by_the_episode_and_changes_every_step():
    def obs(seed, t):
        world = scene(noise_std=0.05)
        world.set_state(dataclasses.replace(world.state, seed=np.array([seed]), t=np.array([t])))
        return slots(world)[1]

    np.testing.assert_array_equal(obs(3, 5), obs(3, 5))
    assert not np.array_equal(obs(3, 5), obs(4, 5))
    assert not np.array_equal(obs(3, 5), obs(3, 6))


def test_noise_has_the_configured_spread_and_no_bias():
    config = World("large").config.replace(observation={"noise_std": 0.1})
    exact, noisy = World("large"), World(config)
    for w in (exact, noisy):
        w.reset(7, np.arange(300))
    a = observe(exact.config, exact.state, exact.entities())[..., 4:].reshape(-1, 4)
    b = observe(noisy.config, noisy.state, noisy.entities())[..., 4:].reshape(-1, 4)
    err = (b[:, :2] - a[:, :2]) / S
    assert np.abs(err.mean(axis=0)).max() < 0.005
    np.testing.assert_allclose(err.std(axis=0), [0.1, 0.1], rtol=0.05)


def test_dropout_hides_the_configured_share():
    config = World("large").config.replace(observation={"dropout": 0.3, "n_closest": 30})
    full, partial = World("large").config.replace(observation={"n_closest": 30}), config
    counts = []
    for c in (full, partial):
        w = World(c)
        w.reset(7, np.arange(200))
        obs = observe(w.config, w.state, w.entities())[..., 4:].reshape(200, 3, 30, 4)
        counts.append((obs[..., 2] > 0).sum())
    assert counts[1] / counts[0] == pytest.approx(0.7, abs=0.02)


def test_partial_observation_changes_neither_world_nor_reward():
    partial = World("large").config.replace(observation={"noise_std": 0.2, "dropout": 0.5})
    worlds = [World("large"), World(partial)]
    rewards = []
    for w in worlds:
        w.reset(7, np.arange(5))
        rewards.append([w.step(np.ones((5, 3, 2))).reward for _ in range(5)])
    np.testing.assert_array_equal(rewards[0], rewards[1])
    np.testing.assert_array_equal(worlds[0].state.obstacle_pos, worlds[1].state.obstacle_pos)
