"""ORCA in numpy: the implementation the compiled kernels of :mod:`.orca` replaced.

The test oracle: kept as the reference of the tests (``tests/test_orca.py`` checks that the kernels make
the same decisions) and of ``benchmarks/bench_orca.py`` (which times both). The
algorithm is described in :mod:`sb3_robosoccer.planners.orca`; here the geometry is
array arithmetic over (agents, neighbours) and the linear programs iterate over the
neighbour slots with masks over agents, with no Python loop over agents or worlds.
Not part of the public API.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sb3_robosoccer.planners.orca import EPSILON, HARD_TOLERANCE, STEP_SECONDS
from sb3_robosoccer.sim.world import WorldState, entity_distances, gather

if TYPE_CHECKING:
    from sb3_robosoccer.planners.orca import ORCAPolicy

__all__ = ["linear_program2", "linear_program3", "orca_lines", "reference_actions"]


def _det(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    return ax * by - ay * bx


def orca_lines(
    rel_pos: np.ndarray,
    rel_vel: np.ndarray,
    velocity: np.ndarray,
    combined_radius: np.ndarray,
    inv_tau: np.ndarray,
    responsibility: np.ndarray,
    inv_time_step: float = 1.0,
) -> tuple[np.ndarray, np.ndarray]:
    """ORCA half-planes of an agent against neighbour discs (RVO2's agent lines).

    All arguments broadcast to a common batch shape ``S``; vectors have a trailing axis 2.
    Velocities are in length units per step, so ``inv_time_step`` is 1.

    :param rel_pos: (*S, 2) ``p_o - p_a``, the neighbour's centre seen from the agent
    :param rel_vel: (*S, 2) ``v_a - v_o``
    :param velocity: (*S, 2) the agent's current velocity ``v_a``
    :param combined_radius: (*S) ``r_a + r_o``
    :param inv_tau: (*S) one over the time horizon, per step
    :param responsibility: (*S) the share of ``u`` the agent takes: 0.5 reciprocal, 1 alone
    :param inv_time_step: one over the time step (the cut-off used when already overlapping)
    :return: (point, direction), each (*S, 2): the permitted side is to the left of
        ``direction``, i.e. ``det(direction, point - v) <= 0``
    """
    rx, ry = rel_pos[..., 0], rel_pos[..., 1]
    vx, vy = rel_vel[..., 0], rel_vel[..., 1]
    R = combined_radius
    dist_sq = rx * rx + ry * ry
    r_sq = R * R
    apart = dist_sq > r_sq

    # Not in collision: w from the cut-off centre rel_pos / tau to the relative velocity.
    wx, wy = vx - inv_tau * rx, vy - inv_tau * ry
    w_sq = wx * wx + wy * wy
    dot = wx * rx + wy * ry
    cutoff = apart & (dot < 0.0) & (dot * dot > r_sq * w_sq)
    # In collision: the cut-off circle of one time step.
    cwx, cwy = vx - inv_time_step * rx, vy - inv_time_step * ry
    wx, wy = np.where(apart, wx, cwx), np.where(apart, wy, cwy)
    w_len = np.sqrt(wx * wx + wy * wy)
    # Degenerate w = 0 (relative velocity at the cut-off centre): push straight apart.
    d_len = np.sqrt(dist_sq)
    zero_w = w_len <= 0.0
    fx = np.where(d_len > 0.0, -rx / np.where(d_len > 0.0, d_len, 1.0), 1.0)
    fy = np.where(d_len > 0.0, -ry / np.where(d_len > 0.0, d_len, 1.0), 0.0)
    safe = np.where(zero_w, 1.0, w_len)
    ux_unit, uy_unit = np.where(zero_w, fx, wx / safe), np.where(zero_w, fy, wy / safe)
    circle = cutoff | ~apart
    inv = np.where(apart, inv_tau, inv_time_step)
    c_dx, c_dy = uy_unit, -ux_unit
    c_len = R * inv - w_len
    c_ux, c_uy = c_len * ux_unit, c_len * uy_unit

    # Legs of the cone (only meaningful where apart).
    leg = np.sqrt(np.maximum(dist_sq - r_sq, 0.0))
    inv_d = 1.0 / np.where(apart, dist_sq, 1.0)
    left = _det(rx, ry, vx - inv_tau * rx, vy - inv_tau * ry) > 0.0
    l_dx = np.where(left, rx * leg - ry * R, -(rx * leg + ry * R)) * inv_d
    l_dy = np.where(left, rx * R + ry * leg, -(-rx * R + ry * leg)) * inv_d
    proj = vx * l_dx + vy * l_dy
    l_ux, l_uy = proj * l_dx - vx, proj * l_dy - vy

    dx, dy = np.where(circle, c_dx, l_dx), np.where(circle, c_dy, l_dy)
    ux, uy = np.where(circle, c_ux, l_ux), np.where(circle, c_uy, l_uy)
    point = np.stack([velocity[..., 0] + responsibility * ux, velocity[..., 1] + responsibility * uy], -1)
    return point, np.stack([dx, dy], -1)


@dataclass
class _Lines:
    """Half-planes of R agents in K slots, as x/y component arrays (R, K)."""

    px: np.ndarray
    py: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    active: np.ndarray

    def take(self, rows: np.ndarray, upto: int | None = None) -> _Lines:
        cols = slice(None) if upto is None else slice(0, upto)
        return _Lines(
            self.px[rows, cols], self.py[rows, cols], self.dx[rows, cols], self.dy[rows, cols],
            self.active[rows, cols],
        )  # fmt: skip


def _lp1(
    lines: _Lines,
    i: int,
    radius: np.ndarray,
    optx: np.ndarray,
    opty: np.ndarray,
    direction_opt: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RVO2's linearProgram1 on line ``i`` for every row: the best point on the line
    inside the disc and the half-planes of the active lines before it.

    :return: (ok, x, y): ``ok`` False where the line is infeasible
    """
    pix, piy, dix, diy = lines.px[:, i], lines.py[:, i], lines.dx[:, i], lines.dy[:, i]
    dot = pix * dix + piy * diy
    disc = dot * dot + radius * radius - (pix * pix + piy * piy)
    ok = disc >= 0.0
    s = np.sqrt(np.maximum(disc, 0.0))
    t_left, t_right = -dot - s, -dot + s
    if i > 0:
        pjx, pjy, djx, djy = lines.px[:, :i], lines.py[:, :i], lines.dx[:, :i], lines.dy[:, :i]
        act = lines.active[:, :i]
        denom = _det(dix[:, None], diy[:, None], djx, djy)
        numer = _det(djx, djy, pix[:, None] - pjx, piy[:, None] - pjy)
        parallel = np.abs(denom) <= EPSILON
        ok &= ~(act & parallel & (numer < 0.0)).any(axis=1)
        t = numer / np.where(parallel, 1.0, denom)
        bounding = act & ~parallel
        t_right = np.minimum(t_right, np.where(bounding & (denom >= 0.0), t, np.inf).min(axis=1))
        t_left = np.maximum(t_left, np.where(bounding & (denom < 0.0), t, -np.inf).max(axis=1))
    ok &= t_left <= t_right
    if direction_opt:
        t = np.where(optx * dix + opty * diy > 0.0, t_right, t_left)
    else:
        t = np.minimum(np.maximum(dix * (optx - pix) + diy * (opty - piy), t_left), t_right)
    return ok, pix + t * dix, piy + t * diy


def _lp2(
    lines: _Lines, radius: np.ndarray, optx: np.ndarray, opty: np.ndarray, direction_opt: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RVO2's linearProgram2 for every row; returns (x, y, fail), ``fail`` the slot of the
    line it failed on (the result is then the one before that line), ``K`` on success."""
    R, K = lines.active.shape
    if direction_opt:
        x, y = optx * radius, opty * radius
    else:
        n_sq = optx * optx + opty * opty
        outside = n_sq > radius * radius
        scale = np.where(outside, radius / np.sqrt(np.where(outside, n_sq, 1.0)), 1.0)
        x, y = optx * scale, opty * scale
    fail = np.full(R, K, dtype=np.int64)
    alive = np.ones(R, dtype=bool)
    used = np.flatnonzero(lines.active.any(axis=0))
    for i in range(used[-1] + 1 if used.size else 0):
        gap = _det(lines.dx[:, i], lines.dy[:, i], lines.px[:, i] - x, lines.py[:, i] - y)
        violated = alive & lines.active[:, i] & (gap > 0.0)
        if not violated.any():
            continue
        rows = np.flatnonzero(violated)
        ok, nx, ny = _lp1(lines.take(rows, i + 1), i, radius[rows], optx[rows], opty[rows], direction_opt)
        good, bad = rows[ok], rows[~ok]
        x[good], y[good] = nx[ok], ny[ok]
        alive[bad] = False
        fail[bad] = i
    return x, y, fail


def _lp3(
    lines: _Lines, hard: np.ndarray, begin: np.ndarray, radius: np.ndarray, x: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """RVO2's linearProgram3: from the failed slot ``begin`` on, minimize the largest
    violation of the soft lines, keeping the ``hard`` ones (which come first in each row)."""
    R, K = lines.active.shape
    x, y = x.copy(), y.copy()
    distance = np.zeros(R)
    slots = np.arange(K)
    used = np.flatnonzero(lines.active.any(axis=0))
    for i in range(used[-1] + 1 if used.size else 0):
        gap = _det(lines.dx[:, i], lines.dy[:, i], lines.px[:, i] - x, lines.py[:, i] - y)
        need = (begin <= i) & lines.active[:, i] & (gap > distance)
        if not need.any():
            continue
        rows = np.flatnonzero(need)
        sub = lines.take(rows)
        h = hard[rows]
        pix, piy = sub.px[:, i : i + 1], sub.py[:, i : i + 1]
        dix, diy = sub.dx[:, i : i + 1], sub.dy[:, i : i + 1]
        det_ij = _det(dix, diy, sub.dx, sub.dy)
        parallel = np.abs(det_ij) <= EPSILON
        same = parallel & (dix * sub.dx + diy * sub.dy > 0.0)
        along = _det(sub.dx, sub.dy, pix - sub.px, piy - sub.py) / np.where(parallel, 1.0, det_ij)
        qx = np.where(parallel, 0.5 * (pix + sub.px), pix + along * dix)
        qy = np.where(parallel, 0.5 * (piy + sub.py), piy + along * diy)
        ex, ey = sub.dx - dix, sub.dy - diy
        e_len = np.sqrt(ex * ex + ey * ey)
        e_len = np.where(e_len > 0.0, e_len, 1.0)
        soft_in = sub.active & ~h & (slots < i) & ~same
        proj = _Lines(
            np.where(h, sub.px, qx),
            np.where(h, sub.py, qy),
            np.where(h, sub.dx, ex / e_len),
            np.where(h, sub.dy, ey / e_len),
            (sub.active & h) | soft_in,
        )
        nx, ny, fail = _lp2(proj, radius[rows], -diy[:, 0], dix[:, 0], True)
        ok = fail == K  # otherwise floating-point trouble: keep the result (as RVO2)
        x[rows[ok]], y[rows[ok]] = nx[ok], ny[ok]
        distance[rows] = _det(dix[:, 0], diy[:, 0], pix[:, 0] - x[rows], piy[:, 0] - y[rows])
    return x, y


def linear_program2(
    point: np.ndarray,
    direction: np.ndarray,
    active: np.ndarray,
    radius: np.ndarray,
    preferred: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity closest to ``preferred`` in the disc ``|v| <= radius`` and every active
    half-plane ``det(direction, point - v) <= 0`` (RVO2's linearProgram2), for R rows at once.

    :param point: (R, K, 2) a point of each line
    :param direction: (R, K, 2) unit directions (the permitted side is on their left)
    :param active: (R, K) lines in use
    :param radius: (R,) maximum speeds
    :param preferred: (R, 2) preferred velocities
    :return: (velocity (R, 2), fail (R,)): ``fail`` is the first infeasible slot (the
        velocity then satisfies the lines before it), ``K`` where the program is feasible
    """
    lines = _lines(point, direction, active)
    x, y, fail = _lp2(lines, np.asarray(radius, float), preferred[:, 0].copy(), preferred[:, 1].copy(), False)
    return np.stack([x, y], -1), fail


def linear_program3(
    point: np.ndarray,
    direction: np.ndarray,
    active: np.ndarray,
    hard: np.ndarray,
    radius: np.ndarray,
    preferred: np.ndarray,
) -> np.ndarray:
    """:func:`linear_program2`, then where it is infeasible RVO2's linearProgram3: the
    velocity in the disc that minimizes the largest violation of the soft lines while
    keeping the ``hard`` ones.

    Where the hard lines cannot all be kept (RVO2 then keeps the partial result of
    linearProgram2, which can run into a disc), linearProgram3 is run again with every
    line soft: the largest violation of all lines is minimized.

    :param hard: (R, K) lines never relaxed; in each row they must come before the soft ones
    :return: (R, 2) velocities
    """
    lines = _lines(point, direction, active)
    radius = np.asarray(radius, float)
    hard = np.asarray(hard, bool)
    x0, y0, fail = _lp2(lines, radius, preferred[:, 0].copy(), preferred[:, 1].copy(), False)
    if not (fail < lines.active.shape[1]).any():
        return np.stack([x0, y0], -1)
    x, y = _lp3(lines, hard, fail, radius, x0, y0)
    gap = _det(lines.dx, lines.dy, lines.px - x[:, None], lines.py - y[:, None])
    broken = np.flatnonzero((lines.active & hard & (gap > HARD_TOLERANCE)).any(axis=1))
    if broken.size:
        sub = lines.take(broken)
        x[broken], y[broken] = _lp3(
            sub, np.zeros_like(sub.active), fail[broken], radius[broken], x0[broken], y0[broken]
        )
    return np.stack([x, y], -1)


def _lines(point: np.ndarray, direction: np.ndarray, active: np.ndarray) -> _Lines:
    point, direction = np.asarray(point, float), np.asarray(direction, float)
    px, py, dx, dy = point[..., 0], point[..., 1], direction[..., 0], direction[..., 1]
    return _Lines(px, py, dx, dy, np.asarray(active, bool))


def reference_actions(
    policy: ORCAPolicy, state: WorldState, agent_vel: np.ndarray, obstacle_vel: np.ndarray
) -> np.ndarray:
    """(B, A, 2) actions of ``policy`` (its parameters only: the memory is not used) for
    ``state`` with the estimated velocities (:meth:`ORCAPolicy.velocities`)."""
    B, A = state.agent_radius.shape
    O, M = state.obstacle_radius.shape[1], state.target_pos.shape[1]
    actions = np.zeros((B, A, 2))
    in_play = ~state.done
    if not in_play.any():
        return actions
    pref = policy.preferred_velocity(state)

    ent = entity_distances(policy.config, state)
    E = O + A + M
    ent_vel = np.concatenate([obstacle_vel, agent_vel, np.zeros((B, M, 2))], axis=1)
    moving = np.concatenate([state.obstacle_kind != 0, np.ones((B, A), bool), np.zeros((B, M), bool)], axis=1)
    reciprocal = np.zeros((B, E), bool)
    reciprocal[:, O : O + A] = True
    valid = ent.valid & in_play[..., None]
    if not policy.avoid_targets:
        valid[..., O + A :] = False
    gap = ent.dist - ent.radius[:, None, :] - state.agent_radius[..., None]
    valid &= gap < policy.neighbor_dist
    chasing = (state.obstacle_chases >= 0)[:, None, :]
    if policy.chasers == "ignore":
        valid[..., :O] &= ~chasing
    elif policy.chasers == "until_caught":
        valid[..., :O] &= ~(chasing & (gap[..., :O] < 0.0))

    # Rows: the agents in play; slots: the K closest neighbours, static ones first.
    rows = np.flatnonzero(in_play.ravel())
    world = rows // A
    K = min(policy.max_neighbors, E)
    gap_r = np.where(valid, gap, np.inf).reshape(B * A, E)[rows]
    if K < E:
        near = np.argsort(gap_r, axis=1, kind="stable")[:, :K]
        gap_r = np.take_along_axis(gap_r, near, axis=1)
    else:
        near = np.broadcast_to(np.arange(E), gap_r.shape)
    mov_r = np.take_along_axis(moving[world], near, axis=1)
    key = np.where(np.isfinite(gap_r), gap_r + np.where(mov_r, 1e9, 0.0), np.inf)
    order = np.argsort(key, axis=1, kind="stable")
    slot = np.take_along_axis(near, order, axis=1)
    active = np.isfinite(np.take_along_axis(gap_r, order, axis=1))
    hard = active & ~np.take_along_axis(mov_r, order, axis=1)

    pos_a = state.agent_pos.reshape(B * A, 2)[rows]
    vel_a = agent_vel.reshape(B * A, 2)[rows]
    r_a = state.agent_radius.reshape(B * A)[rows]
    speed = state.agent_speed.reshape(B * A)[rows]
    pos_o = gather(ent.pos[world], slot)  # (R, K, 2)
    vel_o = gather(ent_vel[world], slot)
    r_o = gather(ent.radius[world], slot)
    mov = gather(moving[world], slot)
    rho = np.where(gather(reciprocal[world], slot), 0.5, 1.0)
    inv_tau = STEP_SECONDS / np.where(mov, policy.time_horizon, policy.obstacle_time_horizon)
    point, direction = orca_lines(
        pos_o - pos_a[:, None, :],
        vel_a[:, None, :] - vel_o,
        np.broadcast_to(vel_a[:, None, :], pos_o.shape),
        r_a[:, None] + r_o + policy.radius_margin,
        inv_tau,
        rho,
    )
    v = linear_program3(point, direction, active, hard, speed, pref.reshape(B * A, 2)[rows])
    actions.reshape(B * A, 2)[rows] = v / np.where(speed > 0.0, speed, 1.0)[:, None]
    return actions
