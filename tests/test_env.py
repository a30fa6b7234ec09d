"""The Gymnasium env: both checkers, registration, seeding, episode ends, info."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_robosoccer  # noqa: F401  (registers the ids)
from sb3_robosoccer import RoboSoccerEnv, TargetToTargetPolicy
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.world import World

IDS = ["RoboSoccer-v0", "RoboSoccerNav-v0", "RoboSoccerDynamic-v0", "RoboSoccerLarge-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_env_checkers_pass_without_warnings(env_id):
    env = gym.make(f"sb3_robosoccer:{env_id}", render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(env.unwrapped)
        sb3_check_env(env.unwrapped, warn=True)


def test_spaces():
    env = gym.make("sb3_robosoccer:RoboSoccerLarge-v0")
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert env.observation_space.shape == (44,) and env.observation_space.dtype == np.float32
    assert np.isfinite(env.observation_space.low).all() and np.isfinite(env.observation_space.high).all()


def test_domain_argument_takes_a_name_or_a_path(tmp_path):
    path = tmp_path / "two.yaml"
    path.write_text("n_agents: 2\nobservation:\n  n_closest: 3\n")
    env = gym.make("sb3_robosoccer:RoboSoccer-v0", domain=str(path))
    assert env.unwrapped.config.n_agents == 2
    assert env.observation_space.shape == (16,)
    assert gym.make("sb3_robosoccer:RoboSoccer-v0", domain="large").unwrapped.config.name == "large"


def test_options_problem_loads_the_spec_problem():
    env = RoboSoccerEnv("dynamic")
    obs, info = env.reset(seed=11, options={"problem": 4})
    assert info == {"seed": 11, "problem": 4}
    world = World("dynamic")
    world.reset(11, [4])
    np.testing.assert_array_equal(env.world.state.agent_pos, world.state.agent_pos)
    # without a seed, the last seed is kept
    _, info = env.reset(options={"problem": 5})
    assert info == {"seed": 11, "problem": 5}


def test_seeding_is_reproducible():
    a, b = RoboSoccerEnv(), RoboSoccerEnv()
    oa, ia = a.reset(seed=3)
    ob, ib = b.reset(seed=3)
    np.testing.assert_array_equal(oa, ob)
    assert ia == ib
    rng = np.random.default_rng(0)
    for _ in range(30):
        act = rng.uniform(-1, 1, 2).astype(np.float32)
        ra, rb = a.step(act), b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1:4] == rb[1:4]
    # a further unseeded reset continues the same stream in both
    assert a.reset()[1] == b.reset()[1] != ia
    assert RoboSoccerEnv().reset(seed=4)[1] != ia


def test_unknown_reset_option_is_an_error():
    with pytest.raises(ValueError, match="unknown reset options"):
        RoboSoccerEnv().reset(seed=0, options={"level": 3})


def test_baseline_episode_terminates_with_all_targets():
    env = RoboSoccerEnv("simple")
    policy = TargetToTargetPolicy("simple")
    obs, _ = env.reset(seed=10, options={"problem": 0})
    reached = collisions = steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        reached += info["targets_reached"]
        collisions += info["collisions"]
        steps += 1
        assert np.isfinite(reward)
    assert terminated and not truncated
    assert reached == 3 and steps < 200


def test_truncated_at_the_horizon():
    env = RoboSoccerEnv("simple")
    env.reset(seed=10, options={"problem": 0})
    for t in range(200):
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        assert not terminated
        assert truncated == (t == 199)


def test_teammates_follow_the_baseline():
    env = RoboSoccerEnv("large")
    env.reset(seed=10, options={"problem": 1})
    world = World("large")
    world.reset(10, [1])
    _, _, _, _, info = env.step(np.array([0.5, -0.5], dtype=np.float32))
    actions = TargetToTargetPolicy("large").act(world.state)
    actions[0, 0] = [0.5, -0.5]
    events = world.step(actions)
    np.testing.assert_allclose(env.world.state.agent_pos, world.state.agent_pos)
    assert info["team_collisions"] == int(events.collided.sum())


def test_score_actions_matches_step_and_keeps_the_state():
    env = RoboSoccerEnv("dynamic")
    env.reset(seed=12, options={"problem": 2})
    candidates = np.random.default_rng(1).uniform(-1, 1, (8, 2))
    saved = env.world.get_state()
    scores = env.score_actions(candidates)
    assert scores.shape == (8,)
    np.testing.assert_array_equal(env.world.state.obstacle_pos, saved.obstacle_pos)
    _, reward, *_ = env.step(candidates[3])
    assert reward == pytest.approx(scores[3])


def test_nan_action_is_a_clear_error_and_the_state_is_untouched():
    env = RoboSoccerEnv()
    env.reset(seed=0)
    saved = env.world.get_state()
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.score_actions(np.array([[np.inf, 0.0]]))
    np.testing.assert_array_equal(env.world.state.agent_pos, saved.agent_pos)


def test_render_rgb_array():
    env = RoboSoccerEnv("large", render_mode="rgb_array")
    env.reset(seed=10, options={"problem": 0})
    for _ in range(5):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0


def test_bad_render_mode():
    with pytest.raises(ValueError, match="render_mode"):
        RoboSoccerEnv(render_mode="human")


def test_get_and_set_state_replay_the_same_steps():
    env = RoboSoccerEnv("large")
    env.reset(seed=10, options={"problem": 2})
    saved = env.get_state()
    first = [env.step(np.array([0.3, 0.9], dtype=np.float32))[1] for _ in range(10)]
    env.set_state(saved)
    again = [env.step(np.array([0.3, 0.9], dtype=np.float32))[1] for _ in range(10)]
    assert first == again
    with pytest.raises(ValueError, match="does not fit"):
        RoboSoccerEnv("simple").set_state(saved)


@pytest.mark.parametrize("env_id", IDS)
def test_the_registered_spec_carries_the_horizon(env_id):
    spec = gym.spec(env_id)
    assert spec.max_episode_steps == RoboSoccerEnv(spec.kwargs["domain"]).config.horizon == 200


def test_made_env_truncates_once_at_the_horizon():
    env = gym.make("sb3_robosoccer:RoboSoccer-v0")
    assert env.spec.max_episode_steps == 200
    wrappers = []
    layer = env
    while hasattr(layer, "env"):
        wrappers.append(type(layer).__name__)
        layer = layer.env
    assert wrappers.count("TimeLimit") == 1
    env.reset(seed=10, options={"problem": 0})
    flags = [env.step(np.zeros(2, dtype=np.float32))[3] for _ in range(200)]
    assert flags == [False] * 199 + [True]
    # a domain with a shorter horizon: the env's own truncation comes first, once
    short = gym.make("sb3_robosoccer:RoboSoccer-v0", domain=load_domain("simple").replace(horizon=50))
    short.reset(seed=10, options={"problem": 0})
    flags = [short.step(np.zeros(2, dtype=np.float32))[3] for _ in range(50)]
    assert flags == [False] * 49 + [True]
