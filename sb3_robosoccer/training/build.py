"""What a run trains: its VecEnv (with the other team's model, where one plays) and a fresh
model of the configured algorithm, both built from a :class:`~sb3_robosoccer.training.config.TrainConfig`.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer.common.config import ConfigError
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
    team VecEnv, every agent a slot; several ``domains``: the
    :class:`~sb3_robosoccer.envs.multi_vec_env.MultiDomainVecEnv` of them, with ``team``
    of team VecEnvs)."""
    if len(config.domains) > 1:  # team: agents only (the config check refuses opponents)
        configs, weights = zip(*config.domain_configs(), strict=True)
        return make_multi_vec_env(
            list(configs),
            n_envs=config.n_envs,
            seed=config.seed,
            weights=list(weights),
            team=bool(config.team),
        )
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
    return make_vec_env(config.domain_config(), n_envs=config.n_envs, seed=config.seed)


def build_model(config: TrainConfig, env: VecEnv, tensorboard_log: str | None = None) -> BaseAlgorithm:
    """A fresh model of the configured algorithm on ``env`` (``lin_X`` values as
    :class:`LinearDecay`), its policy's weights from ``config.init_model`` if it names one.

    :raises ConfigError: ``init_model`` is missing, corrupt, or does not fit the config
    """
    hyperparams = {
        key: LinearDecay(linear_start(value)) if key in SCHEDULED and isinstance(value, str) else value
        for key, value in config.hyperparams.items()
    }
    model = config.algorithm_class(
        POLICIES.get(config.policy, config.policy),
        env,
        seed=config.seed,
        device=config.device,
        tensorboard_log=tensorboard_log,
        policy_kwargs=_policy_kwargs(config) or None,
        **hyperparams,
    )
    if config.init_model is not None:
        _load_policy_weights(model, config.init_model)
    return model


def _load_policy_weights(model: BaseAlgorithm, source: str) -> None:
    """Copy the policy weights of the model file ``source`` (``"default"``: the embedded
    model) into ``model``, whose policy must be of the same class, shapes and spaces."""
    from sb3_robosoccer.agents.models import ModelFileError, default_model_path, load_model

    path = default_model_path() if source == "default" else source
    try:
        loaded = load_model(path)
    except ModelFileError as exc:
        raise ConfigError(f"init_model: {exc}", key="init_model") from None

    def misfit(what: str) -> ConfigError:
        return ConfigError(
            f"init_model: {source}: {what}; the config must train the model's policy", key="init_model"
        )

    mine, theirs = model.policy, loaded.policy
    if type(mine) is not type(theirs):
        raise misfit(f"its policy is a {type(theirs).__name__}, this config's a {type(mine).__name__}")
    if mine.observation_space.shape != theirs.observation_space.shape:
        raise misfit(
            f"its observations have shape {theirs.observation_space.shape}, this config's "
            f"{mine.observation_space.shape}"
        )
    if mine.action_space != theirs.action_space:
        raise misfit(f"its actions are {theirs.action_space}, this config's {mine.action_space}")
    ours, given = mine.state_dict(), theirs.state_dict()
    differ = sorted(
        k
        for k in set(ours) | set(given)
        if k not in ours or k not in given or ours[k].shape != given[k].shape
    )
    if differ:
        raise misfit(f"its weights differ in {', '.join(differ[:3])}{' ...' if len(differ) > 3 else ''}")
    mine.load_state_dict(given)
