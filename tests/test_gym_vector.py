"""Gymnasium's vector API: make_vec(..., "vector_entry_point") is the batched world, with
Gymnasium's next-step autoreset, equal to the sync vector env step for step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import sb3_robosoccer  # noqa: F401 (registers the ids)
from sb3_robosoccer import RoboSoccerVectorEnv


def test_make_vec_returns_the_native_vector_env():
    env = gym.make_vec(
        "sb3_robosoccer:RoboSoccerLarge-v0", num_envs=64, vectorization_mode="vector_entry_point"
    )
    assert isinstance(env.unwrapped, RoboSoccerVectorEnv)
    assert env.num_envs == 64 and env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=10)
    assert obs.shape == (64, 44) and env.observation_space.contains(obs)
    assert env.unwrapped.world.state.n_worlds == 64


@pytest.mark.parametrize("env_id", ["sb3_robosoccer:RoboSoccer-v0", "sb3_robosoccer:RoboSoccerDynamic-v0"])
def test_equal_to_the_sync_vector_env_through_autoresets(env_id):
    native = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    sync = gym.make_vec(env_id, num_envs=4, vectorization_mode="sync")
    a, ia = native.reset(seed=3)
    b, ib = sync.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ia["problem"], ib["problem"])
    rng = np.random.default_rng(0)
    ends = 0
    for t in range(420):
        actions = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        if t % 3 == 0:  # toward the target now and then, so some episodes terminate
            state = native.unwrapped.world.state
            actions = (state.current_target_pos[:, 0] - state.agent_pos[:, 0]).astype(np.float32) * 10
        ra, rb = native.step(actions), sync.step(actions)
        for x, y in zip(ra[:4], rb[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for key in ("seed", "problem", "targets_reached", "_targets_reached", "collisions"):
            np.testing.assert_array_equal(ra[4][key], rb[4][key])
        ends += int((ra[2] | ra[3]).sum())
    assert ends >= 4


def test_next_step_autoreset_ignores_the_action_and_starts_a_new_problem():
    env = RoboSoccerVectorEnv(2, "simple")
    env.reset(seed=5, options={"problem": 7})
    assert list(env.world.state.problem) == [7, 7] and list(env.world.state.seed) == [5, 6]
    for _ in range(200):
        obs, rewards, terms, truncs, infos = env.step(np.zeros((2, 2)))
    assert truncs.all() and not terms.any()
    obs, rewards, terms, truncs, infos = env.step(np.ones((2, 2)))
    assert (rewards == 0).all() and not (terms | truncs).any() and not infos["_targets_reached"].any()
    assert (env.world.state.t == 0).all() and list(env.world.state.problem) != [7, 7]


def test_bad_input():
    with pytest.raises(ValueError, match="num_envs"):
        RoboSoccerVectorEnv(0)
    with pytest.raises(ValueError, match="seed"):
        RoboSoccerVectorEnv(3).reset(seed=[1, 2])
