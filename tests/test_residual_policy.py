"""StraightLineResidualPolicy: the straight line before training, a residual after."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.agents.models import load_model
from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.policies import TARGET_INDICES, StraightLineResidualPolicy
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.training.config import parse_train_config
from sb3_robosoccer.training.run import train


def _env(mode: str, n: int = 4):
    return make_vec_env(load_domain("dynamic").replace(observation={"mode": mode}), n_envs=n, seed=5)


def _world(env):
    while hasattr(env, "venv"):
        env = env.venv
    return env.world


@pytest.mark.parametrize("mode", ["relative", "entities"])
def test_untrained_policy_is_the_straight_line(mode):
    env = _env(mode)
    model = BatchMeanREINFORCE(
        StraightLineResidualPolicy,
        env,
        action_clipping="radial",
        policy_kwargs={"target_indices": TARGET_INDICES[mode]},
        seed=0,
    )
    obs = env.reset()
    actions, _ = model.predict(obs, deterministic=True)
    straight = baseline_actions(_world(env).state)[:, 0]
    straight /= np.linalg.norm(straight, axis=1, keepdims=True)
    assert np.allclose(actions, straight, atol=1e-6)


def test_residual_trains_with_ppo_and_round_trips(tmp_path):
    env = _env("relative", 2)
    model = PPO(StraightLineResidualPolicy, env, n_steps=8, batch_size=8, n_epochs=2, seed=0, device="cpu")
    obs = env.reset()
    before = model.policy.get_distribution(th.as_tensor(obs)).mode().detach().numpy()
    model.learn(16)
    after = model.policy.get_distribution(th.as_tensor(obs)).mode().detach().numpy()
    assert not np.allclose(before, after)  # the residual moved
    model.robosoccer_observation = {"mode": "relative", "n_closest": 10}  # what train() records
    model.save(tmp_path / "m.zip")
    loaded = load_model(tmp_path / "m.zip")
    assert isinstance(loaded.policy, StraightLineResidualPolicy) and loaded.policy.target_indices == (2, 3)
    a, _ = loaded.predict(obs, deterministic=True)
    b, _ = model.predict(obs, deterministic=True)
    assert np.allclose(a, b)
    # evaluate() takes it through predict (the fast path refuses the overridden distribution).
    policy, _, _ = make_policy("model", str(tmp_path / "m.zip"), "dynamic")
    assert policy.name and type(policy).__name__ == "ModelPolicy"


def test_target_indices_outside_the_observation():
    with pytest.raises(ValueError, match="outside the observation"):
        PPO(StraightLineResidualPolicy, _env("relative", 1), policy_kwargs={"target_indices": (2, 999)})


def test_train_config_fills_the_indices_from_the_mode(tmp_path):
    base = {
        "algorithm": "batch_mean_reinforce",
        "domain": "simple",
        "n_envs": 2,
        "training_steps": 2,
        "policy": "ResidualMlpPolicy",
        "hyperparams": {"n_steps": 2, "action_clipping": "radial"},
    }
    with pytest.raises(ConfigError, match="policy.*relative or entities observation mode"):
        parse_train_config(base, "cfg")
    config = parse_train_config({**base, "domain_overrides": {"observation": {"mode": "entities"}}}, "cfg")
    result = train(config, tmp_path / "run")
    model = load_model(result.model_path)
    assert model.policy.target_indices == TARGET_INDICES["entities"]
    with pytest.raises(ConfigError, match="policy: must be one of.*ResidualMlpPolicy"):
        parse_train_config({**base, "policy": "CnnPolicy"}, "cfg")
