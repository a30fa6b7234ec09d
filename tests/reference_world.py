"""A plain numpy reference of one world step and of the observations, for the kernel tests.

The same rules as :mod:`sb3_robosoccer.sim.kernels`, written as whole-array numpy
operations (the project's world step before it was compiled), with the selection of the
N closest entities as a full stable sort (ties by entity index) and the paper reward
summed closest first, term by term. Slow and obvious on purpose.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.world import WorldState, gather


def _per_agent(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.take_along_axis(values, idx, axis=-1)


def entities(config: DomainConfig, state: WorldState):
    B, A = state.agent_radius.shape
    O, M = state.obstacle_radius.shape[1], state.target_pos.shape[1]
    pos = np.concatenate([state.obstacle_pos, state.agent_pos, state.target_pos], axis=1)
    radius = np.concatenate(
        [state.obstacle_radius, state.agent_radius, np.full((B, M), config.target_radius)], axis=1
    )
    dx = state.agent_pos[:, :, None, 0] - pos[:, None, :, 0]
    dy = state.agent_pos[:, :, None, 1] - pos[:, None, :, 1]
    dist = np.sqrt(dx * dx + dy * dy)
    valid = np.ones((B, A, O + A + M), dtype=bool)
    valid[:, :, O : O + A] = ~state.done[:, None, :] & ~np.eye(A, dtype=bool)
    valid[:, :, O + A :] = np.arange(M) != state.current_target[..., None]
    return pos, radius, dist, valid


def closest(dist: np.ndarray, valid: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(B, A, n) indices of the n closest valid entities, ties by index, and filled flags."""
    masked = np.where(valid, dist, np.inf)
    order = np.argsort(masked, axis=-1, kind="stable")[..., :n]
    return order, np.isfinite(_per_agent(masked, order))


def transition(config: DomainConfig, state: WorldState, actions: np.ndarray):
    """(next state, rewards, reached, collided, clearance, step_length, dist, valid)."""
    f, rc = config.field, config.reward
    in_play = ~state.done
    norm = np.sqrt(actions[..., 0] ** 2 + actions[..., 1] ** 2)
    scale = np.where(in_play, state.agent_speed / np.maximum(1.0, norm), 0.0)
    new_pos = state.agent_pos + actions * scale[..., None]
    np.clip(new_pos[..., 0], 0.0, f.length, out=new_pos[..., 0])
    np.clip(new_pos[..., 1], 0.0, f.width, out=new_pos[..., 1])
    moved = new_pos - state.agent_pos
    step_length = np.sqrt(moved[..., 0] ** 2 + moved[..., 1] ** 2)

    obstacle_pos = state.obstacle_pos.copy()
    chased = np.maximum(state.obstacle_chases, 0)
    goal = gather(state.agent_pos, chased)
    speed = gather(state.agent_speed, chased)
    active = (state.obstacle_chases >= 0) & gather(in_play, chased)
    delta = goal - obstacle_pos
    d = np.sqrt(delta[..., 0] ** 2 + delta[..., 1] ** 2)
    move = active & (d > 0)
    frac = np.minimum(speed, d) / np.where(move, d, 1.0)
    obstacle_pos[move] += delta[move] * frac[move][:, None]

    moved_state = dataclasses.replace(state, agent_pos=new_pos, obstacle_pos=obstacle_pos)
    pos, radius, dist, valid = entities(config, moved_state)
    B, A = state.agent_radius.shape
    O = state.obstacle_radius.shape[1]
    body = slice(0, O + A)
    gap = dist[..., body] - (radius[:, None, body] + state.agent_radius[..., None])
    clearance = np.where(valid[..., body], gap, np.inf).min(axis=-1)
    collided = in_play & (clearance < 0)

    target_pos = state.current_target_pos
    to_target = new_pos - target_pos
    reach = config.target_radius + state.agent_radius
    reached = in_play & (to_target[..., 0] ** 2 + to_target[..., 1] ** 2 <= reach**2)
    d_target = np.sqrt(to_target[..., 0] ** 2 + to_target[..., 1] ** 2)
    if rc.mode == "paper":
        idx, filled = closest(dist, valid, config.observation.n_closest)
        g = _per_agent(dist, idx) - (gather(radius, idx) + state.agent_radius[..., None])
        g = np.where(g >= 0, rc.beta1 * g, rc.beta2 * g)
        total = np.zeros((B, A))
        for k in range(idx.shape[-1]):  # closest first, one term at a time
            total = np.where(filled[..., k], total + g[..., k], total)
        reward = -rc.alpha * d_target + total
    else:
        before = state.agent_pos - target_pos
        d_before = np.sqrt(before[..., 0] ** 2 + before[..., 1] ** 2)
        d_after = d_target
        if rc.progress == "route":  # reaching swaps the distance for the next leg from here
            M = state.agent_targets.shape[-1]
            has_next = state.agent_progress + 1 < M
            step = np.minimum(state.agent_progress + 1, M - 1)
            rows = np.arange(B)[:, None]
            nxt = state.target_pos[rows, state.agent_targets[rows, np.arange(A), step]]
            leg, off = nxt - target_pos, new_pos - nxt
            rest = np.sqrt(off[..., 0] ** 2 + off[..., 1] ** 2) - np.sqrt(leg[..., 0] ** 2 + leg[..., 1] ** 2)
            d_after = np.where(reached, np.where(has_next, rest, 0.0), d_target)
        progress = (d_before - d_after) / state.agent_speed
        reward = rc.target_bonus * reached - rc.collision_penalty * collided + rc.progress_weight * progress
    reward = np.where(in_play, reward, 0.0)
    next_state = dataclasses.replace(
        moved_state, agent_progress=state.agent_progress + reached, t=state.t + 1
    )
    _, _, dist_next, valid_next = entities(config, next_state)
    return next_state, reward, reached, collided, clearance, step_length, dist_next, valid_next


def observe(config: DomainConfig, state: WorldState) -> np.ndarray:
    """(B, A, D) float32 observations (``sb3_robosoccer.sim.observation``)."""
    f = config.field
    s = 2.0 / f.length
    centre = np.array([f.length / 2, f.width / 2])
    diag = float(np.hypot(f.length, f.width)) * s
    N = config.observation.n_closest
    pos, radius, dist, valid = entities(config, state)
    B, A, E = dist.shape
    if E < N:  # pad with invalid entities
        pad = N - E
        pos = np.concatenate([pos, np.zeros((B, pad, 2))], axis=1)
        radius = np.concatenate([radius, np.zeros((B, pad))], axis=1)
        dist = np.concatenate([dist, np.zeros((B, A, pad))], axis=2)
        valid = np.concatenate([valid, np.zeros((B, A, pad), dtype=bool)], axis=2)
    idx, filled = closest(dist, valid, N)
    p, r, d = gather(pos, idx), gather(radius, idx), _per_agent(dist, idx)
    agent, target = state.agent_pos, state.current_target_pos
    if config.observation.mode == "paper":
        own = np.concatenate([(agent - centre) * s, (target - centre) * s], axis=-1)
        slots = np.stack([(p[..., 0] - centre[0]) * s, (p[..., 1] - centre[1]) * s, r * s, d * s], axis=-1)
        empty = np.array([0.0, 0.0, 0.0, diag])
    else:
        rel = target - agent
        own = np.concatenate(
            [
                (agent - centre) * s,
                rel * s,
                np.hypot(rel[..., 0], rel[..., 1])[..., None] * s,
                state.agent_radius[..., None] * s,
                state.agent_speed[..., None] * s,
            ],
            axis=-1,
        )
        rel_o = (p - agent[:, :, None, :]) * s
        gap = (d - r - state.agent_radius[..., None]) * s
        slots = np.stack([rel_o[..., 0], rel_o[..., 1], r * s, gap, np.ones_like(gap)], axis=-1)
        empty = np.array([0.0, 0.0, 0.0, diag, 0.0])
    slots = np.where(filled[..., None], slots, empty)
    return np.concatenate([own, slots.reshape(B, A, -1)], axis=-1).astype(np.float32)
