"""What a run trains: its VecEnv (with the other team's model, where one plays) and a fresh
model of the configured algorithm, both built from a :class:`~sb3_robosoccer.training.config.TrainConfig`.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer.envs.multi_vec_env import make_multi_vec_env
from sb3_robosoccer.envs.team_vec_env import make_team_vec_env
from sb3_robosoccer.envs.vec_env import make_vec_env
from sb3_robosoccer.policies import EXTRACTORS, POLICIES, TARGET_INDICES
from sb3_robosoccer.training.config import (
    ACTIVATIONS,
    OPTIMIZERS,
    SCHEDULED,
    LinearDecay,
    TrainConfig,
    linear_start,
)

__all__ = ["build_env", "build_model"]


def _policy_kwargs(config: TrainConfig) -> dict[str, Any]:
    kwargs = dict(config.policy_kwargs)
    if "activation_fn" in kwargs:
        kwargs["activation_fn"] = ACTIVATIONS[kwargs["activation_fn"]]
    if "optimizer_class" in kwargs:
        kwargs["optimizer_class"] = OPTIMIZERS[kwargs["optimizer_class"]]
    if "features_extractor_class" in kwargs:
        kwargs["features_extractor_class"] = EXTRACTORS[kwargs["features_extractor_class"]]
    if config.policy in POLICIES:
        kwargs.setdefault("target_indices", TARGET_INDICES[config.domain_config().observation.mode])
    return kwargs


def build_env(config: TrainConfig) -> VecEnv:
    """The batched VecEnv of the run's domain, seeded with the run's seed (``team``: the
    team VecEnv, every agent a slot)."""
    if config.team:
        domain, side = config.domain_config(), "opponents" if config.team == "opponents" else "agents"
        partner = None
        if config.partner_model is not None:
            from sb3_robosoccer.agents.opponents import state_policy

            partner = state_policy(
                config.partner_model, domain, "agents" if side == "opponents" else "opponents"
            )
        return make_team_vec_env(
            domain,
            n_envs=config.n_envs,
            seed=config.seed,
            team=side,  # type: ignore[arg-type]
            agent_policy=partner if side == "opponents" else None,
            opponent_policy=partner if side == "agents" else None,
        )
    if len(config.domains) > 1:
        configs, weights = zip(*config.domain_configs(), strict=True)
        return make_multi_vec_env(
            list(configs), n_envs=config.n_envs, seed=config.seed, weights=list(weights)
        )
    return make_vec_env(config.domain_config(), n_envs=config.n_envs, seed=config.seed)


def build_model(config: TrainConfig, env: VecEnv, tensorboard_log: str | None = None) -> BaseAlgorithm:
    """A fresh model of the configured algorithm on ``env`` (``lin_X`` values as :class:`LinearDecay`)."""
    hyperparams = {
        key: LinearDecay(linear_start(value)) if key in SCHEDULED and isinstance(value, str) else value
        for key, value in config.hyperparams.items()
    }
    return config.algorithm_class(
        POLICIES.get(config.policy, config.policy),
        env,
        seed=config.seed,
        device=config.device,
        tensorboard_log=tensorboard_log,
        policy_kwargs=_policy_kwargs(config) or None,
        **hyperparams,
    )
