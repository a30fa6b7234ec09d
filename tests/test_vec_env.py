"""The native VecEnv: the same transitions as a DummyVecEnv of Gymnasium envs, SB3 wrappers."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

from sb3_robosoccer import DomainError, RoboSoccerEnv, RoboSoccerVecEnv, make_vec_env


def dummy(domain: str, n: int, seed: int) -> DummyVecEnv:
    venv = DummyVecEnv([lambda: RoboSoccerEnv(domain) for _ in range(n)])
    venv.seed(seed)
    return venv


def info_view(info: dict) -> dict:
    keep = dict(info)
    keep.pop("terminal_observation", None)
    return keep


@pytest.mark.parametrize("domain", ["simple", "large"])
def test_transitions_equal_dummy_vec_env_step_for_step(domain):
    n, seed = 3, 21
    native = RoboSoccerVecEnv(domain, n)
    native.seed(seed)
    reference = dummy(domain, n, seed)
    obs_n, obs_r = native.reset(), reference.reset()
    np.testing.assert_array_equal(obs_n, obs_r)
    assert native.reset_infos == reference.reset_infos
    rng = np.random.default_rng(0)
    episodes_ended = 0
    # Full-speed noisy actions toward the target: episodes terminate and auto-reset.
    for _ in range(260):
        toward = obs_n[:, 2:4] - obs_n[:, 0:2]
        actions = (
            toward / np.linalg.norm(toward, axis=1, keepdims=True) + rng.normal(0, 0.3, (n, 2))
        ).astype(np.float32)
        obs_n, rew_n, done_n, info_n = native.step(actions)
        obs_r, rew_r, done_r, info_r = reference.step(actions)
        np.testing.assert_array_equal(obs_n, obs_r)
        np.testing.assert_allclose(rew_n, rew_r, rtol=1e-6)
        np.testing.assert_array_equal(done_n, done_r)
        for a, b in zip(info_n, info_r, strict=True):
            assert info_view(a) == info_view(b)
            if "terminal_observation" in b:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
        episodes_ended += int(done_n.sum())
    assert episodes_ended >= n  # the comparison went through resets


def test_truncation_flag():
    venv = RoboSoccerVecEnv("simple", 2)
    venv.seed(0)
    venv.reset()
    for _ in range(200):
        _, _, dones, infos = venv.step(np.zeros((2, 2), dtype=np.float32))
    assert dones.all()
    assert all(info["TimeLimit.truncated"] for info in infos)


def test_reset_options_pick_a_problem():
    venv = RoboSoccerVecEnv("dynamic", 2)
    venv.seed(10)
    venv.set_options({"problem": 4})
    venv.reset()
    env = RoboSoccerEnv("dynamic")
    env.reset(seed=11, options={"problem": 4})
    np.testing.assert_array_equal(venv.world.state.agent_pos[1], env.world.state.agent_pos[0])
    assert venv.reset_infos[1] == {"seed": 11, "problem": 4}


def test_score_actions_batched_and_through_env_method():
    venv = make_vec_env("large", n_envs=3, seed=5)  # VecMonitor forwards the method
    venv.reset()
    candidates = np.random.default_rng(2).uniform(-1, 1, (3, 4, 2))
    scores = venv.score_actions(candidates)
    assert scores.shape == (3, 4)
    per_env = venv.env_method("score_actions", candidates[1], indices=[1])
    np.testing.assert_allclose(per_env[0], scores[1])
    state = venv.get_state()
    _, rewards, _, _ = venv.step(candidates[:, 2].astype(np.float32))
    np.testing.assert_allclose(rewards, scores[:, 2], rtol=1e-6)
    venv.set_state(state)
    np.testing.assert_allclose(venv.score_actions(candidates), scores)


def test_env_method_get_and_set_state_per_env():
    venv = RoboSoccerVecEnv("simple", 2)
    venv.seed(1)
    venv.reset()
    (saved,) = venv.env_method("get_state", indices=[0])
    first = [venv.step(np.ones((2, 2), dtype=np.float32))[1][0] for _ in range(5)]
    venv.env_method("set_state", saved, indices=[0])
    again = [venv.step(np.ones((2, 2), dtype=np.float32))[1][0] for _ in range(5)]
    assert first == again
    with pytest.raises(AttributeError, match="supports env_method"):
        venv.env_method("render")
    assert venv.get_attr("config")[0].name == "simple"
    assert venv.env_is_wrapped(VecMonitor) == [False, False]


def test_nan_actions_are_rejected():
    venv = RoboSoccerVecEnv("simple", 2)
    venv.reset()
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[np.nan, 0], [0, 0]], dtype=np.float32))


def test_wrappers_and_ppo_train_on_it():
    venv = VecNormalize(make_vec_env("simple", n_envs=4, seed=0))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(256)
    after = list(model.policy.parameters())
    assert any(not np.allclose(a.detach().numpy(), b.numpy()) for a, b in zip(after, before, strict=True))
    assert model.num_timesteps >= 256


def test_get_images_and_bad_arguments():
    venv = RoboSoccerVecEnv("simple", 2, render_mode="rgb_array")
    venv.reset()
    images = venv.get_images()
    assert len(images) == 2 and images[0].ndim == 3
    with pytest.raises(ValueError, match="n_envs"):
        RoboSoccerVecEnv("simple", 0)


def test_pending_seeds_apply_to_the_next_explicit_reset_only():
    # As in DummyVecEnv: seed() after a reset does not touch automatic resets.
    native, reference = RoboSoccerVecEnv("simple", 2), dummy("simple", 2, 3)
    native.seed(3)
    native.reset(), reference.reset()
    native.seed(99), reference.seed(99)
    for _ in range(200):  # every episode is truncated at 200 and auto-resets
        a = np.zeros((2, 2), dtype=np.float32)
        obs_n, *_ = native.step(a)
        obs_r, *_ = reference.step(a)
    np.testing.assert_array_equal(obs_n, obs_r)
    np.testing.assert_array_equal(native.reset(), reference.reset())


def test_make_vec_env_takes_registered_ids():
    for env_id, domain in [
        ("RoboSoccerLarge-v0", "large"),
        ("sb3_robosoccer:RoboSoccerDynamic-v0", "dynamic"),
    ]:
        venv = make_vec_env(env_id, 4, seed=0)
        assert (
            venv.num_envs == 4 and venv.get_attr("config")[0] == make_vec_env(domain, 1).get_attr("config")[0]
        )
    with pytest.raises(
        DomainError, match=r"unknown domain 'CartPole-v1'.*registered env id \(RoboSoccer-v0, "
    ):
        make_vec_env("CartPole-v1", 2)


def test_shared_attributes_of_the_batched_vec_envs():
    """One get_attr/set_attr for the VecEnv and the team VecEnv: shared attributes only."""
    import pytest

    from sb3_robosoccer import make_team_vec_env
    from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv

    for venv, members in ((RoboSoccerVecEnv("simple", 2), "sub-environments"),
                          (make_team_vec_env("dynamic", n_envs=2, seed=0), "slots")):  # fmt: skip
        venv = getattr(venv, "venv", venv)
        assert venv.get_attr("config", [0])[0].name in ("simple", "dynamic")
        with pytest.raises(AttributeError, match=f"{members} share only config"):
            venv.get_attr("world")
        with pytest.raises(AttributeError, match=f"{members} have no settable attribute 'config'"):
            venv.set_attr("config", None)
