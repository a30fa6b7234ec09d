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
"""

from __future__ import annotations

import numpy as np

from sb3_robosoccer.domains import DomainConfig
from sb3_robosoccer.world import Entities, WorldState, closest, gather

__all__ = ["observation_bounds", "observation_size", "observe", "target_offset"]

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

    :param agents: only these agents (``slice(0, 1)``: the one a single-agent env
        controls), at the cost of only them
    """
    s, centre, diag = _scale(config)
    N = config.observation.n_closest
    entities = entities._replace(dist=entities.dist[:, agents], valid=entities.valid[:, agents])
    idx, filled = closest(entities, N, ordered=True)
    B, A = entities.dist.shape[:2]
    E = entities.pos.shape[1]
    if E < N:  # fewer entities than slots: pad the index, the slots stay empty
        idx = np.concatenate([idx, np.zeros((B, A, N - E), dtype=idx.dtype)], axis=-1)
        filled = np.concatenate([filled, np.zeros((B, A, N - E), dtype=bool)], axis=-1)
    pos = gather(entities.pos, idx)  # (B, A, N, 2)
    radius = gather(entities.radius, idx)
    dist = gather(entities.dist.reshape(B * A, E), idx.reshape(B * A, N)).reshape(B, A, N)
    agent = state.agent_pos[:, agents]
    target = state.current_target_pos[:, agents]
    agent_radius, agent_speed = state.agent_radius[:, agents], state.agent_speed[:, agents]
    if config.observation.mode == "paper":
        own = np.concatenate([(agent - centre) * s, (target - centre) * s], axis=-1)
        slots = np.stack(
            [(pos[..., 0] - centre[0]) * s, (pos[..., 1] - centre[1]) * s, radius * s, dist * s], axis=-1
        )
        empty = np.array([0.0, 0.0, 0.0, diag])
    else:
        rel = target - agent
        own = np.concatenate(
            [
                (agent - centre) * s,
                rel * s,
                np.hypot(rel[..., 0], rel[..., 1])[..., None] * s,
                agent_radius[..., None] * s,
                agent_speed[..., None] * s,
            ],
            axis=-1,
        )
        d = (pos - agent[:, :, None, :]) * s
        gap = (dist - radius - agent_radius[..., None]) * s
        slots = np.stack([d[..., 0], d[..., 1], radius * s, gap, np.ones_like(gap)], axis=-1)
        empty = np.array([0.0, 0.0, 0.0, diag, 0.0])
    slots = np.where(filled[..., None], slots, empty)
    return np.concatenate([own, slots.reshape(B, A, -1)], axis=-1).astype(np.float32)


def target_offset(config: DomainConfig, obs: np.ndarray) -> np.ndarray:
    """(..., 2) the vector from the agent to its current target, read off observations."""
    obs = np.asarray(obs)
    if config.observation.mode == "paper":
        return obs[..., 2:4] - obs[..., 0:2]
    return obs[..., 2:4]
