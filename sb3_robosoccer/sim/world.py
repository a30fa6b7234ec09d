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
positions. An agent reaches at most one target per step: when it is already within reach
of its next target as well, that one counts on a later step. An agent that reached its
last target is done: from the next step on it no longer moves, collides, counts as an
obstacle for its teammates, or is chased.

Obstacle entities (what an agent observes and its reward sums over) are, in this
order: the obstacles, the other agents still in play, and the targets other than the
agent's current one (:func:`entity_distances`). The N closest are those of smallest
centre distance, equal distances in that entity order (chasers that pile onto their
agent share a point), and the paper reward sums over them closest first.

**Opponents** (``obstacle_motion`` and the ``obstacle_*`` keys of
:class:`~sb3_robosoccer.sim.domains.DomainConfig`; the paper's domains use only the first
two motions with the defaults, and step exactly as before these options existed). Every
opponent aims at a point by its motion, from the state before the move, and steps toward
it by its own step length, never past it:

- ``static``: never moves.
- ``chase``: aims at its agent (drawn at reset). With ``obstacle_delay: k`` it aims where
  the agent was k steps before its pre-move position; before the first step an agent
  "was" at its start.
- ``intercept``: a constant-velocity lead. With ``q`` the (delayed) position a chaser
  would aim at and ``v`` the agent's displacement in the step that ended at ``q``, it
  aims at ``q + v * tau`` with ``tau = min(|q - p_o| / s_o, obstacle_lead_steps)``
  steps, the time it needs to get to ``q`` at its step length ``s_o``.
- ``patrol``: loops through ``obstacle_patrol_points`` points drawn with the problem,
  in order. A point within reach at the start of a step (one step length, or with a
  turn rate the radius ``s_o / (2 sin(turn / 2))`` of the tightest circle it can turn)
  is reached in this step, and the next point is aimed at from the next step on.
- Step length: ``obstacle_speed`` (a fraction drawn per obstacle) times the chased
  agent's step length; a patrol's fraction multiplies the middle of ``agent_speed``.
- A chaser or interceptor whose agent is done stands still; a patrol keeps patrolling.
- ``obstacle_noise`` (radians): the heading to the aim point is perturbed by seeded
  Gaussian noise every step, keyed by the episode's seed and problem, the step and the
  obstacle (:func:`sb3_robosoccer.sim.kernels._uniform`), so a state and its copies have the
  same future.
- ``obstacle_turn_rate`` (degrees): the heading may change by at most this much from
  the last step's displacement (an opponent at rest turns freely), so a sharp dodge
  gains distance. Without noise and turn limit the step is the paper's arithmetic:
  ``p_o + (aim - p_o) * min(s_o, d) / d``.
- Opponents are clipped to the field (a no-op for the paper's chase, which moves toward
  a point inside it).
- ``external`` (``obstacle_control: external``; opponents as agents, a second team in
  :class:`~sb3_robosoccer.envs.RoboSoccerParallelEnv`): problems are drawn as usual, then
  every opponent becomes external (a static one is an error of the domain). It keeps
  its drawn step length and its agent (a patrol, which has none, is assigned agent
  ``o mod A``), and moves by an action given with the step (``transition``'s
  ``obstacle_actions``, (B, O, 2)): ``s_o * u / max(1, |u|)``, radially clipped as an
  agent's move, without turn limit or heading noise, clipped to the field. Like a
  chaser it stands still once its agent is done. Its reward (pursuit) is
  :func:`pursuit_rewards`.

``obstacle_vel`` holds each opponent's last displacement (what a planner or an
observation may read as its velocity), ``agent_history`` the agents' earlier positions.

The per-world work runs in compiled kernels (:mod:`sb3_robosoccer.sim.kernels`); this
module holds the state, the rules in words, and the handle the adapters use.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from sb3_robosoccer.sim import kernels
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.problems import generate_problems

__all__ = [
    "BranchRoll",
    "Entities",
    "StepEvents",
    "World",
    "WorldState",
    "check_branches",
    "entity_distances",
    "gather",
    "pursuit_rewards",
    "score_branches",
    "score_first_agent",
    "transition",
]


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
    :param obstacle_kind: (B, O) each obstacle's motion, an index into
        :data:`~sb3_robosoccer.sim.domains.OBSTACLE_MOTIONS` (static 0, chase 1, intercept 2,
        patrol 3); default: chase where ``obstacle_chases >= 0``, else static
    :param obstacle_step: (B, O) each obstacle's step length, metres per step; default:
        its chased agent's step length (0 for a static one)
    :param obstacle_vel: (B, O, 2) each obstacle's last displacement; default 0
    :param obstacle_waypoints: (B, O, P, 2) each patrol's loop (unused by other motions);
        default: one point per obstacle, its own centre
    :param obstacle_waypoint: (B, O) the index of the point a patrol heads for; default 0
    :param agent_history: (B, H, A, 2) the agents' earlier positions, the last step's
        first (``H = obstacle_delay + 1``); before the first step an agent "was" where it
        starts. Default: the current positions, ``H = 1``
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
    obstacle_kind: np.ndarray | None = None
    obstacle_step: np.ndarray | None = None
    obstacle_vel: np.ndarray | None = None
    obstacle_waypoints: np.ndarray | None = None
    obstacle_waypoint: np.ndarray | None = None
    agent_history: np.ndarray | None = None

    def __post_init__(self) -> None:
        # The opponents' motion state defaults to the paper's: chase or stand still.
        chases = np.asarray(self.obstacle_chases)
        if self.obstacle_kind is None:
            self.obstacle_kind = np.where(chases >= 0, kernels.MOTION_CHASE, kernels.MOTION_STATIC)
        if self.obstacle_step is None:
            speed = gather(np.asarray(self.agent_speed, dtype=np.float64), np.maximum(chases, 0))
            self.obstacle_step = np.where(chases >= 0, speed, 0.0)
        if self.obstacle_vel is None:
            self.obstacle_vel = np.zeros(np.shape(self.obstacle_pos))
        if self.obstacle_waypoints is None:
            self.obstacle_waypoints = np.asarray(self.obstacle_pos, dtype=np.float64)[:, :, None].copy()
        if self.obstacle_waypoint is None:
            self.obstacle_waypoint = np.zeros(chases.shape, dtype=np.int64)
        if self.agent_history is None:
            self.agent_history = np.asarray(self.agent_pos, dtype=np.float64)[:, None].copy()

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
    :param nearest: (B, A, N) where known, the indices of the N closest valid entities,
        closest first (equal distances in entity order), -1 padded; -2 in the first slot
        of the rows not computed (:func:`sb3_robosoccer.sim.observation.observe` selects
        those itself); None: no row computed
    """

    pos: np.ndarray
    radius: np.ndarray
    dist: np.ndarray
    valid: np.ndarray
    nearest: np.ndarray | None = None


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


def _entity_arrays(state: WorldState) -> tuple[np.ndarray, ...]:
    """Empty (pos, radius, dist, valid) arrays for the entities of ``state``'s worlds."""
    B, A = state.agent_radius.shape
    E = state.obstacle_radius.shape[1] + A + state.target_pos.shape[1]
    return np.empty((B, E, 2)), np.empty((B, E)), np.empty((B, A, E)), np.empty((B, A, E), dtype=bool)


def entity_distances(
    config: DomainConfig, state: WorldState, agent_pos: np.ndarray | None = None
) -> Entities:
    """Obstacle entities of every agent, with distances from ``agent_pos``.

    Valid entities for agent ``a``: every obstacle; every other agent in play; every
    target other than ``a``'s current one.

    :param agent_pos: (B, A, 2) positions to measure from (default ``state.agent_pos``);
        the agents' own entities sit there too
    """
    if agent_pos is not None:
        state = dataclasses.replace(state, agent_pos=np.asarray(agent_pos, dtype=np.float64))
    pos, radius, dist, valid = _entity_arrays(state)
    kernels.entities_worlds(
        *_c(state.agent_pos, state.agent_radius, state.agent_targets, state.agent_progress),
        *_c(state.obstacle_pos, state.obstacle_radius, state.target_pos),
        float(config.target_radius),
        pos,
        radius,
        dist,
        valid,
    )
    return Entities(pos, radius, dist, valid)


def _c(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """C-contiguous views (copies only where needed) for the kernels."""
    return tuple(np.ascontiguousarray(x) for x in arrays)


def _history(history: np.ndarray, H: int) -> np.ndarray:
    """``history`` with at least ``H`` entries: the oldest one repeated (before the first
    step an agent was where it started)."""
    if history.shape[1] >= H:
        return history
    pad = np.repeat(history[:, -1:], H - history.shape[1], axis=1)
    return np.concatenate([history, pad], axis=1)


# What the kernel reads as the opponents' actions when none are external (never indexed).
_NO_OBSTACLE_ACTIONS = np.zeros((0, 0, 2))


def pursuit_rewards(
    config: DomainConfig, state: WorldState, next_state: WorldState, in_play: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The external opponents' rewards for one step, and their contacts: (B, O) each.

    An opponent pursues its agent (``obstacle_chases``): ``reward.pursuit_contact`` for a
    step that ends in contact with it (``|p_o - p_c| < r_o + r_c``, the agent's collision
    rule) while the agent was in play, plus ``reward.pursuit_progress`` times the distance
    it closed in the step, in units of its own step length (a dense signal toward the
    contact). Zero once the agent is done.

    :param state: the state before the step
    :param next_state: the state after it
    :param in_play: (B, A) the agents in play during the step (``StepEvents.in_play``)
    """
    chased = np.maximum(state.obstacle_chases, 0)
    rows = np.arange(state.n_worlds)[:, None]
    live = in_play[rows, chased]
    reach = next_state.obstacle_radius + state.agent_radius[rows, chased]
    before = np.linalg.norm(state.obstacle_pos - state.agent_pos[rows, chased], axis=-1)
    after = np.linalg.norm(next_state.obstacle_pos - next_state.agent_pos[rows, chased], axis=-1)
    contact = live & (after < reach)
    step = np.maximum(state.obstacle_step, 1e-12)
    rc = config.reward
    reward = rc.pursuit_contact * contact + rc.pursuit_progress * (before - after) / step
    return np.where(live, reward, 0.0), contact


def _state_inputs(config: DomainConfig, state: WorldState, history: np.ndarray) -> tuple[Any, ...]:
    """The kernels' first arguments: the state's arrays and the opponents' rules."""
    turn = -1.0 if config.obstacle_turn_rate is None else math.radians(config.obstacle_turn_rate)
    turn_reach = 0.0 if turn <= 0 else 1.0 / (2.0 * math.sin(0.5 * turn))
    return (
        *_c(state.agent_pos, state.agent_radius, state.agent_speed, state.agent_targets),
        *_c(state.agent_progress, state.obstacle_pos, state.obstacle_radius, state.obstacle_chases),
        *_c(state.target_pos, history, state.obstacle_kind, state.obstacle_step, state.obstacle_vel),
        *_c(state.obstacle_waypoints, state.obstacle_waypoint, state.seed, state.problem, state.t),
        int(config.obstacle_delay),
        turn,
        math.cos(turn),
        math.sin(turn),
        turn_reach,
        float(config.obstacle_noise),
        float(config.obstacle_lead_steps),
    )


#: The kernels' reward modes by ``reward.mode`` and ``reward.progress``.
_REWARD_MODES = {
    ("paper", "target"): kernels.REWARD_PAPER,
    ("score", "target"): kernels.REWARD_SCORE,
    ("score", "route"): kernels.REWARD_ROUTE,
}


def _rule_inputs(config: DomainConfig) -> tuple[Any, ...]:
    """The kernels' field and reward arguments."""
    f, rc = config.field, config.reward
    return (
        float(f.length),
        float(f.width),
        float(config.target_radius),
        _REWARD_MODES[rc.mode, rc.progress],
        int(config.observation.n_closest),
        float(rc.alpha),
        float(rc.beta1),
        float(rc.beta2),
        float(rc.target_bonus),
        float(rc.collision_penalty),
        float(rc.progress_weight),
    )


def _obstacle_actions(
    config: DomainConfig, B: int, O: int, obstacle_actions: np.ndarray | None
) -> np.ndarray:
    """The external opponents' actions, checked (a placeholder for built-in motions)."""
    if config.obstacle_control != "external":
        return _NO_OBSTACLE_ACTIONS
    if obstacle_actions is None:
        raise ValueError(
            f"domain {config.name!r} has external opponents (obstacle_control: external): "
            "pass obstacle_actions (B, O, 2)"
        )
    obstacle_actions = np.ascontiguousarray(obstacle_actions, dtype=np.float64)
    if obstacle_actions.shape != (B, O, 2):
        raise ValueError(f"obstacle_actions must have shape {(B, O, 2)}, got {obstacle_actions.shape}")
    if not np.isfinite(obstacle_actions).all():
        raise ValueError("obstacle_actions must be finite: got NaN or infinite values")
    return obstacle_actions


def score_first_agent(
    config: DomainConfig,
    state: WorldState,
    candidates: np.ndarray,
    actions: np.ndarray,
    obstacle_actions: np.ndarray | None = None,
) -> np.ndarray:
    """(B, K) the one-step reward agent 0 of every world gets for each of its K
    ``candidates`` (B, K, 2), its teammates playing ``actions[:, 1:]`` (``actions[:, 0]``
    is not read); nothing is committed.

    The same numbers as a :func:`transition` of K copies of every world, one per
    candidate (``World.score_actions``), at about the cost of one step: no opponent's or
    teammate's move depends on agent 0's own (they aim at the state before the move), so
    the world moves once and only agent 0's events are computed per candidate
    (:func:`sb3_robosoccer.sim.kernels.score_first_worlds`).

    :raises ValueError: a candidate or an action is NaN or infinite, or a shape is wrong
    """
    candidates = np.ascontiguousarray(candidates, dtype=np.float64)
    actions = np.ascontiguousarray(actions, dtype=np.float64)
    B, A = state.agent_radius.shape
    O, E = state.obstacle_radius.shape[1], state.obstacle_radius.shape[1] + A + state.target_pos.shape[1]
    if candidates.ndim != 3 or candidates.shape[0] != B or candidates.shape[2] != 2:
        raise ValueError(f"candidates must have shape ({B}, K, 2), got {candidates.shape}")
    if actions.shape != (B, A, 2):
        raise ValueError(f"actions must have shape {(B, A, 2)}, got {actions.shape}")
    if not (np.isfinite(candidates).all() and np.isfinite(actions[:, 1:]).all()):
        raise ValueError("actions must be finite: got NaN or infinite values")
    obstacle_actions = _obstacle_actions(config, B, O, obstacle_actions)
    history = _history(state.agent_history, config.obstacle_delay + 1)
    n = min(config.observation.n_closest, E)
    scores = np.empty(candidates.shape[:2])
    kernels.over_worlds(kernels.score_first_worlds, kernels.score_first_worlds_parallel, B)(
        *_state_inputs(config, state, history),
        actions,
        obstacle_actions,
        *_rule_inputs(config),
        candidates,
        scores,
        np.empty_like(state.agent_pos),
        np.empty_like(state.obstacle_pos),
        np.empty_like(state.obstacle_vel),
        np.empty_like(state.obstacle_waypoint),
        np.empty((B, E, 2)),
        np.empty((B, E)),
        np.empty((B, A, E)),
        np.empty((B, A), dtype=bool),
        np.empty((B, A), dtype=np.int64),
        np.empty((B, n)),
        np.empty((B, n), dtype=np.int64),
    )
    return scores


class BranchRoll:
    """The shared roll of :func:`score_branches` for a batch of B worlds over ``horizon``
    steps, kept from one call to the next (what :class:`World` holds for its batch).

    A decision's roll moves everything but agent 0 ``horizon`` steps on. At the next
    decision its steps 1 to R = ``min(horizon - 1, obstacle_delay)`` still hold (agent
    0's chasers aim at where it was ``obstacle_delay`` steps before), so a call that
    finds a world one step past its kept roll (the same problem, its teammates and
    opponents where the roll had them after its first step) takes those and rolls only
    the rest. The numbers are those of a fresh roll, bit for bit; a world that does not
    fit is rolled afresh. :meth:`forget` drops worlds whose problems were replaced.
    With R = 0 (no delay, or one step) nothing is worth keeping: :attr:`steps` is 0.

    The check covers what moves (positions, velocities, progress, patrol points), not a
    problem's fixed parts (radii, speeds, targets, motions): a caller that edits those in
    place in a kept world calls :meth:`forget` (:class:`World` does on every
    :meth:`~World.put`, and drops the roll when its state is set).
    """

    def __init__(self, config: DomainConfig, n_worlds: int, horizon: int, history: int) -> None:
        self.config, self.n_worlds, self.horizon = config, int(n_worlds), int(horizon)
        self.history = int(history)  # the entries of the position history the kernels read
        self.steps = min(self.horizon - 1, config.obstacle_delay)  # R: the steps a next call can take
        B, S, H = self.n_worlds, self.steps + 1, self.history
        A, O = config.n_agents, config.n_obstacles
        self.t = np.full(B, -1, dtype=np.int64)  # the step each world's roll was made at; -1: none
        self.seed = np.full(B, -1, dtype=np.int64)
        self.problem = np.full(B, -1, dtype=np.int64)
        self.arrays = (
            np.empty(B, dtype=bool),  # agent 0 in play
            np.empty((B, H, A, 2)),  # the position histories after step 0
            np.empty((B, S, A, 2)),  # after step i: agent positions (agent 0's is not read)
            np.empty((B, S, A), dtype=np.int64),  # progress
            np.empty((B, S, O, 2)),  # opponents' positions
            np.empty((B, S, O, 2)),  # velocities
            np.empty((B, S, O), dtype=np.int64),  # patrol points
            np.empty((B, S), dtype=bool),  # the teammates done
        )

    def fits(self, config: DomainConfig, n_worlds: int, horizon: int, history: int) -> bool:
        """Whether this roll is for ``n_worlds`` worlds of ``config`` with ``history``
        entries of position history, over ``horizon`` steps."""
        shape = (self.n_worlds, self.horizon, self.history) == (n_worlds, horizon, history)
        return shape and (self.config is config or self.config == config)

    def forget(self, index: np.ndarray | slice = slice(None)) -> None:
        """Drop the kept roll of the worlds at ``index`` (all by default)."""
        self.t[index] = -1


def check_branches(horizon: int, continuation: Any, hold: int, policies: bool = False) -> None:
    """Check the arguments of h-step branch scores (:func:`score_branches`, the envs'
    ``score_actions``): ``horizon`` >= 1, ``continuation`` ``"hold"`` or ``"baseline"``
    (or, with ``policies``, a callable) and ``hold`` in [1, ``horizon``].

    :raises ValueError: one is out of range, named with the values given
    """
    known = continuation in ("hold", "baseline") or (policies and callable(continuation))
    if horizon < 1 or not known or not 1 <= hold <= horizon:
        kinds = "hold, baseline or a policy" if policies else "hold or baseline"
        raise ValueError(
            f"horizon must be >= 1, continuation {kinds} and hold in [1, horizon], "
            f"got {horizon}, {continuation!r}, {hold}"
        )


def score_branches(
    config: DomainConfig,
    state: WorldState,
    candidates: np.ndarray,
    horizon: int,
    gamma: float = 1.0,
    continuation: str = "hold",
    hold: int = 1,
    roll: BranchRoll | None = None,
) -> np.ndarray:
    """(B, K) agent 0's discounted returns ``sum_i gamma^i r_i`` over ``horizon`` steps for
    each of its K ``candidates`` (B, K, 2): the candidate for ``hold`` steps, then
    ``continuation`` (``"hold"``: the candidate again; ``"baseline"``: straight at its
    current target), its teammates straight at theirs; a branch stops counting once its
    episode ends. Nothing is committed.

    The same numbers as h steps (:func:`transition`) of K copies of every world
    (:func:`sb3_robosoccer.envs.core.score_controlled`), at about the cost of one roll of
    the world plus agent 0's own events per branch: only agent 0 and the opponents chasing
    it differ between the copies, so everything else moves once
    (:func:`sb3_robosoccer.sim.kernels.score_branches_worlds`). With ``roll`` (a
    :class:`BranchRoll` for this batch and horizon), the last call's roll is kept there
    and its steps that still hold are not rolled again: the same numbers.

    :raises ValueError: the domain's opponents are external (their actions depend on each
        copy's state), a candidate is NaN or infinite, an argument is out of range, or
        ``roll`` is for another domain, batch or horizon
    """
    if config.obstacle_control == "external":
        raise ValueError(f"domain {config.name!r} has external opponents: score its branches as copies")
    modes = {"hold": kernels.CONTINUE_HOLD, "baseline": kernels.CONTINUE_BASELINE}
    check_branches(horizon, continuation, hold)
    candidates = np.ascontiguousarray(candidates, dtype=np.float64)
    B = state.n_worlds
    if candidates.ndim != 3 or candidates.shape[0] != B or candidates.shape[2] != 2:
        raise ValueError(f"candidates must have shape ({B}, K, 2), got {candidates.shape}")
    if not np.isfinite(candidates).all():
        raise ValueError("actions must be finite: got NaN or infinite values")
    history = _history(state.agent_history, config.obstacle_delay + 1)
    if roll is not None and not roll.fits(config, B, horizon, history.shape[1]):
        raise ValueError(
            f"the roll is for {roll.n_worlds} worlds of domain {roll.config.name!r} over {roll.horizon} "
            f"steps, not {B} of {config.name!r} over {horizon}"
        )
    keep = roll is not None and roll.steps > 0
    if not keep:  # nothing kept: an empty roll, for the kernel's arguments (never indexed)
        roll = BranchRoll(config, 0, horizon, history.shape[1])
    scores = np.empty(candidates.shape[:2])
    kernels.over_worlds(kernels.score_branches_worlds, kernels.score_branches_worlds_parallel, B)(
        *_state_inputs(config, state, history),
        *_rule_inputs(config),
        candidates,
        int(horizon),
        int(hold),
        modes[continuation],
        float(gamma),
        int(config.horizon),
        scores,
        keep,
        *(roll.t, roll.seed, roll.problem, *roll.arrays),
    )
    return scores


def transition(
    config: DomainConfig,
    state: WorldState,
    actions: np.ndarray,
    observed: slice = slice(None),
    obstacle_actions: np.ndarray | None = None,
) -> tuple[WorldState, StepEvents, Entities]:
    """One step of every world; returns the next state, the events and the entities.

    The returned :class:`Entities` hold the distances from the new positions with the
    validity of the *next* state, ready for the next observation, and the N closest
    entities of the ``observed`` agents. ``state`` is not modified. The work is one
    compiled pass over the worlds (:func:`sb3_robosoccer.sim.kernels.step_worlds`).

    :param actions: (B, A, 2) finite actions; each is clipped radially to length 1
    :param observed: the agents whose rewards and next observations the caller reads
        (a Gymnasium env or VecEnv: its controlled agent; team evaluation: all). Their
        N closest entities are selected once, for the paper reward and the observation;
        the other agents' rewards are NaN. Selection is the most expensive part of a
        step, so naming fewer agents makes it cheaper; nothing else depends on it.
    :param obstacle_actions: (B, O, 2) finite actions of the external opponents
        (``obstacle_control: external``; required there, ignored otherwise)
    :raises ValueError: an action is NaN or infinite, or the shape is wrong
    """
    actions = np.ascontiguousarray(actions, dtype=np.float64)
    B, A = state.agent_radius.shape
    if actions.shape != (B, A, 2):
        raise ValueError(f"actions must have shape {(B, A, 2)}, got {actions.shape}")
    if not np.isfinite(actions).all():
        raise ValueError("actions must be finite: got NaN or infinite values")
    obstacle_actions = _obstacle_actions(config, B, state.obstacle_radius.shape[1], obstacle_actions)
    new_pos = np.empty_like(state.agent_pos)
    history = _history(state.agent_history, config.obstacle_delay + 1)
    new_history = np.empty_like(history)
    moving = bool((state.obstacle_kind != kernels.MOTION_STATIC).any())
    obstacle_pos = np.empty_like(state.obstacle_pos) if moving else state.obstacle_pos
    obstacle_vel = np.empty_like(state.obstacle_vel) if moving else state.obstacle_vel
    waypoint = np.empty_like(state.obstacle_waypoint) if moving else state.obstacle_waypoint
    progress = np.empty_like(state.agent_progress)
    pos, radius, dist, valid = _entity_arrays(state)
    mask = np.zeros(A, dtype=bool)
    mask[observed] = True
    nearest = np.empty((B, A, config.observation.n_closest), dtype=np.int64)
    reward, clearance, step_length = np.empty((B, A)), np.empty((B, A)), np.empty((B, A))
    reached, collided, in_play = (np.empty((B, A), dtype=bool) for _ in range(3))
    n = min(config.observation.n_closest, pos.shape[1])
    kernels.over_worlds(kernels.step_worlds, kernels.step_worlds_parallel, B)(
        *_state_inputs(config, state, history),
        actions,
        obstacle_actions,
        mask,
        *_rule_inputs(config),
        new_pos,
        obstacle_pos if moving else np.empty_like(state.obstacle_pos),
        progress,
        new_history,
        obstacle_vel if moving else np.empty_like(state.obstacle_vel),
        waypoint if moving else np.empty_like(state.obstacle_waypoint),
        pos,
        radius,
        dist,
        valid,
        nearest,
        reward,
        reached,
        collided,
        clearance,
        step_length,
        in_play,
        np.empty((B, A), dtype=bool),
        np.empty((B, A), dtype=np.int64),
        np.empty((B, n)),
        np.empty((B, n), dtype=np.int64),
    )
    t = state.t + 1
    next_state = dataclasses.replace(
        state,
        agent_pos=new_pos,
        obstacle_pos=obstacle_pos,
        agent_progress=progress,
        t=t,
        obstacle_vel=obstacle_vel,
        obstacle_waypoint=waypoint,
        agent_history=new_history,
    )
    terminated = next_state.done.all(axis=-1)
    truncated = (t >= config.horizon) & ~terminated
    events = StepEvents(reward, reached, collided, clearance, step_length, in_play, terminated, truncated)
    return next_state, events, Entities(pos, radius, dist, valid, nearest)


class World:
    """B worlds of one domain, stepped together.

    :param domain: a domain name, YAML path, mapping or :class:`DomainConfig`
    """

    def __init__(self, domain: str | DomainConfig = "simple") -> None:
        self.config = domain_config(domain)
        self._state: WorldState | None = None
        self._entities: Entities | None = None
        self._roll: BranchRoll | None = None

    @property
    def state(self) -> WorldState | None:
        """The batch's state (B worlds)."""
        return self._state

    @state.setter
    def state(self, state: WorldState | None) -> None:
        self._state = state
        self._roll = None  # a state set from outside: no kept roll holds for it

    @property
    def n_worlds(self) -> int:
        return 0 if self.state is None else self.state.n_worlds

    def make_state(self, seeds: np.ndarray | list[int], problems: np.ndarray | list[int]) -> WorldState:
        """A fresh state holding problems ``(seeds[i], problems[i])``."""
        arrays = generate_problems(self.config, seeds, problems)
        B, A = arrays["agent_radius"].shape
        if self.config.obstacle_control == "external":  # opponents as agents (module docstring)
            O = arrays["obstacle_kind"].shape[1]
            arrays["obstacle_chases"] = np.where(
                arrays["obstacle_chases"] >= 0, arrays["obstacle_chases"], np.arange(O) % A
            )
            arrays["obstacle_kind"] = np.full_like(arrays["obstacle_kind"], kernels.MOTION_EXTERNAL)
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
        if self._roll is not None:
            self._roll.forget(index)

    def set_state(self, state: WorldState) -> None:
        """Restore a state taken with :meth:`get_state` (or built elsewhere)."""
        self.state = state.copy()
        self._entities = None

    def get_state(self) -> WorldState:
        """A copy of the current state, to restore later with :meth:`set_state`."""
        assert self.state is not None, "call reset() first"
        return self.state.copy()

    def step(
        self, actions: np.ndarray, observed: slice = slice(None), obstacle_actions: np.ndarray | None = None
    ) -> StepEvents:
        """Advance every world by one step with actions of shape (B, A, 2).

        :param observed: the agents whose rewards and next observations will be read
            (:func:`transition`); the others' rewards are NaN
        :param obstacle_actions: (B, O, 2) the external opponents' actions (only with
            ``obstacle_control: external``)
        """
        assert self.state is not None, "call reset() first"
        self._state, events, self._entities = transition(
            self.config, self.state, actions, observed, obstacle_actions
        )  # the kept roll stays: score_branches checks that it still holds
        return events

    def branch_roll(self, horizon: int) -> BranchRoll:
        """The :class:`BranchRoll` that :func:`score_branches` keeps for this batch over
        ``horizon`` steps (a new one when the batch, its history or the horizon changed;
        setting :attr:`state`, :meth:`reset` and :meth:`set_state` drop it, :meth:`put`
        forgets the replaced worlds)."""
        assert self.state is not None, "call reset() first"
        history = max(self.state.agent_history.shape[1], self.config.obstacle_delay + 1)
        if self._roll is None or not self._roll.fits(self.config, self.state.n_worlds, horizon, history):
            self._roll = BranchRoll(self.config, self.state.n_worlds, horizon, history)
        return self._roll

    def entities(self) -> Entities:
        """Obstacle entities of the current state (cached after a step)."""
        assert self.state is not None, "call reset() first"
        if self._entities is None:
            self._entities = entity_distances(self.config, self.state)
        return self._entities

    def score_actions(
        self, actions: np.ndarray, observed: slice = slice(None), obstacle_actions: np.ndarray | None = None
    ) -> np.ndarray:
        """Rewards of K candidate joint actions from the current state, not committed.

        :param actions: (B, K, A, 2): for every world, K joint actions
        :param observed: the agents whose rewards are wanted (NaN for the others)
        :param obstacle_actions: (B, K, O, 2) the external opponents' actions that go with
            them (only with ``obstacle_control: external``)
        :return: (B, K, A) the reward every agent would get
        """
        assert self.state is not None, "call reset() first"
        actions = np.asarray(actions, dtype=np.float64)
        B, A = self.state.agent_radius.shape
        if actions.ndim != 4 or actions.shape[0] != B or actions.shape[2:] != (A, 2):
            raise ValueError(f"actions must have shape ({B}, K, {A}, 2), got {actions.shape}")
        K = actions.shape[1]
        if obstacle_actions is not None:
            obstacle_actions = np.asarray(obstacle_actions, dtype=np.float64).reshape(B * K, -1, 2)
        _, events, _ = transition(
            self.config, self.state.repeat(K), actions.reshape(B * K, A, 2), observed, obstacle_actions
        )
        return events.reward.reshape(B, K, A)
