"""The policy kinds of every command, and the one factory that builds them.

:data:`POLICY_KINDS` names what ``--policy`` takes; :func:`make_policy` turns a kind (and
its model file or planner options) into a :class:`~sb3_robosoccer.sim.policy.TeamPolicy`
with the domain it observes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sb3_robosoccer.agents.adapters import (
    ModelPolicy,
    TeamPolicy,
    domain_for_model,
    model_tracker,
)
from sb3_robosoccer.planners import PLANNERS, make_planner
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import DomainConfig, domain_config

__all__ = ["POLICY_KINDS", "make_policy"]


#: Every kind of policy: a model file, the straight-line baseline, an untrained network, and
#: every planner (:data:`~sb3_robosoccer.planners.PLANNERS`). The CLI's ``--policy`` choices
#: are these.
POLICY_KINDS: tuple[str, ...] = ("model", "baseline", "untrained", *PLANNERS)


def make_policy(
    kind: str,
    model_path: str | Path | None,
    domain: str | DomainConfig,
    deterministic: bool = True,
    planning_ms: float | None = None,
    planner_seed: int = 0,
    planner_options: dict[str, Any] | None = None,
    vecnormalize: str | Path | None = None,
    entity_slots: str = "auto",
) -> tuple[TeamPolicy, DomainConfig, dict[str, str]]:
    """The policy to evaluate, the domain with its observation settings, and its model file.

    :param kind: one of :data:`POLICY_KINDS`: ``"model"`` (``model_path``, or the
        embedded default model when it is ``None``), ``"baseline"``, ``"untrained"`` (the
        default config's network, freshly initialized with the config's seed), or a
        planner (:func:`sb3_robosoccer.planners.make_planner`: ``"orca"``, ``"rrtstar"``,
        ``"rrtconnect"``, ``"mpc"``, ``"greedy"``)
    :param planning_ms: RRT* / RRTConnect: planning time per decision (``None``: the
        first solution)
    :param planner_seed: RRT* / RRTConnect / MPC: the seed mixed into every plan
    :param planner_options: further keyword arguments of the planner's class
        (:func:`sb3_robosoccer.planners.planner_options` builds them from strings)
    :param vecnormalize: a model's ``VecNormalize`` statistics (``vecnormalize.pkl``);
        by default the file saved with the model if there is one
        (:func:`~sb3_robosoccer.agents.models.vecnormalize_beside`), whose observation
        normalization is then applied
    :param entity_slots: what an ``entities`` model sees, one of :data:`ENTITY_SLOTS`
        (:func:`domain_for_model`; ignored for the baseline and the planners)
    :return: (policy, domain config, ``{"model_file": ..., "model_sha256": ...,
        "vecnormalize": ...}``), the last the statistics file used (or empty)
    :raises ModelFileError: the model file is missing or corrupt
    :raises MissingExtraError: the planner's optional dependency is not installed
    :raises ValueError: the model's observations do not fit the domain
    """
    from sb3_robosoccer.agents import models

    config = domain_config(domain)
    no_file = {"model_file": "", "model_sha256": "", "vecnormalize": ""}
    if vecnormalize is not None and kind != "model":
        raise ValueError("a VecNormalize file goes with a model")
    if kind in PLANNERS:
        planner = make_planner(
            kind, config, planning_ms=planning_ms, seed=planner_seed, **(planner_options or {})
        )
        return planner, config, no_file
    if planner_options:
        raise ValueError("planner options go with a planner policy")
    if planning_ms is not None:
        raise ValueError("a planning time goes with rrtstar or rrtconnect")
    if kind == "baseline":
        return TargetToTargetPolicy(config), config, no_file
    if kind == "untrained":
        from sb3_robosoccer.training.build import build_env, build_model
        from sb3_robosoccer.training.config import builtin_train_config, load_train_config

        train_config = load_train_config(builtin_train_config("default"))
        model = build_model(train_config, build_env(train_config))
        model.robosoccer_observation = train_config.domain_config().observation_layout()
        config = domain_for_model(config, model)
        return ModelPolicy(model, "untrained", deterministic, config=config), config, no_file
    if kind != "model":
        raise ValueError(f"unknown policy {kind!r}: expected one of {', '.join(POLICY_KINDS)}")
    path = Path(model_path) if model_path is not None else models.default_model_path()
    model = models.load_model(path)
    name = "default_model" if model_path is None else type(model).__name__
    config = domain_for_model(config, model, entity_slots)
    if vecnormalize is None and model_path is not None:
        vecnormalize = models.vecnormalize_beside(path)
    normalize = None
    if vecnormalize is not None:
        normalize = models.load_vecnormalize(vecnormalize, config).normalize_obs
    tracker = model_tracker(model, config, source=str(path))
    policy = ModelPolicy(model, name, deterministic, normalize=normalize, tracker=tracker, config=config)
    files = {
        "model_file": models.portable_name(model_path),
        "model_sha256": models.file_sha256(path),
        "vecnormalize": "" if vecnormalize is None else models.portable_name(vecnormalize),
    }
    return policy, config, files
