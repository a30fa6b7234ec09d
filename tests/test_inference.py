"""The fast inference path: the same actions as ``model.predict(obs, deterministic=True)``."""

from __future__ import annotations

import copy
import pickle
import threading

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from conftest import load_mlp_model
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from threadpoolctl import ThreadpoolController
from torch import nn

import sb3_robosoccer
from sb3_robosoccer.agents.adapters import ModelPolicy
from sb3_robosoccer.agents.inference import FastPolicy, parameters_version
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import World

# float32 rounding: the two sum the products in another order (and another BLAS kernel
# on another CPU), a few units in the last place of the layers' sums, which reach about
# 10 in the amplified networks below: about 1e-6 on an action near 0 (2e-6 seen on an
# AVX2-only host with SELU).
RTOL, ATOL = 1e-5, 1e-5
UNSUPPORTED = "flat Box observations and MLP policies"


def paper_env():
    return sb3_robosoccer.make_vec_env(load_domain("simple"), n_envs=1, seed=0)


def relative_env():
    domain = load_domain("simple").replace(observation={"mode": "relative"})
    return sb3_robosoccer.make_vec_env(domain, n_envs=1, seed=0)


def amplify(model, factor: float = 300.0):
    """Scale the action layer up: an untrained one (gain 0.01) never leaves the Box."""
    with th.no_grad():
        model.policy.action_net.weight.mul_(factor)
        model.policy.action_net.bias.normal_(0.0, 1.0)
    return model


def observations(space: spaces.Box, n: int = 500, seed: int = 0) -> np.ndarray:
    """Observations inside the space; the second half scaled up (further from the origin)."""
    space = copy.deepcopy(space)
    space.seed(seed)
    obs = np.stack([space.sample() for _ in range(n)]).astype(np.float64)
    obs[n // 2 :] *= 4.0
    return obs


def raw_actions(model, obs: np.ndarray) -> np.ndarray:
    with th.no_grad():
        return model.policy._predict(th.as_tensor(obs, dtype=th.float32), deterministic=True).numpy()


def assert_same_as_predict(model, obs: np.ndarray, fast: FastPolicy | None = None) -> FastPolicy:
    fast = FastPolicy.from_model(model) if fast is None else fast
    expected, _ = model.predict(obs, deterministic=True)
    got = fast(obs)
    assert got.dtype == np.float32 and got.shape == expected.shape
    np.testing.assert_allclose(got, expected, rtol=RTOL, atol=ATOL)
    for row in (0, 1, len(obs) // 2, len(obs) - 1):  # one observation: the 1-D fast path
        one, _ = model.predict(obs[row], deterministic=True)
        got_one = fast(obs[row])
        assert got_one.shape == one.shape == model.action_space.shape
        np.testing.assert_allclose(got_one, one, rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(fast(obs[row].astype(np.float32)), one, rtol=RTOL, atol=ATOL)
    return fast


def clipping_matters(model, obs: np.ndarray, radial: bool, both: bool = True) -> None:
    raw = raw_actions(model, obs)
    outside = np.linalg.norm(raw, axis=1) > 1 if radial else (np.abs(raw) > 1).any(axis=1)
    assert outside.any()
    if both:  # actions inside too, so both branches are checked
        assert not outside.all()


# -- the same actions as predict ------------------------------------------------------------
def test_untrained_batch_mean_reinforce_component_clipping_paper_observations():
    model = amplify(BatchMeanREINFORCE("MlpPolicy", paper_env(), seed=0, device="cpu"))
    assert model.action_clipping == "component" and model.observation_space.shape == (44,)
    obs = observations(model.observation_space)
    clipping_matters(model, obs, radial=False)
    fast = assert_same_as_predict(model, obs)
    assert fast.postprocess == "clip" and [w.shape for w in fast.weights] == [(44, 64), (64, 64), (64, 2)]


def test_batch_mean_reinforce_radial_clipping_relative_observations():
    env = relative_env()
    model = amplify(BatchMeanREINFORCE("MlpPolicy", env, action_clipping="radial", seed=0, device="cpu"))
    assert model.observation_space.shape == (57,)
    obs = observations(model.observation_space)
    clipping_matters(model, obs, radial=True)
    fast = assert_same_as_predict(model, obs)
    assert fast.postprocess == "radial"
    assert np.linalg.norm(fast(obs), axis=1).max() <= 1 + 1e-6


def test_a_trained_mlp_model():
    model = load_mlp_model()
    obs = observations(model.observation_space)
    clipping_matters(model, obs, radial=True, both=False)  # a trained model's raw actions are long
    assert_same_as_predict(model, obs)


def test_ppo_relu_with_separate_policy_and_value_networks():
    model = PPO(
        "MlpPolicy",
        paper_env(),
        policy_kwargs=dict(net_arch=dict(pi=[32, 32], vf=[32]), activation_fn=nn.ReLU),
        seed=0,
        device="cpu",
    )
    amplify(model, 30.0)
    obs = observations(model.observation_space)
    clipping_matters(model, obs, radial=False)
    fast = assert_same_as_predict(model, obs)
    assert [w.shape for w in fast.weights] == [(44, 32), (32, 32), (32, 2)]
    assert [a[0] for a in fast.activations] == ["ReLU", "ReLU"]


@pytest.mark.parametrize(
    "activation", [nn.Tanh, nn.ReLU, nn.ELU, nn.LeakyReLU, nn.SELU, nn.Sigmoid, nn.SiLU, nn.Identity]
)
def test_every_supported_activation(activation):
    model = PPO("MlpPolicy", paper_env(), policy_kwargs=dict(activation_fn=activation), seed=0, device="cpu")
    with th.no_grad():  # larger hidden weights: the activations' negative sides matter
        for module in model.policy.mlp_extractor.policy_net:
            if isinstance(module, nn.Linear):
                module.weight.mul_(3.0)
    amplify(model, 10.0)
    assert_same_as_predict(model, observations(model.observation_space, n=200))


@pytest.mark.parametrize(
    "module", [nn.ELU(alpha=0.3), nn.LeakyReLU(negative_slope=0.2), nn.LeakyReLU(negative_slope=3.0)]
)
def test_activation_parameters_are_read_from_the_modules(module):
    model = PPO("MlpPolicy", paper_env(), policy_kwargs=dict(net_arch=[16]), seed=0, device="cpu")
    model.policy.mlp_extractor.policy_net[1] = module  # as an activation class with these arguments
    with th.no_grad():
        model.policy.mlp_extractor.policy_net[0].weight.mul_(5.0)
    amplify(model, 10.0)
    assert_same_as_predict(model, observations(model.observation_space, n=200))


def test_shared_net_arch_list_unshared_extractor_and_no_hidden_layer():
    for kwargs in (
        dict(net_arch=[24, 24]),
        dict(net_arch=[24], share_features_extractor=False),
        dict(net_arch=dict(pi=[], vf=[8])),
    ):
        model = amplify(PPO("MlpPolicy", paper_env(), policy_kwargs=kwargs, seed=0, device="cpu"), 30.0)
        assert_same_as_predict(model, observations(model.observation_space, n=200))


def test_asymmetric_action_bounds_and_gsde_squashing():
    # Pendulum: 3 observations, one action in [-2, 2]
    for kwargs in (dict(), dict(use_sde=True), dict(use_sde=True, policy_kwargs=dict(squash_output=True))):
        model = amplify(PPO("MlpPolicy", gym.make("Pendulum-v1"), seed=0, device="cpu", **kwargs), 30.0)
        fast = assert_same_as_predict(model, observations(model.observation_space, n=200))
        assert fast.postprocess == ("unscale" if "policy_kwargs" in kwargs else "clip")
        assert fast.squash == ("policy_kwargs" in kwargs)


# -- shapes, dtypes, copies -----------------------------------------------------------------
@pytest.fixture(scope="module")
def default():
    model = load_mlp_model()
    return model, FastPolicy.from_model(model)


def test_shapes_and_dtypes(default):
    model, fast = default
    obs = observations(model.observation_space, n=24)
    expected, _ = model.predict(obs, deterministic=True)
    team = fast(obs.reshape(4, 6, -1))  # (B, A, D) -> (B, A, 2)
    assert team.shape == (4, 6, 2)
    np.testing.assert_allclose(team.reshape(24, 2), expected, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(fast(obs.astype(np.float32)), expected, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(fast(obs[0].tolist()), expected[0], rtol=RTOL, atol=ATOL)  # a list
    np.testing.assert_allclose(fast(obs[:1]), expected[:1], rtol=RTOL, atol=ATOL)  # a batch of one
    np.testing.assert_allclose(fast(obs[:, ::1][::2]), expected[::2], rtol=RTOL, atol=ATOL)  # strided
    assert fast(np.empty((0, obs.shape[1]))).shape == (0, 2)
    with pytest.raises(ValueError, match="observation shape"):
        fast(np.zeros(obs.shape[1] + 1))
    with pytest.raises(ValueError, match="observation shape"):
        fast(np.zeros((3, obs.shape[1] - 1)))


def test_huge_and_nan_observations(default):
    component = amplify(BatchMeanREINFORCE("MlpPolicy", paper_env(), seed=0, device="cpu"))
    for model in (default[0], component):
        obs = observations(model.observation_space, n=4)
        obs[1, :] = 1e30
        obs[2, 5] = -1e30
        assert_same_as_predict(model, obs)
        # predict refuses a NaN (torch's distribution checks); the fast path passes it on
        obs[0, 3] = np.nan
        fast = FastPolicy.from_model(model)
        assert np.isnan(fast(obs[0])).all() and np.isnan(fast(obs)[0]).all()
        assert np.isfinite(fast(obs)[1:]).all()


def test_a_single_action_is_a_fresh_array(default):
    model, fast = default
    obs = observations(model.observation_space, n=2)
    first = fast(obs[0])
    kept = first.copy()
    fast(obs[1])
    np.testing.assert_array_equal(first, kept)


def test_blocks_of_a_large_batch_give_the_same_actions(default):
    model, _ = default
    obs = observations(model.observation_space, n=500)
    whole = FastPolicy.from_model(model)(obs)
    # The same up to the rounding of float32 matrix products, which a BLAS may order
    # differently for another number of rows: a few units in the last place.
    np.testing.assert_allclose(FastPolicy.from_model(model, block_rows=64)(obs), whole, rtol=0, atol=1e-6)


def test_a_batch_gives_the_same_actions_whatever_the_blas_threads():
    """OpenBLAS splits a large product among its threads, which changes the last bits;
    the fast path runs on one, and gives the process's setting back."""
    model = load_mlp_model()
    obs = observations(model.observation_space, n=1000)
    blas = ThreadpoolController().select(user_api="blas")
    with blas.limit(limits=1):
        one = FastPolicy.from_model(model)(obs)
    with blas.limit(limits=2):
        two = FastPolicy.from_model(model)(obs)
        assert {info["num_threads"] for info in blas.info()} == {2}
    np.testing.assert_array_equal(two, one)


def test_threads_share_a_fast_policy(default):
    model, fast = default
    obs = observations(model.observation_space, n=64)
    expected, _ = model.predict(obs, deterministic=True)
    errors = []

    def work() -> None:
        for _ in range(50):
            for i in (0, 17, 63):
                if not np.allclose(fast(obs[i]), expected[i], rtol=RTOL, atol=ATOL):
                    errors.append(i)
            if not np.allclose(fast(obs), expected, rtol=RTOL, atol=ATOL):
                errors.append(-1)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_pickles(default):
    model, fast = default
    obs = observations(model.observation_space, n=8)
    copy = pickle.loads(pickle.dumps(fast))
    np.testing.assert_array_equal(copy(obs), fast(obs))
    np.testing.assert_array_equal(copy(obs[3]), fast(obs[3]))


# -- what the fast path refuses --------------------------------------------------------------
class DictEnv(gym.Env):
    observation_space = spaces.Dict({"a": spaces.Box(-1, 1, (3,)), "b": spaces.Box(-1, 1, (2,))})
    action_space = spaces.Box(-1, 1, (2,))

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


class Doubling(BaseFeaturesExtractor):
    def __init__(self, observation_space: spaces.Box) -> None:
        super().__init__(observation_space, features_dim=int(np.prod(observation_space.shape)))
        self.flatten = nn.Flatten()

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return 2.0 * self.flatten(obs)


class LoudFlatten(FlattenExtractor):  # a subclass may compute anything
    def forward(self, obs: th.Tensor) -> th.Tensor:
        return super().forward(obs) + 1.0


def test_a_dict_observation_is_a_clear_error():
    model = PPO("MultiInputPolicy", DictEnv(), n_steps=8, batch_size=8, seed=0, device="cpu")
    with pytest.raises(ValueError, match=UNSUPPORTED):
        FastPolicy.from_model(model)
    assert ModelPolicy(model).fast is None


@pytest.mark.parametrize("extractor", [Doubling, LoudFlatten])
def test_another_features_extractor_is_an_error_and_model_policy_falls_back(extractor):
    model = amplify(
        PPO("MlpPolicy", paper_env(), policy_kwargs=dict(features_extractor_class=extractor), device="cpu"),
        30.0,
    )
    with pytest.raises(ValueError, match=UNSUPPORTED):
        FastPolicy.from_model(model)
    policy = ModelPolicy(model)
    assert policy.fast is None
    obs, state = team_observations(model)
    expected, _ = model.predict(obs.reshape(-1, obs.shape[-1]), deterministic=True)
    np.testing.assert_array_equal(policy(obs, state), expected.reshape(obs.shape[:2] + (2,)))


def test_other_models_are_errors():
    class Overriding(BatchMeanREINFORCE):
        def predict(self, *args, **kwargs):
            return super().predict(*args, **kwargs)

    with pytest.raises(ValueError, match="overrides predict"):
        FastPolicy.from_model(Overriding("MlpPolicy", paper_env(), seed=0, device="cpu"))
    with pytest.raises(ValueError, match=UNSUPPORTED):
        FastPolicy.from_model(object())


# -- ModelPolicy ------------------------------------------------------------------------------
def team_observations(model, problems: int = 20):
    """Observations of every agent of some problems of the simple domain: (B, A, D)."""
    mode = "relative" if model.observation_space.shape == (57,) else "paper"
    config = load_domain("simple").replace(observation={"mode": mode})
    world = World(config)
    world.reset(np.full(problems, 10), np.arange(problems))
    return observe(config, world.state, world.entities()), world.state


def predicted(model, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
    actions, _ = model.predict(obs.reshape(-1, obs.shape[-1]), deterministic=deterministic)
    return np.asarray(actions, dtype=np.float64).reshape(obs.shape[:2] + (2,))


def test_model_policy_uses_the_fast_path_with_the_same_actions():
    model = load_mlp_model()
    policy = ModelPolicy(model, "default_model")
    assert isinstance(policy.fast, FastPolicy)
    obs, state = team_observations(model)
    actions = policy(obs, state)
    assert actions.dtype == np.float64 and actions.shape == obs.shape[:2] + (2,)
    np.testing.assert_allclose(actions, predicted(model, obs), rtol=RTOL, atol=ATOL)


def test_model_policy_follows_new_weights():
    model = amplify(BatchMeanREINFORCE("MlpPolicy", paper_env(), seed=0, device="cpu"))
    policy = ModelPolicy(model)
    obs, state = team_observations(model)
    before = policy(obs, state)
    version = parameters_version(model)
    with th.no_grad():  # as an optimizer step does
        model.policy.action_net.weight.mul_(-0.5)
    assert parameters_version(model) != version
    after = policy(obs, state)
    assert not np.allclose(after, before)
    np.testing.assert_allclose(after, predicted(model, obs), rtol=RTOL, atol=ATOL)
    other = amplify(BatchMeanREINFORCE("MlpPolicy", paper_env(), seed=1, device="cpu"))
    model.set_parameters(other.get_parameters())
    np.testing.assert_allclose(policy(obs, state), predicted(model, obs), rtol=RTOL, atol=ATOL)


def test_model_policy_samples_through_predict():
    model = load_mlp_model()
    policy = ModelPolicy(model, deterministic=False)
    assert policy.fast is None
    obs, state = team_observations(model)
    th.manual_seed(3)
    sampled = policy(obs, state)
    th.manual_seed(3)
    np.testing.assert_array_equal(sampled, predicted(model, obs, deterministic=False))
