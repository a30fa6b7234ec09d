"""What acts on a world: the one protocol, and the base that gives a policy both of its calls.

A :class:`TeamPolicy` acts for every member of its side (the agents, or the opponents) in
every world of a batch, in one call a step, and returns their actions ``(B, N, 2)``:

- ``policy.act(state)``: from the world's state alone. Episodes
  (:func:`~sb3_robosoccer.sim.episode.record_episode`), the teammates and opponents of the
  team VecEnv and the opponents of the PettingZoo env call this.
- ``policy(obs, state)``: the same, with every agent's observation ``(B, A, D)`` already
  made. The evaluation runner calls this: it observes the whole batch once a step and
  times the policy alone.

The straight-line baseline, the SB3 model adapter, and every planner are team policies;
:class:`ObservingPolicy` is their shared base, which derives ``act`` from ``__call__`` by
observing the policy's own domain.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import WorldState, entity_distances

__all__ = ["ObservingPolicy", "TeamPolicy"]


@runtime_checkable
class TeamPolicy(Protocol):
    """Acts for every member of its side in every world: ``act(state) -> (B, N, 2)``, and
    ``(obs (B, A, D), state) -> (B, A, 2)`` where the caller has the observations."""

    name: str

    def act(self, state: WorldState) -> np.ndarray: ...

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray: ...


class ObservingPolicy:
    """A team policy of the agents that decides from their observations of ``config``.

    Subclasses implement ``__call__(obs, state)`` and set ``config`` (the domain they
    observe) and ``name``; :meth:`act` observes and calls it.
    """

    name: str = "policy"
    config: DomainConfig | None = None

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        raise NotImplementedError

    def act(self, state: WorldState) -> np.ndarray:
        """(B, A, 2) actions of every agent, from their observations of ``config``."""
        if self.config is None:
            raise ValueError(f"{type(self).__name__}.act needs the domain it observes: give it a config")
        return self(observe(self.config, state, entity_distances(self.config, state)), state)
