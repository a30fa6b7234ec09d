"""Features extractors over the ``entities`` observation: sets and graphs of entities.

Each is an SB3 :class:`~stable_baselines3.common.torch_layers.BaseFeaturesExtractor` of
the flat ``entities`` observation (:mod:`sb3_robosoccer.sim.observation`): the agent's own
13 features, then S slots of 13 features each, the last a mask. The number of slots is
read off the observation space, and nothing in the networks depends on it, so a policy
trained with S slots runs on observations of any other S (train small, test big) once
the observation is built with that many slots. Entities whose mask is 0 (padding, an
entity out of sensing range, a teammate done) never reach the output: every pooling,
attention and message is masked.

- :class:`DeepSetsExtractor`: ``rho([own, pool_j phi(slot_j)])``, pooling masked mean
  and max (Zaheer et al., "Deep Sets", 2017).
- :class:`EntityAttentionExtractor`: the agent's embedding attends over its entities'
  embeddings, masked multi-head attention plus a learned "nothing seen" token so that
  an agent that sees no entity still gets a defined output.
- :class:`EntityGraphExtractor`: message passing over the graph whose nodes are the
  agent and all its entities, every pair linked with a weight that decays with their
  distance; messages carry the neighbours' states and the weighted relative geometry;
  ``n_layers`` residual rounds, then the agent node's state and a masked mean of the
  others. This is the graph network the paper's future work proposes; a few lines of
  torch (two batched matrix products a round) do it, so torch-geometric would add a
  dependency without earning its place.

Default sizes are chosen for batched inference within 20 us per agent on one core at
1024 agents and 44 slots (``benchmarks/bench_extractors.py``).
"""

from __future__ import annotations

import math

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT

__all__ = ["DeepSetsExtractor", "EntityAttentionExtractor", "EntityGraphExtractor", "split_entities"]


def split_entities(obs: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
    """``entities`` observations (B, 13 + 13 S) -> own (B, 13), slots (B, S, 12), mask (B, S)."""
    own = obs[:, :ENTITY_OWN]
    slots = obs[:, ENTITY_OWN:].reshape(obs.shape[0], -1, ENTITY_SLOT)
    return own, slots[..., :-1], slots[..., -1] > 0.5


def _slots_of(observation_space: gym.spaces.Box) -> int:
    size = int(observation_space.shape[0])
    if len(observation_space.shape) != 1 or (size - ENTITY_OWN) % ENTITY_SLOT or size <= ENTITY_OWN:
        raise ValueError(
            f"an entity features extractor needs the entities observation mode "
            f"({ENTITY_OWN} + {ENTITY_SLOT} x slots numbers), got shape {observation_space.shape}"
        )
    return (size - ENTITY_OWN) // ENTITY_SLOT


def _mlp(sizes: list[int], activation: type[nn.Module] = nn.ReLU) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        layers.append(activation())
    return nn.Sequential(*layers)


#: The graph's log edge weight below which an edge weighs exactly 0 (e^-80 is about
#: 1.8e-35, above float32's smallest normal number).
WEIGHT_FLOOR = -80.0

#: Rows per block in inference: the intermediates of a block of 128 agents with a few
#: dozen slots stay in the cache, which makes batched inference about twice as fast.
INFERENCE_BLOCK = 128


class _EntityExtractor(BaseFeaturesExtractor):
    """Runs :meth:`encode` on the observations, in blocks of :data:`INFERENCE_BLOCK` rows
    when no gradient is recorded (the same numbers: every row is encoded on its own)."""

    def forward(self, obs: th.Tensor) -> th.Tensor:
        if th.is_grad_enabled() or obs.shape[0] <= INFERENCE_BLOCK:
            return self.encode(obs)
        return th.cat([self.encode(block) for block in obs.split(INFERENCE_BLOCK)])

    def encode(self, obs: th.Tensor) -> th.Tensor:
        raise NotImplementedError


def _masked_mean(x: th.Tensor, mask: th.Tensor) -> th.Tensor:
    """(B, S, F) with mask (B, S) -> (B, F); 0 where nothing is unmasked."""
    w = mask.to(x.dtype).unsqueeze(-1)
    return (x * w).sum(1) / w.sum(1).clamp(min=1.0)


class DeepSetsExtractor(_EntityExtractor):
    """A permutation-invariant set encoder: every entity through ``phi``, pooled, then ``rho``.

    :param observation_space: an ``entities`` observation space
    :param features_dim: the output size
    :param embed_dim: ``phi``'s output (the per-entity embedding)
    :param hidden: ``phi``'s hidden layer
    :param pooling: ``"mean"``, ``"max"`` or ``"meanmax"`` (both, concatenated)
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        features_dim: int = 64,
        embed_dim: int = 32,
        hidden: int = 32,
        pooling: str = "meanmax",
    ) -> None:
        super().__init__(observation_space, features_dim)
        _slots_of(observation_space)
        if pooling not in ("mean", "max", "meanmax"):
            raise ValueError(f"pooling must be mean, max or meanmax, got {pooling!r}")
        self.pooling = pooling
        self.phi = _mlp([ENTITY_SLOT - 1, hidden, embed_dim])
        pooled = embed_dim * (2 if pooling == "meanmax" else 1)
        self.rho = _mlp([ENTITY_OWN + pooled, features_dim, features_dim])

    def encode(self, obs: th.Tensor) -> th.Tensor:
        own, slots, mask = split_entities(obs)
        h = self.phi(slots)
        parts = []
        if self.pooling in ("mean", "meanmax"):
            parts.append(_masked_mean(h, mask))
        if self.pooling in ("max", "meanmax"):
            hidden = h.masked_fill(~mask.unsqueeze(-1), float("-inf")).amax(1)
            parts.append(th.where(mask.any(1, keepdim=True), hidden, th.zeros_like(hidden)))
        return self.rho(th.cat([own, *parts], dim=-1))


class EntityAttentionExtractor(_EntityExtractor):
    """The agent attends over its entities: masked multi-head attention.

    The query is the embedding of the agent's own features; keys and values are the
    entities' embeddings and a learned "nothing seen" token (never masked).

    :param observation_space: an ``entities`` observation space
    :param features_dim: the output size
    :param embed_dim: the attention's width (a multiple of ``n_heads``)
    :param n_heads: attention heads
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        features_dim: int = 64,
        embed_dim: int = 32,
        n_heads: int = 4,
    ) -> None:
        super().__init__(observation_space, features_dim)
        _slots_of(observation_space)
        self.own = _mlp([ENTITY_OWN, embed_dim, embed_dim])
        self.entity = _mlp([ENTITY_SLOT - 1, embed_dim, embed_dim])
        self.empty = nn.Parameter(th.zeros(1, 1, embed_dim))
        self.attention = nn.MultiheadAttention(embed_dim, n_heads, batch_first=True)
        self.out = _mlp([2 * embed_dim, features_dim])

    def encode(self, obs: th.Tensor) -> th.Tensor:
        own, slots, mask = split_entities(obs)
        query = self.own(own).unsqueeze(1)
        keys = th.cat([self.empty.expand(obs.shape[0], 1, -1), self.entity(slots)], dim=1)
        ignore = th.cat([th.zeros_like(mask[:, :1]), ~mask], dim=1)
        attended, _ = self.attention(query, keys, keys, key_padding_mask=ignore, need_weights=False)
        return self.out(th.cat([query, attended], dim=-1).squeeze(1))


class EntityGraphExtractor(_EntityExtractor):
    """Message passing over the graph of the agent and all its entities, weighted by distance.

    Node 0 is the agent (at the origin of its egocentric frame), nodes 1..S its
    entities; every pair of present nodes is linked, self-loops included, with the
    Gaussian weight ``a_ij = exp(-|p_i - p_j|^2 / length_scale^2)`` normalised over j
    (masked nodes weigh exactly 0: they are placed far away; so does any edge whose
    weight is below e^-80), so that near entities
    dominate a node's messages (SchNet- and GCN-like). A round updates every node as

        h_i <- h_i + relu(U h_i + sum_j a_ij V h_j + W g_i),

    with ``g_i = (sum_j a_ij (p_j - p_i), sum_j a_ij |p_j - p_i|^2)`` the weighted relative
    geometry. ``n_layers`` rounds, then the output reads the agent node and the masked
    mean of all nodes. The adjacency is one batched matrix product and one exponential,
    the aggregation one batched product per round (no gather, no top-k, no square
    root), which is what keeps batched inference within 20 us per agent; the graph
    network the paper's future work proposes, in a few lines of torch (so
    torch-geometric would add a dependency without earning its place).

    :param observation_space: an ``entities`` observation space
    :param features_dim: the output size
    :param embed_dim: node state size
    :param n_layers: rounds of message passing
    :param length_scale: distance (field-scaled units, as in the observation: 2 / field
        length per metre) at which an edge's weight falls to 1/e
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        features_dim: int = 64,
        embed_dim: int = 16,
        n_layers: int = 2,
        length_scale: float = 0.2,
    ) -> None:
        super().__init__(observation_space, features_dim)
        _slots_of(observation_space)
        if n_layers < 1 or not length_scale > 0:
            raise ValueError(f"n_layers must be >= 1 and length_scale > 0, got {n_layers} and {length_scale}")
        self.length_scale = float(length_scale)
        self.own = _mlp([ENTITY_OWN, embed_dim])
        self.entity = _mlp([ENTITY_SLOT - 1, embed_dim])
        # U h_i + W g_i as one layer of [h_i, g_i] (g_i: the weighted geometry, 3 numbers).
        self.receiver = nn.ModuleList(nn.Linear(embed_dim + 3, embed_dim) for _ in range(n_layers))
        self.sender = nn.ModuleList(nn.Linear(embed_dim, embed_dim, bias=False) for _ in range(n_layers))
        self.out = _mlp([2 * embed_dim, features_dim])

    def adjacency(self, pos: th.Tensor, nodes: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Row-normalised Gaussian weights of (B, n, 2) positions and the geometry g.

        :return: ``(a (B, n, n), g (B, n, 3))``; a masked node's column is exactly 0
        """
        # A masked node sits at least 20 length scales beyond the field (positions are
        # within a few units): its weight exp(-(20 + ...)^2) underflows to exactly 0.
        far = 20.0 * self.length_scale + 20.0
        pos = pos.masked_fill(~nodes.unsqueeze(-1), far)
        sq = (pos * pos).sum(-1, keepdim=True)  # (B, n, 1)
        inv = 1.0 / self.length_scale**2
        # -|p_i - p_j|^2 / l^2 = (2 p_i.p_j - |p_i|^2 - |p_j|^2) / l^2, clamped at 0 against
        # rounding, and at WEIGHT_FLOOR, whose weight is then subtracted: a weight below
        # e^-80 is exactly 0 instead of a subnormal number (which would slow every product).
        logits = th.baddbmm((sq + sq.transpose(1, 2)).mul_(-inv), pos, pos.transpose(1, 2), alpha=2.0 * inv)
        weight = logits.clamp_(min=WEIGHT_FLOOR, max=0.0).exp_().sub_(math.exp(WEIGHT_FLOOR))
        weight = weight.div_(weight.sum(-1, keepdim=True))  # about the self-loop's 1 or more in a present row
        moments = th.bmm(weight, th.cat([pos, sq], dim=-1))  # sum_j a_ij (p_j, |p_j|^2)
        mean_sq = moments[..., 2:] - 2.0 * (pos * moments[..., :2]).sum(-1, keepdim=True) + sq
        return weight, th.cat([moments[..., :2] - pos, mean_sq], dim=-1)

    def encode(self, obs: th.Tensor) -> th.Tensor:
        own, slots, mask = split_entities(obs)
        h = th.cat([self.own(own).unsqueeze(1), self.entity(slots)], dim=1)  # (B, n = 1 + S, F)
        nodes = th.cat([th.ones_like(mask[:, :1]), mask], dim=1)  # the agent node is always there
        pos = th.cat([th.zeros_like(slots[:, :1, :2]), slots[..., :2]], dim=1)  # (B, n, 2)
        weight, geometry = self.adjacency(pos, nodes)
        for receiver, sender in zip(self.receiver, self.sender, strict=True):
            own_part = receiver(th.cat([h, geometry], dim=-1))
            h = h + th.relu(th.baddbmm(own_part, weight, sender(h)))
        return self.out(th.cat([h[:, 0], _masked_mean(h, nodes)], dim=-1))
