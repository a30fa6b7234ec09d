"""The set and graph features extractors: invariances, masks, any slot count, blocks, SB3."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.policies import EXTRACTORS
from sb3_robosoccer.policies import extractors as ext_module
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT
from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import World


@pytest.fixture(scope="module")
def obs() -> th.Tensor:
    """Entities observations of every agent of 40 agile problems (some slots padding)."""
    config = load_domain("agile").replace(observation={"mode": "entities", "max_entities": 30})
    world = World(config)
    world.reset(0, np.arange(40))
    for _ in range(5):
        world.step(np.ones((40, config.n_agents, 2)) * 0.5)
    o = observe(config, world.state, world.entities())
    return th.as_tensor(o.reshape(-1, o.shape[-1]))


def _extractor(name: str, obs: th.Tensor) -> th.nn.Module:
    th.manual_seed(0)
    space = gym.spaces.Box(-np.inf, np.inf, shape=(obs.shape[1],), dtype=np.float32)
    return EXTRACTORS[name](space).eval()


def _slots(obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    return obs[:, :ENTITY_OWN], obs[:, ENTITY_OWN:].reshape(obs.shape[0], -1, ENTITY_SLOT)


def _join(own: th.Tensor, slots: th.Tensor) -> th.Tensor:
    return th.cat([own, slots.reshape(own.shape[0], -1)], dim=1)


@pytest.mark.parametrize("name", sorted(EXTRACTORS))
def test_the_order_of_the_slots_does_not_matter(name, obs):
    ext = _extractor(name, obs)
    own, slots = _slots(obs)
    perm = th.randperm(slots.shape[1], generator=th.Generator().manual_seed(1))
    with th.no_grad():
        a, b = ext(obs), ext(_join(own, slots[:, perm]))
    assert a.shape == (obs.shape[0], ext.features_dim)
    th.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("name", sorted(EXTRACTORS))
def test_masked_slots_are_never_read_and_more_padding_changes_nothing(name, obs):
    ext = _extractor(name, obs)
    own, slots = _slots(obs)
    padding = slots[..., -1] < 0.5
    assert padding.any() and (~padding).any()
    noisy = slots.clone()
    noisy[padding] = th.randn_like(noisy[padding]) * 5
    noisy[..., -1] = slots[..., -1]  # the mask itself kept
    wider = th.cat([slots, th.zeros(slots.shape[0], 7, ENTITY_SLOT)], dim=1)  # 7 more empty slots
    with th.no_grad():
        a = ext(obs)
        th.testing.assert_close(ext(_join(own, noisy)), a, atol=1e-5, rtol=1e-5)
        th.testing.assert_close(ext(_join(own, wider)), a, atol=1e-5, rtol=1e-5)
    # A real entity does change the output.
    moved = slots.clone()
    moved[~padding] = moved[~padding] + 0.3 * th.sign(moved[~padding]) * (th.arange(ENTITY_SLOT) < 7)
    with th.no_grad():
        assert not th.allclose(ext(_join(own, moved)), a, atol=1e-4)


@pytest.mark.parametrize("name", sorted(EXTRACTORS))
def test_inference_in_blocks_gives_the_same_numbers(name, obs, monkeypatch):
    monkeypatch.setattr(ext_module, "INFERENCE_BLOCK", 16)
    ext = _extractor(name, obs)
    whole = ext(obs)  # gradients on: one pass
    with th.no_grad():
        blocks = ext(obs)
    th.testing.assert_close(blocks, whole.detach(), atol=1e-6, rtol=1e-6)


@pytest.mark.parametrize("name", sorted(EXTRACTORS))
def test_an_agent_that_sees_nothing_gets_a_finite_output(name, obs):
    ext = _extractor(name, obs)
    own, slots = _slots(obs)
    empty = th.zeros_like(slots)
    with th.no_grad():
        out = ext(_join(own, empty))
        one = ext(_join(own, th.cat([slots[:, :1], empty[:, 1:]], dim=1)))  # one entity seen
    assert th.isfinite(out).all() and th.isfinite(one).all()


@pytest.mark.parametrize("name", sorted(EXTRACTORS))
def test_ppo_trains_saves_and_loads_with_each_extractor(name, tmp_path):
    env = make_vec_env(load_domain("agile").replace(observation={"mode": "entities"}), n_envs=2, seed=0)
    kwargs = {"features_extractor_class": EXTRACTORS[name], "net_arch": [16]}
    model = PPO(
        "MlpPolicy", env, n_steps=8, batch_size=8, n_epochs=1, policy_kwargs=kwargs, seed=0, device="cpu"
    )
    model.learn(16)
    model.save(tmp_path / "m.zip")
    loaded = PPO.load(tmp_path / "m.zip", device="cpu")
    o = env.reset()
    np.testing.assert_allclose(
        loaded.predict(o, deterministic=True)[0], model.predict(o, deterministic=True)[0], atol=1e-6
    )


def test_the_graph_adjacency_is_the_masked_normalised_gaussian(obs):
    ext = _extractor("graph", obs)
    _, slots, mask = ext_module.split_entities(obs)
    nodes = th.cat([th.ones_like(mask[:, :1]), mask], dim=1)
    pos = th.cat([th.zeros_like(slots[:, :1, :2]), slots[..., :2]], dim=1)
    with th.no_grad():
        weight, geometry = ext.adjacency(pos, nodes)
    # The reference, directly: Gaussian of the pairwise distances, absent columns 0.
    reference = th.exp(-(th.cdist(pos.double(), pos.double()) ** 2) / ext.length_scale**2)
    reference = reference * nodes.unsqueeze(1)
    reference = reference / reference.sum(-1, keepdim=True)
    present = nodes.unsqueeze(-1).expand_as(weight)
    th.testing.assert_close(weight[present].double(), reference[present], atol=1e-5, rtol=1e-4)
    to_present_from_absent = nodes.unsqueeze(-1) & ~nodes.unsqueeze(1)
    assert (weight[to_present_from_absent] == 0).all()  # an absent node sends nothing, exactly
    offset = th.einsum("bij,bijk->bik", reference, pos.double().unsqueeze(1) - pos.double().unsqueeze(2))
    mean_sq = (reference * th.cdist(pos.double(), pos.double()) ** 2).sum(-1)
    th.testing.assert_close(geometry[nodes][:, :2].double(), offset[nodes], atol=1e-4, rtol=1e-4)
    th.testing.assert_close(geometry[nodes][:, 2].double(), mean_sq[nodes], atol=1e-4, rtol=1e-4)
    assert (~mask).any() and th.isfinite(weight).all() and th.isfinite(geometry).all()
