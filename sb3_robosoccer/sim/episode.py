"""One problem's whole episode, recorded for plotting, animation and inspection.

:func:`record_episode` runs a policy on one problem of a domain in a single-world
:class:`~sb3_robosoccer.sim.world.World` and keeps every position and event, as an
:class:`Episode` of plain numpy arrays. Index ``t`` of the position arrays is the state
after ``t`` steps (index 0 is the start); index ``t`` of the event arrays (``collided``,
``reached``) is step ``t + 1``, evaluated on positions ``t + 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.policy import TeamPolicy
from sb3_robosoccer.sim.world import World

__all__ = ["Episode", "record_episode"]


@dataclass
class Episode:
    """The whole episode of one problem. T steps, A agents, O obstacles, M targets.

    :param config: the domain the problem was drawn from
    :param seed: the problem's seed
    :param problem: the problem's index within the seed
    :param agent_pos: (T+1, A, 2) agent centres after each step (row 0: the start)
    :param obstacle_pos: (T+1, O, 2) obstacle centres after each step
    :param agent_radius: (A,) agent collision radii
    :param agent_speed: (A,) agent maximum step lengths (m per step)
    :param obstacle_radius: (O,) obstacle keep-out radii
    :param obstacle_chases: (O,) the agent each obstacle chases, -1 for a static one
    :param target_pos: (M, 2) target centres
    :param target_radius: the radius of every target
    :param agent_targets: (A, M) each agent's visiting order (target indices)
    :param progress: (T+1, A) targets each agent had reached after each step
    :param collided: (T, A) the agent was in collision at step ``t + 1`` (in play only)
    :param reached: (T, A) the agent reached its current target at step ``t + 1``
    """

    config: DomainConfig
    seed: int
    problem: int
    agent_pos: np.ndarray
    obstacle_pos: np.ndarray
    agent_radius: np.ndarray
    agent_speed: np.ndarray
    obstacle_radius: np.ndarray
    obstacle_chases: np.ndarray
    target_pos: np.ndarray
    target_radius: float
    agent_targets: np.ndarray
    progress: np.ndarray
    collided: np.ndarray
    reached: np.ndarray

    @property
    def n_steps(self) -> int:
        """T, the number of steps taken."""
        return int(self.collided.shape[0])

    @property
    def n_agents(self) -> int:
        return int(self.agent_radius.shape[0])

    @property
    def n_targets(self) -> int:
        return int(self.target_pos.shape[0])

    @property
    def targets_reached(self) -> int:
        """Targets reached by all agents together (the metric ``n_tau``)."""
        return int(self.progress[-1].sum())

    @property
    def collisions(self) -> int:
        """(agent, step) pairs in collision while in play (the metric ``n_c``)."""
        return int(self.collided.sum())

    @property
    def terminated(self) -> bool:
        """Every agent reached all its targets."""
        return bool((self.progress[-1] >= self.n_targets).all())

    def done(self, step: int) -> np.ndarray:
        """(A,) agents that had reached all their targets after ``step`` steps."""
        return self.progress[step] >= self.n_targets


def record_episode(
    domain: str | DomainConfig,
    seed: int,
    problem: int,
    policy: TeamPolicy | None = None,
) -> Episode:
    """Run ``policy`` on problem ``problem`` of seed ``seed`` until the episode ends.

    The world is reset with ``World(domain).reset(seed, [problem])`` and stepped with
    ``policy.act(world.state)`` until every agent is done (terminated) or the horizon is
    reached (truncated).

    :param domain: a domain name, YAML path or :class:`DomainConfig`
    :param seed: the problem's seed (non-negative)
    :param problem: the problem's index (non-negative)
    :param policy: anything with ``act(state) -> (B, A, 2)`` actions; ``None`` is the
        target-to-target baseline (:class:`~sb3_robosoccer.sim.baselines.TargetToTargetPolicy`)
    :raises ValueError: a negative seed or problem (or one above 2**63 - 1), or actions of the wrong shape or
        not finite
    :raises DomainError: the domain cannot be loaded
    """
    for what, value in (("seed", seed), ("problem", problem)):
        if int(value) > 2**63 - 1:  # held as int64 in the world's state
            raise ValueError(f"{what} {value} is out of range: at most {2**63 - 1}")
    world = World(domain)
    config = world.config
    if policy is None:
        policy = TargetToTargetPolicy(config)
    first = world.reset(int(seed), [int(problem)]).copy()
    state = first
    agent_pos = [state.agent_pos[0].copy()]
    obstacle_pos = [state.obstacle_pos[0].copy()]
    progress = [state.agent_progress[0].copy()]
    collided: list[np.ndarray] = []
    reached: list[np.ndarray] = []
    while True:
        events = world.step(policy.act(world.state))
        state = world.state
        assert state is not None
        agent_pos.append(state.agent_pos[0].copy())
        obstacle_pos.append(state.obstacle_pos[0].copy())
        progress.append(state.agent_progress[0].copy())
        collided.append(events.collided[0].copy())
        reached.append(events.reached[0].copy())
        if events.terminated[0] or events.truncated[0]:
            break
    A = first.agent_radius.shape[1]
    return Episode(
        config=config,
        seed=int(seed),
        problem=int(problem),
        agent_pos=np.stack(agent_pos),
        obstacle_pos=np.stack(obstacle_pos),
        agent_radius=first.agent_radius[0].copy(),
        agent_speed=first.agent_speed[0].copy(),
        obstacle_radius=first.obstacle_radius[0].copy(),
        obstacle_chases=first.obstacle_chases[0].copy(),
        target_pos=first.target_pos[0].copy(),
        target_radius=float(config.target_radius),
        agent_targets=first.agent_targets[0].copy(),
        progress=np.stack(progress),
        collided=np.stack(collided).astype(bool).reshape(-1, A),
        reached=np.stack(reached).astype(bool).reshape(-1, A),
    )
