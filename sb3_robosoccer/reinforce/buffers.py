"""Rollout buffers and advantages of :class:`~sb3_robosoccer.reinforce.BatchMeanREINFORCE`.

Both buffers hand :meth:`BatchMeanREINFORCE.train` the same thing, a
:class:`BatchMeanSamples` of rows (observation, action, advantage), so one loss serves
both modes:

- :class:`BranchRolloutBuffer` (``advantage="branch"``): per decision and env, the state
  and its K sampled actions with their one-step rewards; the advantage of each is its
  reward minus the mean of the K (:func:`batch_mean_advantages`). Its groups are the
  states, each with its K samples: the policy is evaluated once per state.
- :class:`EpisodeRolloutBuffer` (``advantage="episode"``): per env, K whole rollouts
  from one start state; the advantage of a step is its discounted return minus the mean
  of the returns of the K rollouts at the same time step (:func:`episode_advantages`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces

__all__ = [
    "BatchMeanSamples",
    "BranchRolloutBuffer",
    "EpisodeRolloutBuffer",
    "batch_mean_advantages",
    "discounted_returns",
    "episode_advantages",
]

#: Added to the per-state standard deviation when advantages are normalized.
NORMALIZE_EPS = 1e-8


class BatchMeanSamples(NamedTuple):
    """The samples of one update, grouped by state: ``log pi(actions[s, g] | observations[s])``
    is weighted by ``advantages[s, g]``, so the policy is evaluated once per state.

    :param observations: (S, *obs_shape)
    :param actions: (S, G, act_dim) the raw (unclipped) samples of the policy in each state
    :param advantages: (S, G)
    :param choices: (S, G) the indices of the moves, for a policy that chooses among a
        finite set of moves (``None`` for a Gaussian policy)
    """

    observations: th.Tensor
    actions: th.Tensor
    advantages: th.Tensor
    choices: th.Tensor | None = None


def batch_mean_advantages(rewards: np.ndarray, normalize: bool = False) -> np.ndarray:
    """The paper's batch-mean advantages of K samples per state.

    :param rewards: (..., K) the rewards of the K actions sampled in each state
    :param normalize: divide each state's advantages by the standard deviation of its K
        rewards (plus ``1e-8``): per-state normalization
    :return: (..., K) ``rewards - mean_K(rewards)``; every state's K advantages sum to 0
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    advantages = rewards - rewards.mean(axis=-1, keepdims=True)
    if normalize:
        advantages = advantages / (rewards.std(axis=-1, keepdims=True) + NORMALIZE_EPS)
    return advantages


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """``G_t = sum_{j >= t} gamma^(j - t) r_j`` of one rollout (no bootstrap at its end)."""
    rewards = np.asarray(rewards, dtype=np.float64)
    returns = np.empty_like(rewards)
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        returns[t] = running
    return returns


def episode_advantages(rewards: list[np.ndarray], gamma: float, normalize: bool = False) -> list[np.ndarray]:
    """Advantages of K rollouts from one start state: return minus the mean over rollouts.

    Rollouts may differ in length. At time step ``t`` only the rollouts that lasted past
    ``t`` count: the mean (and, with ``normalize``, the standard deviation) is over them,
    so a step that only one rollout reached gets advantage 0.

    :param rewards: K reward sequences, one per rollout
    :param gamma: discount factor
    :param normalize: divide by the per-time-step standard deviation of the returns (+ 1e-8)
    :return: K advantage sequences, each as long as its rollout
    """
    returns = [discounted_returns(r, gamma) for r in rewards]
    lengths = np.array([len(g) for g in returns])
    horizon = int(lengths.max(initial=0))
    padded = np.zeros((len(returns), horizon))
    for k, g in enumerate(returns):
        padded[k, : len(g)] = g
    mask = np.arange(horizon)[None, :] < lengths[:, None]
    count = mask.sum(axis=0)
    mean = np.where(mask, padded, 0.0).sum(axis=0) / np.maximum(count, 1)
    advantages = np.where(mask, padded - mean, 0.0)
    if normalize:
        std = np.sqrt((advantages**2).sum(axis=0) / np.maximum(count, 1))
        advantages = advantages / (std + NORMALIZE_EPS)
    return [advantages[k, :n] for k, n in enumerate(lengths)]


def _obs_shape(observation_space: spaces.Space) -> tuple[int, ...]:
    if not isinstance(observation_space, spaces.Box):
        raise TypeError(f"BatchMeanREINFORCE needs a Box observation space, got {observation_space}")
    return observation_space.shape


class BranchRolloutBuffer:
    """``n_steps`` decisions of ``n_envs`` envs, each with K sampled actions and their rewards.

    :param n_steps: decisions per env per update
    :param n_envs: envs stepped together
    :param n_action_samples: K, actions sampled per state
    :param observation_space: a ``Box``
    :param action_space: a ``Box``
    :param device: where :meth:`get` puts its tensors
    """

    def __init__(
        self,
        n_steps: int,
        n_envs: int,
        n_action_samples: int,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        device: th.device | str = "cpu",
    ) -> None:
        self.n_steps = n_steps
        self.n_envs = n_envs
        self.n_action_samples = n_action_samples
        self.obs_shape = _obs_shape(observation_space)
        self.action_dim = int(np.prod(action_space.shape))
        self.device = th.device(device)
        self.reset()

    def reset(self) -> None:
        S, E, K = self.n_steps, self.n_envs, self.n_action_samples
        self.observations = np.zeros((S, E, *self.obs_shape), dtype=np.float32)
        self.actions = np.zeros((S, E, K, self.action_dim), dtype=np.float32)
        self.rewards = np.zeros((S, E, K), dtype=np.float64)
        self.advantages = np.zeros((S, E, K), dtype=np.float64)
        self.choices: np.ndarray | None = None
        self.pos = 0

    @property
    def full(self) -> bool:
        return self.pos == self.n_steps

    def add(
        self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, choices: np.ndarray | None = None
    ) -> None:
        """Record one decision of every env.

        :param obs: (n_envs, *obs_shape) the state the K actions were sampled in
        :param actions: (n_envs, K, act_dim) the raw samples
        :param rewards: (n_envs, K) their rewards
        :param choices: (n_envs, K) the indices of the moves (a policy of finite moves)
        """
        if self.full:
            raise RuntimeError("the buffer is full: call reset() first")
        self.observations[self.pos] = np.asarray(obs).reshape(self.n_envs, *self.obs_shape)
        self.actions[self.pos] = np.asarray(actions).reshape(self.n_envs, self.n_action_samples, -1)
        self.rewards[self.pos] = rewards
        if choices is not None:
            if self.choices is None:
                self.choices = np.zeros(self.rewards.shape, dtype=np.int64)
            self.choices[self.pos] = choices
        self.pos += 1

    def compute_advantages(self, normalize: bool = False) -> None:
        """Batch-mean advantages of every recorded state (:func:`batch_mean_advantages`)."""
        self.advantages[: self.pos] = batch_mean_advantages(self.rewards[: self.pos], normalize)

    def get(self) -> BatchMeanSamples:
        """Every recorded state (step-major, then env) with its K samples (G = K)."""
        K = self.n_action_samples
        to = self._to_torch
        return BatchMeanSamples(
            observations=to(self.observations[: self.pos].reshape(-1, *self.obs_shape)),
            actions=to(self.actions[: self.pos].reshape(-1, K, self.action_dim)),
            advantages=to(self.advantages[: self.pos].reshape(-1, K)),
            choices=None
            if self.choices is None
            else th.as_tensor(self.choices[: self.pos].reshape(-1, K), device=self.device),
        )

    def _to_torch(self, array: np.ndarray) -> th.Tensor:
        return th.as_tensor(np.ascontiguousarray(array, dtype=np.float32), device=self.device)


class EpisodeRolloutBuffer:
    """K rollouts of each of ``n_envs`` envs, every env's K from its own start state.

    :param n_envs: envs stepped together
    :param n_action_samples: K, rollouts per start state
    :param observation_space: a ``Box``
    :param action_space: a ``Box``
    :param gamma: discount factor of the returns
    :param device: where :meth:`get` puts its tensors
    """

    def __init__(
        self,
        n_envs: int,
        n_action_samples: int,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        gamma: float = 0.99,
        device: th.device | str = "cpu",
    ) -> None:
        self.n_envs = n_envs
        self.n_action_samples = n_action_samples
        self.obs_shape = _obs_shape(observation_space)
        self.action_dim = int(np.prod(action_space.shape))
        self.gamma = gamma
        self.device = th.device(device)
        self.reset()

    def reset(self) -> None:
        E, K = self.n_envs, self.n_action_samples
        self.observations: list[list[list[np.ndarray]]] = [[[] for _ in range(K)] for _ in range(E)]
        self.actions: list[list[list[np.ndarray]]] = [[[] for _ in range(K)] for _ in range(E)]
        self.rewards: list[list[list[float]]] = [[[] for _ in range(K)] for _ in range(E)]
        self.advantages: list[list[np.ndarray]] = []

    def add(
        self, rollout: int, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, active: np.ndarray
    ) -> None:
        """Record one step of rollout ``rollout`` for the envs still in it (``active``)."""
        for i in np.flatnonzero(active):
            self.observations[i][rollout].append(np.asarray(obs[i], dtype=np.float32))
            self.actions[i][rollout].append(np.asarray(actions[i], dtype=np.float32).reshape(-1))
            self.rewards[i][rollout].append(float(rewards[i]))

    def lengths(self) -> np.ndarray:
        """(n_envs, K) steps recorded in every rollout."""
        return np.array([[len(r) for r in env] for env in self.rewards], dtype=np.int64)

    def compute_advantages(self, normalize: bool = False) -> None:
        """Per env, :func:`episode_advantages` of its K rollouts."""
        self.advantages = [
            np.concatenate(episode_advantages([np.array(r) for r in env], self.gamma, normalize))
            for env in self.rewards
        ]

    def get(self) -> BatchMeanSamples:
        """Every recorded step once (its own state, G = 1), env-major, then rollout, then time."""
        obs = [o for env in self.observations for rollout in env for o in rollout]
        actions = [a for env in self.actions for rollout in env for a in rollout]
        to = self._to_torch
        return BatchMeanSamples(
            observations=to(np.stack(obs).reshape(-1, *self.obs_shape)),
            actions=to(np.stack(actions)[:, None]),
            advantages=to(np.concatenate(self.advantages)[:, None]),
        )

    def _to_torch(self, array: np.ndarray) -> th.Tensor:
        return th.as_tensor(np.ascontiguousarray(array, dtype=np.float32), device=self.device)
