"""The tracker as a Gymnasium wrapper and an SB3 VecEnv wrapper (sb3_robosoccer.envs.tracking)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from sb3_robosoccer import RoboSoccerEnv, load_domain, make_vec_env
from sb3_robosoccer.envs.tracking import TrackEntities, VecTrackEntities
from sb3_robosoccer.sim.tracking import EntityTracker

CONFIG = load_domain("agile_partial").replace(observation={"mode": "entities"}, horizon=30)


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_the_gymnasium_wrapper_tracks_each_episode_from_its_reset():
    check_env(TrackEntities(RoboSoccerEnv(CONFIG)), skip_render_check=True)
    wrapped, raw = TrackEntities(RoboSoccerEnv(CONFIG)), RoboSoccerEnv(CONFIG)
    tracker = EntityTracker()
    rng = np.random.default_rng(0)
    changed = 0
    for episode in range(2):
        obs, _ = wrapped.reset(seed=episode)
        expected = tracker(raw.reset(seed=episode)[0][None], np.array([True]))[0]
        np.testing.assert_array_equal(obs, expected)
        for _ in range(40):
            action = rng.uniform(-1, 1, 2).astype(np.float32)
            obs, _, term, trunc, _ = wrapped.step(action)
            raw_obs, *_ = raw.step(action)
            expected = tracker(raw_obs[None])[0]
            np.testing.assert_array_equal(obs, expected)
            changed += not np.array_equal(obs, raw_obs)
            if term or trunc:
                break
    assert changed > 10  # noise and dropout: the tracks are not the detections


def test_the_vec_env_wrapper_restarts_the_rows_its_env_resets():
    venv = VecTrackEntities(make_vec_env(CONFIG, n_envs=4, seed=3))
    raw = make_vec_env(CONFIG, n_envs=4, seed=3)
    tracker = EntityTracker()
    obs = venv.reset()
    np.testing.assert_array_equal(obs, tracker(raw.reset(), np.ones(4, dtype=bool)))
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(70):  # a horizon of 30: every env resets at least twice
        actions = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        obs, _, dones, infos = venv.step(actions)
        raw_obs, _, raw_dones, raw_infos = raw.step(actions)
        np.testing.assert_array_equal(dones, raw_dones)
        np.testing.assert_array_equal(obs, tracker(raw_obs, dones))
        for info, raw_info in zip(infos, raw_infos, strict=True):
            if "terminal_observation" in info:  # the raw last observation
                np.testing.assert_array_equal(info["terminal_observation"], raw_info["terminal_observation"])
        resets += int(dones.sum())
    assert resets >= 8


def test_the_wrappers_need_the_entities_observation():
    paper = load_domain("agile_partial")
    with pytest.raises(ValueError, match="entities"):
        TrackEntities(RoboSoccerEnv(paper))
    with pytest.raises(ValueError, match="entities"):
        VecTrackEntities(make_vec_env(paper, n_envs=2))
    with pytest.raises(ValueError, match="gain"):
        TrackEntities(RoboSoccerEnv(CONFIG), gain=0.0)
