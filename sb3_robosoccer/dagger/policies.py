"""Policies for :class:`~sb3_robosoccer.dagger.DAgger`: SB3's ``ActorCriticPolicy``.

The fitted part is the Gaussian's mean (what deterministic evaluation plays); the value
head and the log standard deviation are kept untrained, so that the saved policy loads
as an ``ActorCriticPolicy`` anywhere (and PPO can fine-tune it, value head and all).
Features extractors (``deepsets``, ``attention``, ``graph``) and ``net_arch`` go
through ``policy_kwargs`` as with PPO.
"""

from stable_baselines3.common.policies import ActorCriticPolicy

__all__ = ["MlpPolicy"]

MlpPolicy = ActorCriticPolicy
