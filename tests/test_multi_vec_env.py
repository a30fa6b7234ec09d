"""Several domains in one VecEnv: split by weight, shared layout, the parts' own steps."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env  # noqa: F401  (SB3 present)

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.envs.multi_vec_env import MultiDomainVecEnv, common_layout, make_multi_vec_env
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.domains import load_domain


def test_worlds_split_by_weight_and_each_part_is_its_own_vec_env():
    multi = MultiDomainVecEnv({"simple": 1, "dynamic": 1, "agile": 2}, 9)
    assert [p.num_envs for p in multi.parts] == [3, 2, 4]
    multi.seed(5)
    obs = multi.reset()
    alone = make_vec_env("dynamic", n_envs=2, seed=8, monitor=False)  # seeds 5 + 3 and 5 + 4
    np.testing.assert_array_equal(obs[3:5], alone.reset())
    actions = np.random.default_rng(0).uniform(-1, 1, (9, 2)).astype(np.float32)
    o, r, d, infos = multi.step(actions)
    o2, r2, _, _ = alone.step(actions[3:5])
    np.testing.assert_array_equal(o[3:5], o2)
    np.testing.assert_array_equal(r[3:5], r2)
    assert len(infos) == 9 and multi.get_attr("config", [0, 5])[1].name == "agile"
    scores = multi.score_actions(np.zeros((9, 3, 2)))
    assert scores.shape == (9, 3)
    state = multi.env_method("get_state", indices=[6])[0]
    assert state.agent_pos.shape[1] == 3


def test_the_layout_is_shared_and_padded_to_the_largest_domain():
    configs = common_layout(
        [load_domain("simple").replace(observation={"mode": "entities"}), load_domain("crowd")]
    )
    assert {c.observation.mode for c in configs} == {"entities"}
    assert {c.entity_slots for c in configs} == {load_domain("crowd").n_entities}
    venv = make_multi_vec_env(configs, 4, seed=0)
    assert venv.reset().shape == (4, 13 + 13 * load_domain("crowd").n_entities)


def test_bad_inputs():
    with pytest.raises(ValueError, match="at least the number of domains"):
        MultiDomainVecEnv(["simple", "dynamic"], 1)
    with pytest.raises(ValueError, match="weights must be > 0"):
        MultiDomainVecEnv({"simple": 1, "dynamic": -1}, 4)


def test_batch_mean_reinforce_trains_across_domains():
    venv = make_multi_vec_env(
        [load_domain("simple").replace(observation={"mode": "relative"}), "agile"], 4, seed=1
    )
    model = BatchMeanREINFORCE("MlpPolicy", venv, n_steps=3, action_clipping="radial", seed=1)
    model.learn(total_timesteps=4 * 3 * 2)
    assert model.num_timesteps == 24


def test_team_parts_make_every_agent_a_slot_and_match_the_team_vec_env_alone():
    from sb3_robosoccer.envs.team_vec_env import make_team_vec_env

    configs = common_layout(
        [load_domain(d).replace(observation={"mode": "entities"}) for d in ("simple", "dynamic", "large")]
    )
    multi = MultiDomainVecEnv(configs, 6, weights=[1, 1, 1], team=True)
    assert multi.scores_with_chosen and [p.num_envs for p in multi.parts] == [2, 6, 6]  # 2 worlds each
    assert multi.num_envs == 14 and list(multi.offsets) == [0, 2, 8, 14]
    multi.seed(5)
    obs = multi.reset()
    alone = make_team_vec_env(configs[1], n_envs=2, seed=7)  # dynamic's worlds are worlds 2 and 3
    np.testing.assert_array_equal(obs[2:8], alone.reset())
    rng = np.random.default_rng(0)
    candidates = rng.uniform(-1, 1, (14, 4, 2))
    chosen = rng.integers(0, 4, 14)
    for horizon in (1, 3):
        scores = multi.score_actions(candidates, chosen=chosen, horizon=horizon, gamma=0.9)
        np.testing.assert_array_equal(
            scores[2:8], alone.score_actions(candidates[2:8], chosen=chosen[2:8], horizon=horizon, gamma=0.9)
        )
    actions = candidates[np.arange(14), chosen]
    o, r, d, infos = multi.step(actions)
    o2, r2, d2, _ = alone.step(actions[2:8])
    np.testing.assert_array_equal(o[2:8], o2)
    np.testing.assert_array_equal(r[2:8], r2)
    np.testing.assert_array_equal(d[2:8], d2)
    assert len(infos) == 14
    with pytest.raises(ValueError, match="chosen goes with team=True"):
        MultiDomainVecEnv(["simple", "dynamic"], 2).score_actions(np.zeros((2, 3, 2)), chosen=np.zeros(2))
