"""What the project's learners share: an SB3 on-policy algorithm that trains only the
actor of an ``ActorCriticPolicy``, and the radial action clipping the world applies.

:class:`~sb3_robosoccer.reinforce.BatchMeanREINFORCE` (its baseline is the mean of K
sampled rewards) and :class:`~sb3_robosoccer.dagger.DAgger` (it fits an expert's labels)
both subclass :class:`ActorOnlyAlgorithm`: no value loss, no GAE, no gSDE, Box actions,
the policy built after the subclass has set its own attributes (SB3's
``_init_setup_model=False`` pattern).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule

__all__ = ["ActorOnlyAlgorithm", "radial_clip", "radial_predict"]


def radial_clip(actions: np.ndarray) -> np.ndarray:
    """Scale every action (last axis) down to length at most 1, keeping its direction.

    The world applies exactly this clipping (``a / max(1, |a|)``), so a radially clipped
    action moves the agent as the raw one does, and it lies inside ``Box(-1, 1)``.
    """
    actions = np.asarray(actions)
    norm = np.linalg.norm(actions, axis=-1, keepdims=True)
    return (actions / np.maximum(1.0, norm)).astype(actions.dtype, copy=False)


def radial_predict(
    policy: BasePolicy, observation: np.ndarray | dict[str, np.ndarray], deterministic: bool
) -> np.ndarray:
    """``policy``'s actions for ``observation`` (one or a batch), scaled to length at most
    1 (:func:`radial_clip`) instead of SB3's clipping per component."""
    policy.set_training_mode(False)
    obs_tensor, vectorized = policy.obs_to_tensor(observation)
    with th.no_grad():
        actions = policy._predict(obs_tensor, deterministic=deterministic)
    actions = radial_clip(actions.cpu().numpy().reshape((-1, *policy.action_space.shape)))  # type: ignore[misc]
    return actions if vectorized else actions.squeeze(axis=0)


class ActorOnlyAlgorithm(OnPolicyAlgorithm):
    """An ``OnPolicyAlgorithm`` whose value head is never trained (``vf_coef=0``, no GAE,
    no gSDE) and whose actions are ``Box``es. A subclass calls this ``__init__``, sets its
    own attributes, then its ``_setup_model``, which ends with :meth:`_build_policy`.

    :param policy: the policy class or alias
    :param env: the environment
    :param learning_rate: learning rate, or a schedule of the progress remaining
    :param n_steps: decisions per env per rollout
    :param gamma: discount factor (for algorithms that use returns)
    :param ent_coef: entropy bonus in the loss (for algorithms that use one)
    :param max_grad_norm: gradient clipping (None: none)
    :param stats_window_size: episodes in the rolling ``rollout/ep_*`` statistics
    :param tensorboard_log: TensorBoard folder (None: none)
    :param policy_kwargs: arguments of the policy
    :param verbose: SB3's verbosity
    :param seed: seed of Python, numpy, torch and the env
    :param device: torch device
    """

    def __init__(
        self,
        policy: str | type[ActorCriticPolicy],
        env: GymEnv | str,
        learning_rate: float | Schedule,
        n_steps: int,
        gamma: float = 0.99,
        ent_coef: float = 0.0,
        max_grad_norm: float | None = None,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
    ) -> None:
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=1.0,  # no value function, no GAE
            ent_coef=ent_coef,
            vf_coef=0.0,  # the value head is unused
            max_grad_norm=max_grad_norm,  # type: ignore[arg-type]
            use_sde=False,
            sde_sample_freq=-1,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
            supported_action_spaces=(spaces.Box,),
        )

    def _build_policy(self) -> None:
        """The policy (no gSDE), on the device: the end of every subclass's ``_setup_model``."""
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space, self.action_space, self.lr_schedule, use_sde=False, **self.policy_kwargs
        )
        self.policy = self.policy.to(self.device)

    def _gradient_step(self, loss: th.Tensor) -> float:
        """One optimizer step on ``loss`` (its gradient clipped to ``max_grad_norm`` if
        set); returns the loss's value."""
        self.policy.optimizer.zero_grad()
        loss.backward()
        if self.max_grad_norm is not None:
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
        return loss.item()
