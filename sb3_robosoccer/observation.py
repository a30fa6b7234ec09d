"""Observations of every agent of every world, in one batched computation.

Lengths are scaled by ``s = 2 / field.length`` and positions are centred on the field
centre ``c``, so x lies in [-1, 1] and y in [-width/length, width/length] (the SSL
field: [-2/3, 2/3]). The N slots hold the N closest obstacle entities by centre
distance, closest first; see
:func:`sb3_robosoccer.world.entity_distances` for what counts as one.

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

**Partial observability** (``observation.sensing_radius``, ``noise_std``, ``dropout``;
:class:`~sb3_robosoccer.domains.ObservationConfig`), the same in every mode: an entity
farther than the sensing radius, or dropped this step, is not seen, and the slots are
filled with the N closest *seen* entities (by true distance), then padding; each seen
entity's position is reported with Gaussian noise of ``noise_std`` metres per
coordinate, and its distance (``d_o``, ``gap_o``) is measured to the noisy position.
The agent's own features and its current target are exact. The noise and the dropout of
a step are fixed by the episode's seed and problem, the step, the agent and the entity
(counter-based, :func:`sb3_robosoccer.kernels._uniform`): the same episode observes the
same, whatever else runs in the batch.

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

from sb3_robosoccer import kernels
from sb3_robosoccer.domains import DomainConfig
from sb3_robosoccer.world import Entities, WorldState

__all__ = [
    "observation_bounds",
    "observation_size",
    "observe",
    "observe_opponents",
    "opponent_observation_bounds",
    "opponent_observation_size",
    "target_offset",
]

_OWN = {"paper": 4, "relative": 7}
_SLOT = {"paper": 4, "relative": 5}


def _scale(config: DomainConfig) -> tuple[float, np.ndarray, float]:
    f = config.field
    s = 2.0 / f.length
    centre = np.array([f.length / 2, f.width / 2])
    diagonal = float(np.hypot(f.length, f.width)) * s
    return s, centre, diagonal


def observation_size(config: DomainConfig) -> int:
    """Length of one agent's observation vector."""
    mode = config.observation.mode
    return _OWN[mode] + _SLOT[mode] * config.observation.n_closest


def observation_bounds(config: DomainConfig) -> tuple[np.ndarray, np.ndarray]:
    """Tight (low, high) float32 bounds of one agent's observation."""
    s, _, diag = _scale(config)
    f = config.field
    xh, yh = 1.0, f.width * s / 2
    r_max = max(config.obstacle_radius[1], config.agent_radius[1], config.target_radius) * s
    N = config.observation.n_closest
    if config.observation.mode == "paper":
        own_lo, own_hi = [-xh, -yh, -xh, -yh], [xh, yh, xh, yh]
        slot_lo, slot_hi = [-xh, -yh, 0.0, 0.0], [xh, yh, r_max, diag]
    else:
        ra, va = config.agent_radius[1] * s, config.agent_speed[1] * s
        own_lo, own_hi = [-xh, -yh, -2 * xh, -2 * yh, 0.0, 0.0, 0.0], [xh, yh, 2 * xh, 2 * yh, diag, ra, va]
        slot_lo = [-2 * xh, -2 * yh, 0.0, -(r_max + ra), 0.0]
        slot_hi = [2 * xh, 2 * yh, r_max, diag, 1.0]
    low = np.array(own_lo + slot_lo * N, dtype=np.float32)
    high = np.array(own_hi + slot_hi * N, dtype=np.float32)
    return low, high


def observe(
    config: DomainConfig, state: WorldState, entities: Entities, agents: slice = slice(None)
) -> np.ndarray:
    """(B, A, D) float32 observations of every agent from ``entities`` of ``state``.

    Slots go closest first; equal distances keep the entity order (obstacles, agents,
    targets). Computed in float64 and rounded to float32 once, in one compiled pass
    (:func:`sb3_robosoccer.kernels.observe_worlds`).

    :param agents: only these agents (``slice(0, 1)``: the one a single-agent env
        controls), at the cost of only them
    """
    s, centre, diag = _scale(config)
    B, A_all = state.agent_radius.shape
    rows = np.arange(A_all)[agents]
    obs = config.observation
    N = obs.n_closest
    nearest = entities.nearest
    if nearest is None or nearest.shape[-1] != N:
        nearest = np.full((B, A_all, 1), -2, dtype=np.int64)
    out = np.empty((B, rows.size, observation_size(config)), dtype=np.float32)
    c = np.ascontiguousarray
    kernels.observe_worlds(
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
        kernels.OBS_PAPER if config.observation.mode == "paper" else kernels.OBS_RELATIVE,
        int(config.observation.n_closest),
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
        out,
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
