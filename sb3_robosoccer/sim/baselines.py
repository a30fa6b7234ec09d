"""The paper's target-to-target heuristic: straight at the current target at full speed.

It is blind to obstacles. The same rule drives chasing obstacles in the world
(:func:`sb3_robosoccer.sim.world.transition`), and teammates of the agent a Gymnasium env
controls.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.observation import target_offset
from sb3_robosoccer.sim.world import WorldState

__all__ = ["TargetToTargetPolicy", "baseline_actions", "pursuit_actions"]


def _unit(vec: np.ndarray) -> np.ndarray:
    norm = np.sqrt(vec[..., 0] ** 2 + vec[..., 1] ** 2)[..., None]
    return np.divide(vec, norm, out=np.zeros_like(vec, dtype=np.float64), where=norm > 0)


def baseline_actions(state: WorldState) -> np.ndarray:
    """(B, A, 2) unit actions toward every agent's current target (zero once there)."""
    return _unit(state.current_target_pos - state.agent_pos)


def pursuit_actions(state: WorldState) -> np.ndarray:
    """(B, O, 2) actions of every opponent straight at its agent's current position.

    The straight-line rule for external opponents (``obstacle_control: external``): a full
    step toward the agent, never past it, so that with the paper's chase settings it moves
    them as the built-in ``chase`` does (to rounding).
    """
    rows = np.arange(state.n_worlds)[:, None]
    offset = state.agent_pos[rows, np.maximum(state.obstacle_chases, 0)] - state.obstacle_pos
    dist = np.sqrt(offset[..., 0] ** 2 + offset[..., 1] ** 2)
    return offset / np.maximum(np.maximum(dist, state.obstacle_step), 1e-12)[..., None]


class TargetToTargetPolicy:
    """The straight-line baseline as a team policy (:class:`~sb3_robosoccer.sim.policy.TeamPolicy`).

    :meth:`act` and ``policy(obs, state)`` read the world state (the observation is not
    needed); :meth:`predict` follows SB3's signature and reads observations of any shape
    ``(..., D)``, so it drops in wherever a model is expected.

    :param domain: the domain whose observation layout ``predict`` reads
    """

    name = "baseline"

    def __init__(self, domain: str | DomainConfig = "simple") -> None:
        self.config = domain_config(domain)

    def act(self, state: WorldState) -> np.ndarray:
        """(B, A, 2) actions for every agent of every world."""
        return baseline_actions(state)

    def __call__(self, obs: np.ndarray | None, state: WorldState) -> np.ndarray:
        """(B, A, 2) actions for every agent of every world (``obs`` is not used)."""
        return baseline_actions(state)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Actions (..., 2) float32 for observations (..., D), as ``BasePolicy.predict``."""
        return _unit(target_offset(self.config, observation)).astype(np.float32), None
