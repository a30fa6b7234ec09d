"""Features extractors over the ``entities`` observation: sets and graphs of entities.

Each is an SB3 :class:`~stable_baselines3.common.torch_layers.BaseFeaturesExtractor` of
the flat ``entities`` observation (:mod:`sb3_robosoccer.observation`): the agent's own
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
  agent and its entities, each node linked to its ``k`` nearest nodes (by the entities'
  relative positions); edges carry the relative offset and distance; ``n_layers``
  rounds of residual mean aggregation, then the agent node's state and a masked mean of
  the others. This is the graph network the paper's future work proposes; a few lines
  of torch do it (k-nearest neighbours on at most a few dozen nodes), so
  torch-geometric would add a dependency without earning its place.
"""

from __future__ import annotations

import gymnasium as gym
import torch as th
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sb3_robosoccer.kernels import ENTITY_OWN, ENTITY_SLOT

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


def _masked_mean(x: th.Tensor, mask: th.Tensor) -> th.Tensor:
    """(B, S, F) with mask (B, S) -> (B, F); 0 where nothing is unmasked."""
    w = mask.to(x.dtype).unsqueeze(-1)
    return (x * w).sum(1) / w.sum(1).clamp(min=1.0)


class DeepSetsExtractor(BaseFeaturesExtractor):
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
        features_dim: int = 128,
        embed_dim: int = 64,
        hidden: int = 64,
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

    def forward(self, obs: th.Tensor) -> th.Tensor:
        own, slots, mask = split_entities(obs)
        h = self.phi(slots)
        parts = []
        if self.pooling in ("mean", "meanmax"):
            parts.append(_masked_mean(h, mask))
        if self.pooling in ("max", "meanmax"):
            hidden = h.masked_fill(~mask.unsqueeze(-1), float("-inf")).amax(1)
            parts.append(th.where(mask.any(1, keepdim=True), hidden, th.zeros_like(hidden)))
        return self.rho(th.cat([own, *parts], dim=-1))


class EntityAttentionExtractor(BaseFeaturesExtractor):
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
        features_dim: int = 128,
        embed_dim: int = 64,
        n_heads: int = 4,
    ) -> None:
        super().__init__(observation_space, features_dim)
        _slots_of(observation_space)
        self.own = _mlp([ENTITY_OWN, embed_dim, embed_dim])
        self.entity = _mlp([ENTITY_SLOT - 1, embed_dim, embed_dim])
        self.empty = nn.Parameter(th.zeros(1, 1, embed_dim))
        self.attention = nn.MultiheadAttention(embed_dim, n_heads, batch_first=True)
        self.out = _mlp([2 * embed_dim, features_dim])

    def forward(self, obs: th.Tensor) -> th.Tensor:
        own, slots, mask = split_entities(obs)
        query = self.own(own).unsqueeze(1)
        keys = th.cat([self.empty.expand(obs.shape[0], 1, -1), self.entity(slots)], dim=1)
        ignore = th.cat([th.zeros_like(mask[:, :1]), ~mask], dim=1)
        attended, _ = self.attention(query, keys, keys, key_padding_mask=ignore, need_weights=False)
        return self.out(th.cat([query, attended], dim=-1).squeeze(1))


class EntityGraphExtractor(BaseFeaturesExtractor):
    """Message passing over the k-nearest-neighbour graph of the agent and its entities.

    Node 0 is the agent (at the origin of its egocentric frame), nodes 1..S its entities.
    Every node i receives from each of its ``k`` nearest unmasked nodes j (itself
    excluded) the message ``relu(U h_i + V h_j + W [dx, dy, d]_ij)``, averages them and
    adds ``Q`` of the mean to its state (``n_layers`` rounds, residual). ``U h`` and
    ``V h`` are computed once per node, so a round costs one gather and an addition per
    edge. The output reads the agent node and the masked mean of all nodes.

    :param observation_space: an ``entities`` observation space
    :param features_dim: the output size
    :param embed_dim: node state size
    :param n_layers: rounds of message passing
    :param k: neighbours per node (at most the number of nodes less one)
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        features_dim: int = 128,
        embed_dim: int = 48,
        n_layers: int = 2,
        k: int = 6,
    ) -> None:
        super().__init__(observation_space, features_dim)
        _slots_of(observation_space)
        if n_layers < 1 or k < 1:
            raise ValueError(f"n_layers and k must be >= 1, got {n_layers} and {k}")
        self.k = k
        self.own = _mlp([ENTITY_OWN, embed_dim])
        self.entity = _mlp([ENTITY_SLOT - 1, embed_dim])
        self.receiver = nn.ModuleList(nn.Linear(embed_dim, embed_dim) for _ in range(n_layers))
        self.sender = nn.ModuleList(nn.Linear(embed_dim, embed_dim, bias=False) for _ in range(n_layers))
        self.geometry = nn.ModuleList(nn.Linear(3, embed_dim, bias=False) for _ in range(n_layers))
        self.update = nn.ModuleList(nn.Linear(embed_dim, embed_dim) for _ in range(n_layers))
        self.out = _mlp([2 * embed_dim, features_dim])

    def forward(self, obs: th.Tensor) -> th.Tensor:
        own, slots, mask = split_entities(obs)
        B = obs.shape[0]
        h = th.cat([self.own(own).unsqueeze(1), self.entity(slots)], dim=1)  # (B, n = 1 + S, F)
        nodes = th.cat([th.ones_like(mask[:, :1]), mask], dim=1)  # the agent node is always there
        pos = th.cat([th.zeros_like(slots[:, :1, :2]), slots[..., :2]], dim=1)  # (B, n, 2)
        n = pos.shape[1]
        k = min(self.k, n - 1)
        blocked = ~nodes.unsqueeze(1) | th.eye(n, dtype=th.bool, device=obs.device).unsqueeze(0)
        dist, idx = th.cdist(pos, pos).masked_fill(blocked, float("inf")).topk(k, dim=-1, largest=False)
        edge = (th.isfinite(dist) & nodes.unsqueeze(-1)).to(h.dtype).unsqueeze(-1)  # (B, n, k, 1)
        flat = (idx + th.arange(B, device=obs.device).view(B, 1, 1) * n).reshape(-1)
        offset = pos.reshape(B * n, 2)[flat].view(B, n, k, 2) - pos.unsqueeze(2)
        geometry = th.cat([offset, th.nan_to_num(dist, posinf=0.0).unsqueeze(-1)], dim=-1) * edge
        count = edge.sum(2).clamp(min=1.0)
        for receiver, sender, geo, update in zip(
            self.receiver, self.sender, self.geometry, self.update, strict=True
        ):
            sent = sender(h).reshape(B * n, -1)[flat].view(B, n, k, -1)
            m = th.relu(receiver(h).unsqueeze(2) + sent + geo(geometry))
            h = h + update((m * edge).sum(2) / count)
        return self.out(th.cat([h[:, 0], _masked_mean(h, nodes)], dim=-1))
