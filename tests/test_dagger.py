"""DAgger from the MPC: labels, mixing, fitting, save/load, train configs and resume."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_robosoccer import RoboSoccerEnv, make_vec_env
from sb3_robosoccer.agents.inference import FastPolicy
from sb3_robosoccer.agents.models import load_model
from sb3_robosoccer.dagger import DAgger, expert_labels
from sb3_robosoccer.envs.multi_vec_env import make_multi_vec_env
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.planners.mpc import MPCPolicy
from sb3_robosoccer.training.checkpoints import list_checkpoints
from sb3_robosoccer.training.config import parse_train_config
from sb3_robosoccer.training.run import train

SMALL_MPC = {"candidates": 4, "horizon": 3, "hold": 2}


def _inner(env):
    while hasattr(env, "venv"):
        env = env.venv
    return env


def _model(env, **kwargs):
    args = dict(n_steps=3, batch_size=8, gradient_steps=4, expert_kwargs=SMALL_MPC, seed=0, device="cpu")
    return DAgger("MlpPolicy", env, policy_kwargs={"net_arch": [16]}, **(args | kwargs))


def test_mpc_plans_only_the_given_agents():
    env = make_vec_env("dynamic", n_envs=2, seed=1)
    env.reset()
    state = _inner(env).world.state
    every = MPCPolicy("dynamic", **SMALL_MPC)(None, state)
    mask = np.zeros(state.agent_radius.shape, dtype=bool)
    mask[:, 0] = True
    only = MPCPolicy("dynamic", **SMALL_MPC)(None, state, mask)
    assert np.array_equal(only[:, 0], every[:, 0])  # teammates are predicted with the baseline either way
    assert np.all(only[:, 1:] == 0.0) and np.any(every[:, 1:] != 0.0)


def test_labels_are_the_experts_actions_for_agent_0():
    env = make_vec_env("dynamic", n_envs=3, seed=2)
    env.reset()
    labels = expert_labels(env, [MPCPolicy("dynamic", **SMALL_MPC)])
    reference = MPCPolicy("dynamic", **SMALL_MPC)(None, _inner(env).world.state)[:, 0]
    assert labels.shape == (3, 2) and np.array_equal(labels, reference)


def test_learn_aggregates_and_follows_the_beta_schedule():
    env = make_vec_env("simple", n_envs=2, seed=0)
    model = _model(env, beta_start=1.0, beta_decay=0.5)
    assert model.beta == 1.0
    model.learn(2 * 3 * 3)
    assert model.num_timesteps == 18 and model.dataset_size == 18 and model.updates == 3
    assert model.beta == pytest.approx(0.125)
    obs, labels = model.dataset()
    assert obs.shape == (18, *env.observation_space.shape) and labels.shape == (18, 2)
    assert np.all(np.linalg.norm(labels, axis=1) <= 1 + 1e-9)  # the MPC plays full steps at most


def test_dataset_keeps_the_newest_pairs():
    env = make_vec_env("simple", n_envs=2, seed=0)
    model = _model(env, buffer_size=5)
    model.learn(2 * 3 * 2)
    assert model.dataset_size == 5 and model._data_next == 12 % 5


def test_fitting_lowers_the_imitation_loss():
    env = make_vec_env("simple", n_envs=4, seed=0)
    model = _model(env, gradient_steps=0, learning_rate=3e-3)
    model.learn(4 * 3 * 2)
    obs, labels = (th.as_tensor(a) for a in model.dataset())
    before = model.imitation_loss(obs, labels).item()
    model.gradient_steps = 200
    model.train()
    assert model.imitation_loss(obs, labels).item() < 0.5 * before


def test_one_expert_per_domain_of_a_multi_domain_env():
    env = make_multi_vec_env({"simple": 1, "agile": 1}, n_envs=4, seed=0)
    model = _model(env)
    model.learn(4 * 3)
    assert [e.config.name for e in model._experts] == ["simple", "agile"]
    assert model.dataset_size == 12


def test_save_load_predict_and_fast_path(tmp_path):
    env = make_vec_env("simple", n_envs=2, seed=0)
    model = _model(env)
    model.learn(12)
    model.save(tmp_path / "m.zip")
    loaded = load_model(tmp_path / "m.zip")
    assert isinstance(loaded, DAgger) and loaded.dataset_size == 0  # the dataset is not in the file
    obs = env.reset()
    # The mean made large, so the radial clipping (not SB3's per-component one) shows.
    with th.no_grad():
        for m in (model, loaded):
            m.policy.action_net.bias.copy_(th.tensor([3.0, 1.0]))
    a, _ = model.predict(obs, deterministic=True)
    b, _ = loaded.predict(obs, deterministic=True)
    assert np.allclose(a, b) and np.allclose(np.linalg.norm(a, axis=1), 1.0)
    assert np.allclose(FastPolicy.from_model(loaded)(obs), b, atol=1e-5)


def test_env_without_world_state_is_refused():
    env = DummyVecEnv([lambda: RoboSoccerEnv("simple")])
    with pytest.raises(ValueError, match="true world state.*make_vec_env"):
        DAgger("MlpPolicy", env)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"expert": "oracle"}, "expert must be one of"),
        ({"beta_decay": 1.5}, "beta_decay"),
        ({"batch_size": 0}, "batch_size"),
        ({"gradient_steps": -1}, "gradient_steps"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DAgger("MlpPolicy", make_vec_env("simple", n_envs=1), **kwargs)


TINY = {
    "algorithm": "dagger",
    "domain": "agile",
    "domain_overrides": {"observation": {"mode": "relative"}},
    "n_envs": 2,
    "training_steps": 6,
    "seed": 4,
    "checkpoint_every": 2,
    "hyperparams": {"n_steps": 2, "batch_size": 8, "gradient_steps": 3, "expert_kwargs": SMALL_MPC},
    "policy_kwargs": {"net_arch": [16]},
}


def _weights(path):
    return [p.detach().numpy().copy() for p in DAgger.load(path, device="cpu").policy.parameters()]


def test_train_config_and_bit_exact_resume(tmp_path):
    config = parse_train_config(TINY, "tiny")
    full = train(config, tmp_path / "full")
    assert full.num_timesteps == 6 * 2 * 2
    part = tmp_path / "part"
    train(config, part)
    for p in [
        part / "model.zip",
        *part.glob("checkpoints/step_000004*"),
        *part.glob("checkpoints/step_000006*"),
    ]:
        p.unlink()
    assert [s for s, _ in list_checkpoints(part)] == [0, 2]
    train(None, part, resume=True)
    a, b = _weights(part / "model.zip"), _weights(full.model_path)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    # The run's model evaluates like any other, with the observation it was trained on.
    policy, domain, _ = make_policy("model", str(full.model_path), "agile")
    assert domain.observation.mode == "relative"
    frame = evaluate(policy, domain, seeds=[0], problems=1)
    assert len(frame) == 1
