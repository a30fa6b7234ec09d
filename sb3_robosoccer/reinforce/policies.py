"""Policies for :class:`~sb3_robosoccer.reinforce.BatchMeanREINFORCE`.

``MlpPolicy`` is SB3's :class:`~stable_baselines3.common.policies.ActorCriticPolicy`
with the paper's small network as its defaults: a diagonal Gaussian over the action
whose mean is an MLP of two hidden layers of 64 tanh units (``net_arch=dict(pi=[64, 64],
vf=[])``) and whose log standard deviation is one state-independent parameter per
action dimension, initialised to ``log_std_init = 0`` (std 1). Any of these can be
changed through ``policy_kwargs`` as with PPO.

The value head. ``ActorCriticPolicy`` always builds one (``value_net``); with ``vf=[]``
it is a single linear layer on the flattened observation (45 parameters for the 44
paper features). BatchMeanREINFORCE's baseline is the mean of the K sampled rewards, so
the algorithm never calls the value head: it never receives a gradient, and Adam skips
parameters whose gradient is ``None`` (weight decay included), so it keeps its initial
weights. It is still saved and loaded with the rest of the policy, so a saved model
loads as an ``ActorCriticPolicy`` anywhere SB3 expects one, and ``policy(obs)`` (the
``forward`` PPO uses) still works.
"""

from __future__ import annotations

from typing import Any

from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

__all__ = ["BatchMeanPolicy", "MlpPolicy"]


class BatchMeanPolicy(ActorCriticPolicy):
    """``ActorCriticPolicy`` with the paper's defaults (see the module docstring).

    :param observation_space: observation space
    :param action_space: action space (a ``Box``: the policy is a diagonal Gaussian)
    :param lr_schedule: learning rate schedule
    :param net_arch: hidden layers; default ``dict(pi=[64, 64], vf=[])``: the unused value
        head gets no hidden layer
    :param activation_fn: activation of the hidden layers (default ``nn.Tanh``)
    :param log_std_init: initial log standard deviation of every action dimension (0)
    :param kwargs: every other ``ActorCriticPolicy`` argument
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.Tanh,
        log_std_init: float = 0.0,
        **kwargs: Any,
    ) -> None:
        if net_arch is None:
            net_arch = dict(pi=[64, 64], vf=[])
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            log_std_init=log_std_init,
            **kwargs,
        )


MlpPolicy = BatchMeanPolicy
