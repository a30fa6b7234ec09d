"""Trained models as one team's policy while the other team learns or is evaluated.

A team VecEnv (:func:`~sb3_robosoccer.envs.make_team_vec_env`) steps the team that learns
and moves the other one with a *state policy* (``act(state) -> actions``):
:func:`state_policy` builds one from a model file for either side, so that both teams
can learn, alternately: train the pursuers against the planner (``team: opponents``,
``partner_model: default``), then the planner against those pursuers (``team: true``,
``partner_model: runs/pursuers/model.zip``), and so on. :func:`evaluate` of
:mod:`sb3_robosoccer.evaluation` takes the opponents' state policy as ``opponents``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch as th

from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.observation import observe_opponents, opponent_observation_size
from sb3_robosoccer.sim.world import WorldState

__all__ = ["OpponentModelPolicy", "state_policy"]


class OpponentModelPolicy:
    """A model trained as the opponents (``team: opponents``), acting for every opponent.

    :param model: anything with SB3's ``predict``, on the opponents' observations
    :param domain: the domain (external opponents)
    :param deterministic: the mean action (default) or a sample
    """

    def __init__(self, model: Any, domain: str | DomainConfig, deterministic: bool = True) -> None:
        self.model, self.config, self.deterministic = model, domain_config(domain), deterministic
        expected = (opponent_observation_size(self.config),)
        if tuple(model.observation_space.shape) != expected:
            raise ValueError(
                f"the model's observations have shape {tuple(model.observation_space.shape)}; the "
                f"opponents of domain {self.config.name!r} observe {expected}: not an opponents' model"
            )

    def act(self, state: WorldState) -> np.ndarray:
        obs = observe_opponents(self.config, state)
        B, O, D = obs.shape
        with th.no_grad():
            actions, _ = self.model.predict(obs.reshape(B * O, D), deterministic=self.deterministic)
        return np.asarray(actions, dtype=np.float64).reshape(B, O, 2)

    __call__ = act


def state_policy(model: str | Path, domain: str | DomainConfig, side: Literal["agents", "opponents"]) -> Any:
    """The state policy of a model file for one side of ``domain``.

    :param model: a model file, or ``"default"`` (the embedded default model, agents only)
    :param side: ``"agents"`` (every agent on the model, each on its own observation, as
        in evaluation) or ``"opponents"`` (:class:`OpponentModelPolicy`)
    :raises ModelFileError: the file is missing or corrupt
    :raises ValueError: the model does not fit the side's observations
    """
    from sb3_robosoccer.agents import models
    from sb3_robosoccer.agents.adapters import ModelPolicy, domain_for_model, model_tracker

    path = models.default_model_path() if str(model) == "default" else Path(model)
    loaded = models.load_model(path)
    if side == "opponents":
        return OpponentModelPolicy(loaded, domain)
    config = domain_for_model(domain, loaded)
    return ModelPolicy(loaded, tracker=model_tracker(loaded, config, source=str(path)), config=config)
