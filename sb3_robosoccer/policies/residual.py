"""A policy that starts as the straight line: the Gaussian's mean is a residual on it.

:class:`StraightLineResidualPolicy` is SB3's ``ActorCriticPolicy`` whose mean action is

    mu(o) = prior_weight * u(o) + action_net(latent(o)),

``u(o)`` the unit vector from the agent to its current target, read from the
observation (``target_indices``: the components ``dx_t, dy_t`` of the ``relative`` and
``entities`` modes), and ``action_net`` SB3's mean layer, initialised to zero. So the untrained policy
plays the straight-line baseline (the env clips the action radially to the agent's step), and learning changes
it only where the learner's advantages say deviating pays: residual policy learning
(Silver et al., 2018; Johannink et al., 2019) with the paper's baseline as the base
controller. Everything else (features extractors, ``net_arch``, the state-independent
log standard deviation, the value head) is ``ActorCriticPolicy``'s, so PPO,
BatchMeanREINFORCE and DAgger train it, and ``save``/``load`` work as for any policy.

A train config names it ``policy: ResidualMlpPolicy``; the target's indices are then
filled in from the observation mode (:data:`TARGET_INDICES`). Experimental: no shipped
config or model uses it; the study configs ``studies/configs/res_*.yaml`` did.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution, Distribution
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

__all__ = ["TARGET_INDICES", "StraightLineResidualPolicy"]

#: Where ``dx_t, dy_t`` (the current target relative to the agent) sit, per observation
#: mode (:mod:`sb3_robosoccer.sim.observation`); the ``paper`` mode has absolute positions.
TARGET_INDICES = {"relative": (2, 3), "entities": (6, 7)}


class StraightLineResidualPolicy(ActorCriticPolicy):
    """``ActorCriticPolicy`` with the mean as a residual on the straight line (module docstring).

    :param observation_space: a ``Box`` observation space
    :param action_space: a 2-D ``Box`` action space
    :param lr_schedule: learning rate schedule
    :param target_indices: the observation's indices of the target offset ``(dx_t, dy_t)``
    :param prior_weight: length of the straight-line term (1: a full step)
    :param kwargs: every other ``ActorCriticPolicy`` argument (``use_sde`` must stay False)
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule,
        target_indices: tuple[int, int] | list[int] = TARGET_INDICES["relative"],
        prior_weight: float = 1.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(observation_space, action_space, lr_schedule, **kwargs)
        if not isinstance(self.action_dist, DiagGaussianDistribution) or action_space.shape != (2,):
            raise ValueError("StraightLineResidualPolicy needs a 2-D Box action space and use_sde=False")
        size = int(observation_space.shape[0]) if observation_space.shape else 0
        ix, iy = (int(i) for i in target_indices)
        if not (0 <= ix < size and 0 <= iy < size):
            raise ValueError(f"target_indices {tuple(target_indices)} outside the observation (size {size})")
        self.target_indices = (ix, iy)
        self.prior_weight = float(prior_weight)
        # Exactly the straight line before training (SB3 initialises it with gain 0.01).
        with th.no_grad():
            self.action_net.weight.zero_()
            self.action_net.bias.zero_()

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(target_indices=self.target_indices, prior_weight=self.prior_weight)
        return data

    def straight_line(self, obs: PyTorchObs) -> th.Tensor:
        """(n, 2) the unit vectors toward the current targets (0 on a target)."""
        assert isinstance(obs, th.Tensor)
        offset = obs[..., list(self.target_indices)].float()
        return offset / th.clamp(th.linalg.vector_norm(offset, dim=-1, keepdim=True), min=1e-8)

    def _latents(self, obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor]:
        features = self.extract_features(obs)
        if self.share_features_extractor:
            return self.mlp_extractor(features)
        pi_features, vf_features = features
        return self.mlp_extractor.forward_actor(pi_features), self.mlp_extractor.forward_critic(vf_features)

    def _distribution(self, latent_pi: th.Tensor, obs: PyTorchObs) -> Distribution:
        mean = self.action_net(latent_pi) + self.prior_weight * self.straight_line(obs)
        return self.action_dist.proba_distribution(mean, self.log_std)

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        latent_pi, latent_vf = self._latents(obs)
        distribution = self._distribution(latent_pi, obs)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob = distribution.log_prob(actions)
        return actions.reshape((-1, *self.action_space.shape)), self.value_net(latent_vf), log_prob  # type: ignore[misc]

    def get_distribution(self, obs: PyTorchObs) -> Distribution:
        features = ActorCriticPolicy.extract_features(self, obs)
        pi_features = features if self.share_features_extractor else features[0]
        return self._distribution(self.mlp_extractor.forward_actor(pi_features), obs)

    def evaluate_actions(
        self, obs: PyTorchObs, actions: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        latent_pi, latent_vf = self._latents(obs)
        distribution = self._distribution(latent_pi, obs)
        return self.value_net(latent_vf), distribution.log_prob(actions), distribution.entropy()
