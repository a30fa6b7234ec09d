"""The batched robosoccer world: B independent worlds stepped as one array operation.

State is a :class:`WorldState` of arrays whose first axis is the world (problem), then
agents, obstacles or targets. :func:`transition` moves every agent and obstacle of every
world at once and evaluates reaching, collisions, rewards and done flags with array
operations only; nothing here knows about Gymnasium, SB3 or the CLI. :class:`World` is
the stateful handle the adapters (Gymnasium env, VecEnv, team evaluation) hold.

Semantics follow ``SPEC.md``: an action ``a`` becomes the displacement
``v_a * a / max(1, |a|)``; positions are clipped to the field; all agents and obstacles
move simultaneously (a chasing obstacle moves toward its agent's position before the
move, by that agent's step length, never past it); then events are evaluated on the new
positions. An agent that reached its last target is done: from the next step on it no
longer moves, collides, counts as an obstacle for its teammates, or is chased.

Obstacle entities (what an agent observes and its reward sums over) are, in this
order: the obstacles, the other agents still in play, and the targets other than the
agent's current one (:func:`entity_distances`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sb3_robosoccer.domains import DomainConfig, load_domain
from sb3_robosoccer.problems import generate_problems

__all__ = ["Entities", "StepEvents", "World", "WorldState", "entity_distances", "gather", "transition"]


def gather(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Row-wise gather along axis 1: ``out[r, ...j] = values[r, idx[r, ...j]]``.

    :param values: (R, E, *rest)
    :param idx: (R, *k) integers in ``[0, E)``
    :return: (R, *k, *rest)

    One flat ``take``: several times faster than ``np.take_along_axis`` on the small
    trailing axes of the world's arrays.
    """
    R, E = values.shape[:2]
    flat = idx.reshape(R, -1) + (np.arange(R) * E)[:, None]
    out = values.reshape(R * E, *values.shape[2:]).take(flat.ravel(), axis=0)
    return out.reshape(idx.shape + values.shape[2:])


def _gather_per_agent(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``values`` (B, A, E), ``idx`` (B, A, N) -> (B, A, N)."""
    B, A, E = values.shape
    return gather(values.reshape(B * A, E), idx.reshape(B * A, -1)).reshape(idx.shape)


@dataclass
class WorldState:
    """The state of B worlds. Shapes: B worlds, A agents, O obstacles, M targets.

    :param agent_pos: (B, A, 2) agent centres, metres
    :param agent_radius: (B, A) collision radii
    :param agent_speed: (B, A) maximum step lengths, metres per step
    :param agent_targets: (B, A, M) each agent's visiting order (target indices)
    :param agent_progress: (B, A) targets reached so far; ``progress == M`` is done
    :param obstacle_pos: (B, O, 2) obstacle centres
    :param obstacle_radius: (B, O) keep-out radii
    :param obstacle_chases: (B, O) the agent an obstacle chases, -1 for a static one
    :param target_pos: (B, M, 2) target centres (all targets share ``target_radius``)
    :param t: (B,) steps taken
    :param seed: (B,) the seed of each world's problem
    :param problem: (B,) the index of each world's problem
    """

    agent_pos: np.ndarray
    agent_radius: np.ndarray
    agent_speed: np.ndarray
    agent_targets: np.ndarray
    agent_progress: np.ndarray
    obstacle_pos: np.ndarray
    obstacle_radius: np.ndarray
    obstacle_chases: np.ndarray
    target_pos: np.ndarray
    t: np.ndarray
    seed: np.ndarray
    problem: np.ndarray

    @property
    def n_worlds(self) -> int:
        return self.agent_pos.shape[0]

    @property
    def done(self) -> np.ndarray:
        """(B, A) agents that reached all their targets."""
        return self.agent_progress >= self.agent_targets.shape[-1]

    @property
    def current_target(self) -> np.ndarray:
        """(B, A) index of each agent's current target (its last one once done)."""
        M = self.agent_targets.shape[-1]
        step = np.minimum(self.agent_progress, M - 1)[..., None]
        return _gather_per_agent(self.agent_targets, step)[..., 0]

    @property
    def current_target_pos(self) -> np.ndarray:
        """(B, A, 2) centre of each agent's current target."""
        return gather(self.target_pos, self.current_target)

    def copy(self) -> WorldState:
        """A deep copy (a few small arrays: cheap)."""
        return WorldState(**{f.name: getattr(self, f.name).copy() for f in dataclasses.fields(self)})

    def take(self, index: np.ndarray | slice | list[int]) -> WorldState:
        """The worlds at ``index`` along the batch axis, as a new state."""
        return WorldState(**{f.name: getattr(self, f.name)[index] for f in dataclasses.fields(self)})

    def repeat(self, k: int) -> WorldState:
        """Every world ``k`` times in a row: world ``b`` becomes worlds ``b*k .. b*k+k-1``."""
        return WorldState(
            **{f.name: np.repeat(getattr(self, f.name), k, axis=0) for f in dataclasses.fields(self)}
        )

    def put(self, index: np.ndarray, other: WorldState) -> None:
        """Overwrite the worlds at ``index`` with the worlds of ``other``, in place."""
        for f in dataclasses.fields(self):
            getattr(self, f.name)[index] = getattr(other, f.name)


class Entities(NamedTuple):
    """Obstacle entities seen by every agent of every world (E = O + A + M).

    :param pos: (B, E, 2) centres: obstacles, then agents, then targets
    :param radius: (B, E) their radii
    :param dist: (B, A, E) centre distance from each agent
    :param valid: (B, A, E) whether the entity is an obstacle entity for that agent
    """

    pos: np.ndarray
    radius: np.ndarray
    dist: np.ndarray
    valid: np.ndarray


class StepEvents(NamedTuple):
    """What happened in one step, per world and agent.

    :param reward: (B, A) the step's reward (0 for agents not in play)
    :param reached: (B, A) the agent reached its current target this step
    :param collided: (B, A) the agent was in collision (in play only)
    :param clearance: (B, A) smallest ``|p_a - p_o| - r_a - r_o`` over obstacles and
        teammates in play (``inf`` when there are none; negative means collision)
    :param step_length: (B, A) length of the agent's displacement
    :param in_play: (B, A) agents that were in play during the step
    :param terminated: (B,) every agent is done
    :param truncated: (B,) the horizon was reached first
    """

    reward: np.ndarray
    reached: np.ndarray
    collided: np.ndarray
    clearance: np.ndarray
    step_length: np.ndarray
    in_play: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray


def entity_distances(
    config: DomainConfig, state: WorldState, agent_pos: np.ndarray | None = None
) -> Entities:
    """Obstacle entities of every agent, with distances from ``agent_pos``.

    Valid entities for agent ``a``: every obstacle; every other agent in play; every
    target other than ``a``'s current one.

    :param agent_pos: (B, A, 2) positions to measure from (default ``state.agent_pos``)
    """
    if agent_pos is None:
        agent_pos = state.agent_pos
    B, A = state.agent_radius.shape
    O = state.obstacle_radius.shape[1]
    M = state.target_pos.shape[1]
    pos = np.concatenate([state.obstacle_pos, agent_pos, state.target_pos], axis=1)
    radius = np.concatenate(
        [state.obstacle_radius, state.agent_radius, np.full((B, M), config.target_radius)], axis=1
    )
    dx = agent_pos[:, :, None, 0] - pos[:, None, :, 0]
    dy = agent_pos[:, :, None, 1] - pos[:, None, :, 1]
    dist = np.sqrt(dx * dx + dy * dy)
    in_play = ~state.done
    valid = np.ones((B, A, O + A + M), dtype=bool)
    valid[:, :, O : O + A] = in_play[:, None, :] & ~np.eye(A, dtype=bool)
    valid[:, :, O + A :] = np.arange(M) != state.current_target[..., None]
    return Entities(pos, radius, dist, valid)


def closest(entities: Entities, n: int, ordered: bool) -> tuple[np.ndarray, np.ndarray]:
    """Indices (B, A, n) of the ``n`` closest valid entities and whether each slot holds one.

    With ``ordered`` the slots go closest first; otherwise they are the ``n`` closest in
    no particular order (cheaper, enough for sums). Exact ties in distance (of measure
    zero between real entities) are broken deterministically but not by entity order.
    """
    masked = np.where(entities.valid, entities.dist, np.inf)
    E = masked.shape[-1]
    if E > n:
        idx = np.argpartition(masked, n - 1, axis=-1)[..., :n]
        d = _gather_per_agent(masked, idx)
    else:
        idx, d = np.broadcast_to(np.arange(E), masked.shape), masked
    if ordered:
        order = np.argsort(d, axis=-1, kind="stable")
        idx, d = _gather_per_agent(idx, order), _gather_per_agent(d, order)
    return idx, np.isfinite(d)


def _reward(
    config: DomainConfig,
    state: WorldState,
    entities: Entities,
    new_pos: np.ndarray,
    target_pos: np.ndarray,
    reached: np.ndarray,
    collided: np.ndarray,
    in_play: np.ndarray,
) -> np.ndarray:
    rc = config.reward
    to_target = new_pos - target_pos
    d_target = np.sqrt(to_target[..., 0] ** 2 + to_target[..., 1] ** 2)
    if rc.mode == "paper":
        idx, filled = closest(entities, config.observation.n_closest, ordered=False)
        d = _gather_per_agent(entities.dist, idx)
        r_e = gather(entities.radius, idx)
        gap = d - (r_e + state.agent_radius[..., None])
        g = np.where(gap >= 0, rc.beta1 * gap, rc.beta2 * gap)
        reward = -rc.alpha * d_target + np.sum(np.where(filled, g, 0.0), axis=-1)
    else:
        before = state.agent_pos - target_pos
        d_before = np.sqrt(before[..., 0] ** 2 + before[..., 1] ** 2)
        progress = (d_before - d_target) / state.agent_speed
        reward = rc.target_bonus * reached - rc.collision_penalty * collided + rc.progress_weight * progress
    return np.where(in_play, reward, 0.0)


def transition(
    config: DomainConfig, state: WorldState, actions: np.ndarray
) -> tuple[WorldState, StepEvents, Entities]:
    """One step of every world; returns the next state, the events and the entities.

    The returned :class:`Entities` hold the distances from the new positions with the
    validity of the *next* state, ready for the next observation. ``state`` is not
    modified.

    :param actions: (B, A, 2) finite actions; each is clipped radially to length 1
    :raises ValueError: an action is NaN or infinite, or the shape is wrong
    """
    actions = np.asarray(actions, dtype=np.float64)
    B, A = state.agent_radius.shape
    if actions.shape != (B, A, 2):
        raise ValueError(f"actions must have shape {(B, A, 2)}, got {actions.shape}")
    if not np.isfinite(actions).all():
        raise ValueError("actions must be finite: got NaN or infinite values")
    f = config.field
    in_play = ~state.done

    # Agents: radial clip, own step length, frozen once done, clipped to the field.
    norm = np.sqrt(actions[..., 0] ** 2 + actions[..., 1] ** 2)
    scale = np.where(in_play, state.agent_speed / np.maximum(1.0, norm), 0.0)
    new_pos = state.agent_pos + actions * scale[..., None]
    np.clip(new_pos[..., 0], 0.0, f.length, out=new_pos[..., 0])
    np.clip(new_pos[..., 1], 0.0, f.width, out=new_pos[..., 1])
    moved = new_pos - state.agent_pos
    step_length = np.sqrt(moved[..., 0] ** 2 + moved[..., 1] ** 2)

    # Obstacles: chase the chased agent's position before the move, by its step length.
    obstacle_pos = state.obstacle_pos
    if state.obstacle_chases.size and (state.obstacle_chases >= 0).any():
        chased = np.maximum(state.obstacle_chases, 0)
        goal = gather(state.agent_pos, chased)
        speed = gather(state.agent_speed, chased)
        active = (state.obstacle_chases >= 0) & gather(in_play, chased)
        delta = goal - obstacle_pos
        dist = np.sqrt(delta[..., 0] ** 2 + delta[..., 1] ** 2)
        frac = np.where(active & (dist > 0), np.minimum(speed, dist) / np.maximum(dist, 1e-300), 0.0)
        obstacle_pos = obstacle_pos + delta * frac[..., None]

    moved_state = dataclasses.replace(state, agent_pos=new_pos, obstacle_pos=obstacle_pos)
    entities = entity_distances(config, moved_state)

    # Collisions with obstacles and teammates in play (validity as before the step).
    O = state.obstacle_radius.shape[1]
    body = slice(0, O + A)
    gap = entities.dist[..., body] - (entities.radius[:, None, body] + state.agent_radius[..., None])
    gap = np.where(entities.valid[..., body], gap, np.inf)
    clearance = gap.min(axis=-1) if O + A else np.full((B, A), np.inf)
    collided = in_play & (clearance < 0)

    # Reaching the current target (the pre-switch target also scores the reward).
    target_pos = state.current_target_pos
    to_target = new_pos - target_pos
    reached = in_play & (
        to_target[..., 0] ** 2 + to_target[..., 1] ** 2 <= (config.target_radius + state.agent_radius) ** 2
    )
    reward = _reward(config, state, entities, new_pos, target_pos, reached, collided, in_play)

    progress = state.agent_progress + reached
    t = state.t + 1
    next_state = dataclasses.replace(moved_state, agent_progress=progress, t=t)
    done = next_state.done
    terminated = done.all(axis=-1)
    truncated = (t >= config.horizon) & ~terminated
    events = StepEvents(reward, reached, collided, clearance, step_length, in_play, terminated, truncated)

    # Validity for the next state: the new current targets, and who is still in play.
    M = state.target_pos.shape[1]
    if reached.any():
        valid = entities.valid.copy()
        valid[:, :, O : O + A] &= ~done[:, None, :]
        valid[:, :, O + A :] = np.arange(M) != next_state.current_target[..., None]
        entities = entities._replace(valid=valid)
    return next_state, events, entities


class World:
    """B worlds of one domain, stepped together.

    :param domain: a domain name, YAML path, mapping or :class:`DomainConfig`
    """

    def __init__(self, domain: str | DomainConfig = "simple") -> None:
        self.config = load_domain(domain)
        self.state: WorldState | None = None
        self._entities: Entities | None = None

    @property
    def n_worlds(self) -> int:
        return 0 if self.state is None else self.state.n_worlds

    def make_state(self, seeds: np.ndarray | list[int], problems: np.ndarray | list[int]) -> WorldState:
        """A fresh state holding problems ``(seeds[i], problems[i])``."""
        arrays = generate_problems(self.config, seeds, problems)
        B, A = arrays["agent_radius"].shape
        return WorldState(
            **arrays,
            agent_progress=np.zeros((B, A), dtype=np.int64),
            t=np.zeros(B, dtype=np.int64),
            seed=np.asarray(seeds, dtype=np.int64).reshape(-1).copy(),
            problem=np.asarray(problems, dtype=np.int64).reshape(-1).copy(),
        )

    def reset(
        self, seeds: np.ndarray | list[int] | int, problems: np.ndarray | list[int] | None = None
    ) -> WorldState:
        """Load problems into the batch and return the new state.

        ``reset(seed, [0, 1, 2])`` loads problems 0-2 of one seed; ``reset(seeds, problems)``
        takes one (seed, problem) pair per world.
        """
        if problems is None:
            problems = [0]
        problems = np.asarray(problems, dtype=np.int64).reshape(-1)
        seeds = np.broadcast_to(np.asarray(seeds, dtype=np.int64), problems.shape)
        self.state = self.make_state(seeds, problems)
        self._entities = None
        return self.state

    def reset_worlds(self, index: np.ndarray, seeds: np.ndarray, problems: np.ndarray) -> None:
        """Replace the worlds at ``index`` with new problems (auto-reset of a VecEnv)."""
        self.put(index, self.make_state(seeds, problems))

    def put(self, index: np.ndarray, state: WorldState) -> None:
        """Overwrite the worlds at ``index`` with the worlds of ``state``."""
        assert self.state is not None, "call reset() first"
        self.state.put(index, state)
        self._entities = None

    def set_state(self, state: WorldState) -> None:
        """Restore a state taken with :meth:`get_state` (or built elsewhere)."""
        self.state = state.copy()
        self._entities = None

    def get_state(self) -> WorldState:
        """A copy of the current state, to restore later with :meth:`set_state`."""
        assert self.state is not None, "call reset() first"
        return self.state.copy()

    def step(self, actions: np.ndarray) -> StepEvents:
        """Advance every world by one step with actions of shape (B, A, 2)."""
        assert self.state is not None, "call reset() first"
        self.state, events, self._entities = transition(self.config, self.state, actions)
        return events

    def entities(self) -> Entities:
        """Obstacle entities of the current state (cached after a step)."""
        assert self.state is not None, "call reset() first"
        if self._entities is None:
            self._entities = entity_distances(self.config, self.state)
        return self._entities

    def score_actions(self, actions: np.ndarray) -> np.ndarray:
        """Rewards of K candidate joint actions from the current state, not committed.

        :param actions: (B, K, A, 2): for every world, K joint actions
        :return: (B, K, A) the reward every agent would get
        """
        assert self.state is not None, "call reset() first"
        actions = np.asarray(actions, dtype=np.float64)
        B, A = self.state.agent_radius.shape
        if actions.ndim != 4 or actions.shape[0] != B or actions.shape[2:] != (A, 2):
            raise ValueError(f"actions must have shape ({B}, K, {A}, 2), got {actions.shape}")
        K = actions.shape[1]
        _, events, _ = transition(self.config, self.state.repeat(K), actions.reshape(B * K, A, 2))
        return events.reward.reshape(B, K, A)
