"""SB3 models as team policies, with the observation settings and tracker they act with.

Everything that acts on a world is a :class:`~sb3_robosoccer.sim.policy.TeamPolicy`
(``act(state)``, and ``policy(obs, state)`` where the caller has the observations): the
straight-line baseline (:class:`~sb3_robosoccer.sim.baselines.TargetToTargetPolicy`),
every planner (:mod:`sb3_robosoccer.planners`), and an SB3 model through
:class:`ModelPolicy`. :func:`domain_for_model` gives a model the observation settings it
was trained with, and :func:`model_tracker` the tracker it acts with.
:func:`~sb3_robosoccer.evaluation.factory.make_policy` builds any of them by kind.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th

from sb3_robosoccer.sim.domains import DomainConfig, ObservationConfig, domain_config
from sb3_robosoccer.sim.observation import observation_size
from sb3_robosoccer.sim.policy import ObservingPolicy, TeamPolicy
from sb3_robosoccer.sim.tracking import EntityTracker, tracking_settings
from sb3_robosoccer.sim.world import WorldState

__all__ = [
    "ENTITY_SLOTS",
    "ModelPolicy",
    "TeamPolicy",
    "any_entity_slots",
    "domain_for_model",
    "model_observation",
    "model_tracker",
]


class ModelPolicy(ObservingPolicy):
    """An SB3 model (BatchMeanREINFORCE, PPO, ...) applied to every agent's observation.

    Deterministic actions of a model the fast path reproduces (an MLP policy on a flat
    ``Box``: :class:`~sb3_robosoccer.agents.inference.FastPolicy`) are computed in numpy, the same
    actions as ``predict`` to float32 rounding, much faster; the fast copy of the weights
    is rebuilt when the model's parameters change (an optimizer step, ``set_parameters``).
    Other models, and stochastic actions, go through ``model.predict``.

    :param model: anything with SB3's ``predict(obs, deterministic=...)``
    :param deterministic: the mean action (default) or a sample
    :param normalize: applied to the (n, D) observations before the model sees them (a
        ``VecNormalize``'s ``normalize_obs``, for a model trained behind one)
    :param tracker: applied to the observations first, with the rows of the worlds at
        their first step (``state.t == 0``) restarting (an
        :class:`~sb3_robosoccer.sim.tracking.EntityTracker`: the calls must follow the
        episodes step by step)
    :param config: the domain the model observes, with the model's observation settings
        (:func:`domain_for_model`), which :meth:`act` needs; a caller that gives the
        observations itself (``policy(obs, state)``) need not give it
    """

    def __init__(
        self,
        model: Any,
        name: str = "model",
        deterministic: bool = True,
        normalize: Callable[[np.ndarray], np.ndarray] | None = None,
        tracker: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
        config: DomainConfig | None = None,
    ) -> None:
        from sb3_robosoccer.agents.inference import FastPolicy

        self.model, self.name, self.deterministic, self.config = model, name, deterministic, config
        self.normalize, self.tracker = normalize, tracker
        self._from_model = FastPolicy.from_model
        self.fast: Any = None  # the FastPolicy, or None: predict
        self._fast_version: tuple[Any, ...] | None = None
        self._params: list[Any] = []
        if deterministic:
            self._refresh()

    def _version(self) -> tuple[Any, ...]:
        """Changes when the weights change (torch's in-place version counters) or the policy
        object is replaced; reads the cached parameter list, so it costs about a microsecond."""
        policy = getattr(self.model, "policy", self.model)
        return (id(policy), getattr(self.model, "action_clipping", None), *(p._version for p in self._params))

    def _refresh(self) -> None:
        """Rebuild the fast path from the model's current weights (None: predict instead)."""
        try:
            self.fast = self._from_model(self.model)
        except ValueError:
            self.fast = None
        policy = getattr(self.model, "policy", self.model)
        params = getattr(policy, "parameters", None)
        self._params = list(params()) if callable(params) else []
        self._fast_version = self._version()

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        B, A, D = obs.shape
        flat = obs.reshape(B * A, D)
        if self.tracker is not None:
            flat = self.tracker(flat, np.repeat(np.asarray(state.t) == 0, A))
        if self.normalize is not None:
            flat = np.asarray(self.normalize(flat), dtype=np.float32)
        if self.deterministic and self._fast_version is not None:
            if self._version() != self._fast_version:
                self._refresh()
            if self.fast is not None:
                return self.fast(flat).astype(np.float64).reshape(B, A, 2)
        with th.no_grad():
            actions, _ = self.model.predict(flat, deterministic=self.deterministic)
        return np.asarray(actions, dtype=np.float64).reshape(B, A, 2)


def model_observation(model: Any) -> dict[str, Any] | None:
    """The observation settings a model of this project was trained with, if recorded."""
    return getattr(model, "robosoccer_observation", None)


def _describe_observation(observation: ObservationConfig | dict[str, Any]) -> str:
    items = dataclasses.asdict(observation) if dataclasses.is_dataclass(observation) else observation
    return ", ".join(f"{k} {v}" for k, v in items.items())


#: What an ``entities`` model sees of a domain (:func:`domain_for_model`): ``auto``, every
#: entity where the model's policy scores any number of slots and its training slots
#: otherwise; ``model``, always its training slots (the closest entities fill them);
#: ``all``, every entity (an error for a policy with a fixed observation size).
ENTITY_SLOTS = ("auto", "model", "all")


def any_entity_slots(model: Any) -> bool:
    """Whether the model is an ``entities`` model whose policy scores observations of any
    number of entity slots (``policy.any_entity_slots``, as the HeadingChoicePolicy)."""
    recorded = model_observation(model) or {}
    policy = getattr(model, "policy", model)
    return recorded.get("mode") == "entities" and bool(getattr(policy, "any_entity_slots", False))


def domain_for_model(domain: str | DomainConfig, model: Any, entity_slots: str = "auto") -> DomainConfig:
    """The domain, with the observation settings the model was trained with.

    A model sees what it was trained on. A domain that leaves the observation at its
    default (paper mode, N = 10, as every built-in domain and every file without an
    ``observation`` section) takes the model's settings; a domain that asks for other
    settings than the model's is an error, never silently replaced.

    ``entity_slots`` (:data:`ENTITY_SLOTS`): an ``entities`` model whose policy scores any
    number of slots (:func:`any_entity_slots`) sees every entity of the domain by default
    (``auto``; train small, test big: on a domain larger than its training domains it
    sees the opponents its slots would have dropped), or its training slots (``model``).
    A domain that asks for ``entities`` with its own ``max_entities`` gets those for such
    a model.

    :raises ValueError: the domain asks for other observation settings than the model's,
        the model's observation space does not fit the domain, an unknown
        ``entity_slots``, or ``all`` for a model with a fixed observation size
    """
    if entity_slots not in ENTITY_SLOTS:
        raise ValueError(f"entity_slots must be one of {', '.join(ENTITY_SLOTS)}, got {entity_slots!r}")
    flexible = any_entity_slots(model)
    if entity_slots == "all" and not flexible:
        raise ValueError(
            "entity slots 'all' needs an entities model whose policy scores any number of slots "
            "(HeadingChoicePolicy); this model's observation has a fixed size"
        )
    config = domain_config(domain)
    recorded = model_observation(model)
    if recorded:
        asked = config.observation.layout() != ObservationConfig().layout()
        wanted = config.replace(observation=recorded)
        if flexible and entity_slots != "model":
            slots = config.observation.max_entities if asked else config.n_entities  # every entity
            wanted = wanted.replace(observation={"max_entities": slots})
        # Only the layout is the model's; partial observability stays the domain's.
        if asked and config.observation_layout() != wanted.observation_layout():
            raise ValueError(
                f"domain {config.name!r} asks for observations with "
                f"{_describe_observation(config.observation_layout())}, but the model was trained with "
                f"{_describe_observation(wanted.observation_layout())}: drop the domain's observation "
                "section (the model's settings are used) or evaluate a model trained with those"
            )
        config = wanted
    shape = tuple(model.observation_space.shape)
    if shape != (observation_size(config),) and not flexible:
        raise ValueError(
            f"the model's observations have shape {shape}, but domain {config.name!r} gives "
            f"({observation_size(config)},) ({config.observation.mode} mode, N = "
            f"{config.observation.n_closest})"
        )
    return config


def model_tracker(model: Any, config: DomainConfig, source: str = "the model") -> EntityTracker | None:
    """The tracker a model acts with on ``config`` (:mod:`sb3_robosoccer.sim.tracking`): its
    ``robosoccer_tracking`` settings where the domain's observation is partial, else None.

    :param source: what the errors name (a model file)
    :raises ValueError: settings that are not valid, or on a model that does not see
        ``entities`` observations
    """
    try:
        settings = tracking_settings(getattr(model, "robosoccer_tracking", None))
    except ValueError as error:
        raise ValueError(f"{source}: robosoccer_tracking: {error}") from None
    if settings is None or not config.observation.partial:
        return None
    if config.observation.mode != "entities":
        mode = config.observation.mode
        raise ValueError(f"{source}: a tracker needs the entities observation, not {mode!r}")
    return EntityTracker(**settings)
