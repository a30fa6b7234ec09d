"""Observations of every agent of every world, in one batched computation.

Lengths are scaled by ``s = 2 / field.length`` and positions are centred on the field
centre ``c``, so x lies in [-1, 1] and y in [-width/length, width/length] (the SSL
field: [-2/3, 2/3]). The N slots hold the N closest obstacle entities by centre
distance, closest first; see
:func:`sb3_robosoccer.sim.world.entity_distances` for what counts as one.

``mode: paper`` (4 + 4N numbers, 44 for N = 10), the paper's features::

    [x_a, y_a, x_t, y_t] + N x [x_o, y_o, r_o, d_o]

with ``(x, y) = (p - c) s``, ``r_o`` the entity's radius and ``d_o = |p_a - p_o|``,
both times ``s``. An empty slot (fewer than N entities) is ``[0, 0, 0, D]``: the field
centre, radius 0 (every real entity has a positive radius, so ``r_o == 0`` marks it) and
``D`` the field diagonal times ``s``, farther than any real entity can be.

``mode: relative`` (7 + 5N numbers), egocentric::

    [x_a, y_a, dx_t, dy_t, d_t, r_a, v_a] + N x [dx_o, dy_o, r_o, gap_o, filled_o]

with ``(dx, dy) = (p - p_a) s``, ``gap_o = (d_o - r_o - r_a) s`` (negative in collision)
and ``filled_o`` 1 for a real entity; an empty slot is ``[0, 0, 0, D, 0]``.

``mode: entities`` (13 + 13 S numbers, S = ``observation.max_entities`` or every entity
of the domain: ``n_obstacles + n_agents - 1 + n_targets``), for set and graph policies::

    [x_a, y_a, v_a, r_a, vx_a, vy_a, dx_t, dy_t, d_t, dx_n, dy_n, d_n, has_next]
    + S x [dx, dy, d, gap, r, vx, vy, opponent, teammate, current, next, other, mask]

own: the centred position, step length and radius (times ``s``), the agent's velocity
(its last displacement), its current target and its next one relative to it with their
distances (``has_next`` 0 and zeros for the last target). Slots: every entity, the
current target included: opponents (with their velocity, ``obstacle_vel``), teammates in
play (velocity from ``agent_history``), targets (velocity 0); relative position,
centre distance ``d``, gap ``d - r - r_a`` (negative in collision), radius, velocity,
a one-hot kind and ``mask`` 1. Velocities are field-scaled metres per second (``10 s``
per step). Slots go closest first (the S closest when there are more entities); an
empty slot is zeros with ``d = gap = D`` and ``mask`` 0.

**Partial observability** (``observation.sensing_radius``, ``noise_std``, ``dropout``;
:class:`~sb3_robosoccer.sim.domains.ObservationConfig`), the same in every mode: an entity
farther than the sensing radius, or dropped this step, is not seen, and the slots are
filled with the N closest *seen* entities (by true distance), then padding; each seen
entity's position is reported with Gaussian noise of ``noise_std`` metres per
coordinate, and its distance (``d_o``, ``gap_o``) is measured to the noisy position.
The agent's own features and its current target are exact. The noise and the dropout of
a step are fixed by the episode's seed and problem, the step, the agent and the entity
(counter-based, :func:`sb3_robosoccer.sim.kernels._uniform`): the same episode observes the
same, whatever else runs in the batch. What a policy can do with such observations over
time (filter the noise, coast through dropout): :mod:`sb3_robosoccer.sim.tracking`.

**Opponents' observations** (``obstacle_control: external``, opponents as agents:
:func:`observe_opponents`), egocentric like ``relative``, 13 + 4A numbers::

    [x_o, y_o, r_o, s_o]
    + [dx_c, dy_c, vx_c, vy_c, r_c, gap_c, in_play_c, dx_ct, dy_ct]
    + A x [dx_j, dy_j, r_j, in_play_j]

with the opponent's centre, radius and step length, then its agent ``c`` (offset, last
displacement, radius, ``gap = |p_c - p_o| - r_c - r_o``, whether it is in play, the
offset of its current target), then every agent in index order; all lengths times
``s``, offsets from the opponent. Opponents see the whole field, without noise.
"""

from __future__ import annotations

import numpy as np

from sb3_robosoccer.sim import kernels
from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.world import Entities, WorldState

__all__ = [
    "observation_bounds",
    "observation_size",
    "observe",
    "observe_opponents",
    "opponent_observation_bounds",
    "opponent_observation_size",
    "target_offset",
]

_OWN = {"paper": 4, "relative": 7, "entities": kernels.ENTITY_OWN}
_SLOT = {"paper": 4, "relative": 5, "entities": kernels.ENTITY_SLOT}
#: ``entities`` mode: velocities are reported in field-scaled metres per second.
STEPS_PER_SECOND = 10.0


def _scale(config: DomainConfig) -> tuple[float, np.ndarray, float]:
    f = config.field
    s = 2.0 / f.length
    centre = np.array([f.length / 2, f.width / 2])
    diagonal = float(np.hypot(f.length, f.width)) * s
    return s, centre, diagonal


def observation_size(config: DomainConfig) -> int:
    """Length of one agent's observation vector."""
    return _OWN[config.observation.mode] + _SLOT[config.observation.mode] * _slots(config)


def _slots(config: DomainConfig) -> int:
    return config.entity_slots if config.observation.mode == "entities" else config.observation.n_closest


def observation_bounds(config: DomainConfig) -> tuple[np.ndarray, np.ndarray]:
    """Tight (low, high) float32 bounds of one agent's observation."""
    s, _, diag = _scale(config)
    f = config.field
    xh, yh = 1.0, f.width * s / 2
    r_max = max(config.obstacle_radius[1], config.agent_radius[1], config.target_radius) * s
    N = _slots(config)
    mode = config.observation.mode
    if mode == "paper":
        own_lo, own_hi = [-xh, -yh, -xh, -yh], [xh, yh, xh, yh]
        slot_lo, slot_hi = [-xh, -yh, 0.0, 0.0], [xh, yh, r_max, diag]
    elif mode == "entities":
        ra, va = config.agent_radius[1] * s, config.agent_speed[1] * s
        vb = va * max(1.0, config.obstacle_speed[1]) * STEPS_PER_SECOND
        rel_lo, rel_hi = [-2 * xh, -2 * yh, 0.0], [2 * xh, 2 * yh, diag]
        own_lo = [-xh, -yh, 0.0, 0.0, -vb, -vb, *rel_lo, *rel_lo, 0.0]
        own_hi = [xh, yh, va, ra, vb, vb, *rel_hi, *rel_hi, 1.0]
        slot_lo = [-2 * xh, -2 * yh, 0.0, -(r_max + ra), 0.0, -vb, -vb] + [0.0] * 6
        slot_hi = [2 * xh, 2 * yh, diag, diag, r_max, vb, vb] + [1.0] * 6
    else:
        ra, va = config.agent_radius[1] * s, config.agent_speed[1] * s
        own_lo, own_hi = [-xh, -yh, -2 * xh, -2 * yh, 0.0, 0.0, 0.0], [xh, yh, 2 * xh, 2 * yh, diag, ra, va]
        slot_lo = [-2 * xh, -2 * yh, 0.0, -(r_max + ra), 0.0]
        slot_hi = [2 * xh, 2 * yh, r_max, diag, 1.0]
    low = np.array(own_lo + slot_lo * N, dtype=np.float32)
    high = np.array(own_hi + slot_hi * N, dtype=np.float32)
    return low, high


_MODES = {"paper": kernels.OBS_PAPER, "relative": kernels.OBS_RELATIVE, "entities": kernels.OBS_ENTITIES}


def _entity_motion(state: WorldState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``entities`` mode's inputs: (B, E, 2) every entity's last displacement (opponents:
    ``obstacle_vel``; agents: from ``agent_history``; targets: 0), and (B, A) each
    agent's current target index (its last once done) and next one (-1: none)."""
    B, A = state.agent_radius.shape
    M = state.target_pos.shape[1]
    agent_vel = state.agent_pos - state.agent_history[:, 0]
    ent_vel = np.concatenate([state.obstacle_vel, agent_vel, np.zeros((B, M, 2))], axis=1)
    p = state.agent_progress
    nxt = np.minimum(p + 1, M - 1)[..., None]
    following = np.take_along_axis(state.agent_targets, nxt, axis=-1)[..., 0]
    following = np.where(p + 1 < M, following, -1)
    return ent_vel, state.current_target, following


def observe(
    config: DomainConfig, state: WorldState, entities: Entities, agents: slice = slice(None)
) -> np.ndarray:
    """(B, A, D) float32 observations of every agent from ``entities`` of ``state``.

    Slots go closest first; equal distances keep the entity order (obstacles, agents,
    targets). Computed in float64 and rounded to float32 once, in one compiled pass
    (:func:`sb3_robosoccer.sim.kernels.observe_worlds`).

    :param agents: only these agents (``slice(0, 1)``: the one a single-agent env
        controls), at the cost of only them
    """
    s, centre, diag = _scale(config)
    B, A_all = state.agent_radius.shape
    rows = np.arange(A_all)[agents]
    obs = config.observation
    N = _slots(config)
    nearest = entities.nearest
    if nearest is None or nearest.shape[-1] != N:
        nearest = np.full((B, A_all, 1), -2, dtype=np.int64)
    out = np.empty((B, rows.size, observation_size(config)), dtype=np.float32)
    c = np.ascontiguousarray
    if obs.mode == "entities":
        ent_vel, current, following = _entity_motion(state)
    else:  # not read
        ent_vel, current, following = (
            np.zeros((1, 1, 2)),
            np.zeros((1, 1), np.int64),
            np.zeros((1, 1), np.int64),
        )
    kernels.over_worlds(kernels.observe_worlds, kernels.observe_worlds_parallel, B)(
        c(entities.pos),
        c(entities.radius),
        c(entities.dist),
        c(entities.valid),
        c(nearest),
        rows,
        c(state.agent_pos),
        c(state.agent_radius),
        c(state.agent_speed),
        c(state.current_target_pos),
        _MODES[obs.mode],
        int(N),
        float(s),
        float(centre[0]),
        float(centre[1]),
        float(diag),
        -1.0 if obs.sensing_radius is None else float(obs.sensing_radius),
        float(obs.noise_std),
        float(obs.dropout),
        c(state.seed),
        c(state.problem),
        c(state.t),
        c(ent_vel),
        int(state.obstacle_radius.shape[1]),
        c(current),
        c(following),
        float(s * STEPS_PER_SECOND),
        out,
        np.empty((B, N), dtype=np.int64),
        np.empty((B, N)),
    )
    return out


def target_offset(config: DomainConfig, obs: np.ndarray) -> np.ndarray:
    """(..., 2) the vector from the agent to its current target, read off observations."""
    obs = np.asarray(obs)
    if config.observation.mode == "paper":
        return obs[..., 2:4] - obs[..., 0:2]
    return obs[..., 2:4]


def opponent_observation_size(config: DomainConfig) -> int:
    """Length of one opponent's observation vector (module docstring)."""
    return 13 + 4 * config.n_agents


def opponent_observation_bounds(config: DomainConfig) -> tuple[np.ndarray, np.ndarray]:
    """Tight (low, high) float32 bounds of one opponent's observation."""
    s, _, diag = _scale(config)
    f = config.field
    xh, yh = 1.0, f.width * s / 2
    ro, ra, va = config.obstacle_radius[1] * s, config.agent_radius[1] * s, config.agent_speed[1] * s
    so = config.obstacle_speed[1] * va
    own_lo, own_hi = [-xh, -yh, 0.0, 0.0], [xh, yh, ro, so]
    c_lo = [-2 * xh, -2 * yh, -va, -va, 0.0, -(ro + ra), 0.0, -2 * xh, -2 * yh]
    c_hi = [2 * xh, 2 * yh, va, va, ra, diag, 1.0, 2 * xh, 2 * yh]
    j_lo, j_hi = [-2 * xh, -2 * yh, 0.0, 0.0], [2 * xh, 2 * yh, ra, 1.0]
    A = config.n_agents
    low = np.array(own_lo + c_lo + j_lo * A, dtype=np.float32)
    high = np.array(own_hi + c_hi + j_hi * A, dtype=np.float32)
    return low, high


def observe_opponents(config: DomainConfig, state: WorldState) -> np.ndarray:
    """(B, O, 13 + 4A) float32 observations of every opponent (module docstring)."""
    s, centre, _ = _scale(config)
    B, O = state.obstacle_radius.shape
    A = state.agent_radius.shape[1]
    rows = np.arange(B)[:, None]
    c = np.maximum(state.obstacle_chases, 0)
    p_o = state.obstacle_pos
    in_play = ~state.done
    offset = state.agent_pos[:, None] - p_o[:, :, None]  # (B, O, A, 2)
    p_c = state.agent_pos[rows, c]
    vel = (state.agent_pos - state.agent_history[:, 0])[rows, c]
    r_c = state.agent_radius[rows, c]
    gap = np.linalg.norm(p_c - p_o, axis=-1) - r_c - state.obstacle_radius
    target = state.current_target_pos[rows, c] - p_o
    out = np.empty((B, O, opponent_observation_size(config)))
    out[..., 0:2] = (p_o - centre) * s
    out[..., 2] = state.obstacle_radius * s
    out[..., 3] = state.obstacle_step * s
    out[..., 4:6] = (p_c - p_o) * s
    out[..., 6:8] = vel * s
    out[..., 8] = r_c * s
    out[..., 9] = gap * s
    out[..., 10] = in_play[rows, c]
    out[..., 11:13] = target * s
    agents = np.empty((B, O, A, 4))
    agents[..., 0:2] = offset * s
    agents[..., 2] = state.agent_radius[:, None] * s
    agents[..., 3] = in_play[:, None]
    out[..., 13:] = agents.reshape(B, O, 4 * A)
    return out.astype(np.float32)
