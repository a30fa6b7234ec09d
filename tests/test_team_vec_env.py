"""The team VecEnv: every agent of every world a slot; done slots; candidate scoring; learners."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer import BatchMeanREINFORCE, World, baseline_actions, make_team_vec_env
from sb3_robosoccer.evaluation.runner import evaluate_state
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.observation import observe

EXTERNAL = load_domain("dynamic").replace(obstacle_control="external")


def test_slots_are_the_agents_of_every_world():
    env = make_team_vec_env("large", n_envs=4, seed=10)
    assert isinstance(env, VecEnv) and env.num_envs == 12
    obs = env.reset()
    expected = observe(env.config, env.world.state, env.world.entities()).reshape(12, -1)
    np.testing.assert_array_equal(obs, expected)
    assert obs.shape == (12, 44) and env.observation_space.contains(obs[5])
    # world b has seed 10 + b, its slots share it
    assert [env.reset_infos[i]["seed"] for i in (0, 2, 3)] == [env.reset_infos[0]["seed"]] * 2 + [
        env.reset_infos[3]["seed"]
    ]
    assert env.world.state.n_worlds == 4


def team_state(env):
    return env.world.state.copy()


def test_the_baseline_through_the_team_vec_env_matches_the_decentralized_evaluation():
    env = make_team_vec_env("dynamic", n_envs=6, seed=10)
    env.reset()
    start = team_state(env)
    episodes = evaluate_state(TargetToTargetPolicy(), "dynamic", start)
    A = 3
    targets, collisions = np.zeros(6), np.zeros(6)
    ended = np.zeros(6 * A, dtype=bool)
    returns = {}
    for _ in range(200):
        actions = baseline_actions(env.world.state).reshape(-1, 2)
        _, rewards, dones, infos = env.step(actions)
        for i, info in enumerate(infos):
            if ended[i]:
                continue
            targets[i // A] += info.get("targets_reached", 0)
            collisions[i // A] += info.get("collisions", 0)
            if "episode" in info:
                returns[i] = info["episode"]
                ended[i] = True
        if ended.all():
            break
    np.testing.assert_array_equal(targets, episodes["targets_reached"])
    np.testing.assert_array_equal(collisions, episodes["collisions"])
    assert ended.all()


def test_done_agents_slots_are_inert_until_their_world_resets():
    env = make_team_vec_env("dynamic", n_envs=2, seed=10)
    env.reset()
    seen_inert = False
    for _ in range(200):
        before = env.world.state.done.reshape(-1).copy()
        obs_before = env._last_obs.copy()
        actions = baseline_actions(env.world.state).reshape(-1, 2)
        obs, rewards, dones, infos = env.step(actions)
        for i in np.flatnonzero(before):
            if env.world.state.t[i // 3] == 0:
                continue  # its world was reset in this step
            seen_inert = True
            assert infos[i]["inert"] and dones[i] and rewards[i] == 0
            assert "episode" not in infos[i] and "targets_reached" not in infos[i]
            np.testing.assert_array_equal(obs[i], obs_before[i])
            np.testing.assert_array_equal(infos[i]["terminal_observation"], obs[i])
    assert seen_inert


@pytest.mark.parametrize("team", ["agents", "opponents"])
def test_the_chosen_candidates_score_is_the_reward_the_step_returns(team):
    env = make_team_vec_env(EXTERNAL, n_envs=3, seed=12, team=team)
    env.reset()
    rng = np.random.default_rng(0)
    rows = np.arange(env.num_envs)
    for _ in range(60):
        candidates = rng.uniform(-1.5, 1.5, (env.num_envs, 4, 2))
        chosen = rng.integers(4, size=env.num_envs)
        scores = env.score_actions(candidates, chosen=chosen)
        _, rewards, _, _ = env.step(candidates[rows, chosen])
        np.testing.assert_allclose(scores[rows, chosen], rewards, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("team", ["agents", "opponents"])
@pytest.mark.parametrize(("continuation", "hold"), [("hold", 1), ("baseline", 2)])
def test_an_h_step_score_is_the_discounted_reward_of_the_steps_then_played(team, continuation, hold):
    from sb3_robosoccer.sim.baselines import pursuit_actions

    env = make_team_vec_env(EXTERNAL, n_envs=3, seed=12, team=team)
    env.reset()
    rng = np.random.default_rng(1)
    rows = np.arange(env.num_envs)
    horizon, gamma, compared = 3, 0.9, 0
    default = baseline_actions if team == "agents" else pursuit_actions
    for _ in range(25):
        candidates = rng.uniform(-1.5, 1.5, (env.num_envs, 4, 2))
        chosen = rng.integers(4, size=env.num_envs)
        branch = dict(horizon=horizon, gamma=gamma, continuation=continuation, hold=hold)
        scores = env.score_actions(candidates, chosen=chosen, **branch)
        total, ended = np.zeros(env.num_envs), np.zeros(env.num_envs, dtype=bool)
        for i in range(horizon):
            played = candidates[rows, chosen]
            if i >= hold and continuation == "baseline":
                played = default(env.world.state).reshape(env.num_envs, 2)
            _, rewards, dones, _ = env.step(played)
            total += np.where(ended, 0.0, gamma**i * rewards)
            ended |= dones if i < horizon - 1 else False
        keep = ~ended  # slots whose episode went on through the branch's steps
        compared += int(keep.sum())
        np.testing.assert_allclose(scores[rows, chosen][keep], total[keep], rtol=1e-5, atol=1e-4)
    assert compared > 100
    with pytest.raises(ValueError, match="continuation"):
        env.score_actions(candidates, chosen=chosen, horizon=2, continuation="policy")


def test_without_chosen_candidate_k_of_every_teammate_is_played_together():
    env = make_team_vec_env("large", n_envs=2, seed=10)
    env.reset()
    candidates = np.random.default_rng(1).uniform(-1, 1, (6, 5, 2))
    joint = candidates.reshape(2, 3, 5, 2).transpose(0, 2, 1, 3)
    world = World("large")
    world.set_state(env.world.state)
    expected = world.score_actions(joint).transpose(0, 2, 1).reshape(6, 5)
    np.testing.assert_allclose(env.score_actions(candidates), expected)


def test_bad_input():
    with pytest.raises(ValueError, match="obstacle_control"):
        make_team_vec_env("dynamic", 2, team="opponents")
    with pytest.raises(ValueError, match="team"):
        make_team_vec_env("dynamic", 2, team="both")
    env = make_team_vec_env("dynamic", 2)
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.score_actions(np.zeros((5, 3, 2)))


def test_batch_mean_reinforce_and_ppo_train_on_it():
    domain = load_domain("dynamic").replace(observation={"mode": "relative"})
    env = make_team_vec_env(domain, n_envs=4, seed=10)
    model = BatchMeanREINFORCE(
        "MlpPolicy", env, n_steps=20, learning_rate=1e-2, action_clipping="radial",
        normalize_advantage=True, seed=10,
    )  # fmt: skip
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(12 * 20 * 2)
    assert any(not np.allclose(a, b.detach()) for a, b in zip(before, model.policy.parameters(), strict=True))
    ppo = PPO("MlpPolicy", make_team_vec_env(domain, n_envs=4, seed=10), n_steps=16, batch_size=64, seed=10)
    ppo.learn(12 * 16)
    assert ppo.num_timesteps == 12 * 16


def test_batch_mean_reinforce_scores_h_step_branches_on_it():
    domain = EXTERNAL.replace(observation={"mode": "relative"})
    args = dict(n_steps=4, learning_rate=1e-2, action_clipping="radial", seed=10, branch_horizon=3)
    model = BatchMeanREINFORCE("MlpPolicy", make_team_vec_env(domain, n_envs=2, seed=10), **args)
    env = model.get_env()
    env.reset()
    candidates = np.random.default_rng(0).uniform(-1, 1, (env.num_envs, 8, 2))
    chosen = np.zeros(env.num_envs, dtype=int)
    expected = env.score_actions(candidates, chosen=chosen, horizon=3, gamma=model.gamma, continuation="hold")
    np.testing.assert_array_equal(model.score_candidates(env, candidates, chosen), expected)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(6 * 4 * 2)
    assert any(not np.allclose(a, b.detach()) for a, b in zip(before, model.policy.parameters(), strict=True))
    policy = BatchMeanREINFORCE(
        "MlpPolicy", make_team_vec_env(domain, n_envs=2, seed=10), **args, branch_continuation="policy"
    )
    with pytest.raises(ValueError, match="single-team VecEnv"):
        policy.learn(6 * 4)


def test_opponents_as_the_team_train_against_the_baseline():
    env = make_team_vec_env(EXTERNAL, n_envs=2, seed=10, team="opponents")
    assert env.num_envs == 20 and env.observation_space.shape == (25,)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=80, seed=10)
    model.learn(20 * 16)
    obs = env.reset()
    assert model.predict(obs, deterministic=True)[0].shape == (20, 2)


def test_the_supersuit_route_steps_the_same_worlds():
    pytest.importorskip("supersuit")
    from sb3_robosoccer.envs.pettingzoo_env import make_supersuit_vec_env

    ecosystem = make_supersuit_vec_env("large", n_envs=3, seed=10)
    native = make_team_vec_env("large", n_envs=3, seed=10)
    native.reset()  # the helper's seeded reset: copy b draws its first problem with seed 10 + b
    a = ecosystem.reset()  # then the next problem of every generator, on both routes
    b = native.reset()
    np.testing.assert_array_equal(a, b)
    rng = np.random.default_rng(0)
    for _ in range(20):
        actions = rng.uniform(-1, 1, (9, 2)).astype(np.float32)
        a, ra, _, _ = ecosystem.step(actions)
        b, rb, _, _ = native.step(actions)
        np.testing.assert_allclose(a, b, atol=1e-6)
        np.testing.assert_allclose(ra, rb, rtol=1e-5)
    model = PPO("MlpPolicy", ecosystem, n_steps=8, batch_size=24, seed=10)
    model.learn(9 * 8)
