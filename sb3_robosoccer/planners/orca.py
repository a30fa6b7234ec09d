"""ORCA (optimal reciprocal collision avoidance) as a team policy, compiled with numba.

The algorithm is the one of van den Berg, Guy, Lin and Manocha, "Reciprocal n-body
collision avoidance" (ISRR 2009 / STAR 2011), following the logic of RVO2's
``Agent::computeNewVelocity`` (the reference implementation, Apache 2.0; no code of it
is copied). Every agent of every world is planned in one compiled pass
(``_orca_worlds``): for each agent its neighbours, half-planes and linear programs, in
float64 and in the order written (no fast-math), as in :mod:`sb3_robosoccer.sim.kernels`
(compiled on the first call after an install, then cached on disk). A numpy
implementation (array arithmetic over (agents, neighbours), the linear programs masked
over agents) in ``tests/orca_numpy.py`` is the tests' reference: the two make the same
decisions, bit for bit on the tested scenes.

Per agent and step:

1. **Preferred velocity**: straight at the current target at full speed, shortened to
   land on its centre when it is closer than one step, then turned by
   ``symmetry_break`` radians (counter-clockwise). In an exactly symmetric situation (a
   disc dead ahead, two agents head-on at rest) ORCA's optimum is to slow down in a
   straight line and stop at the disc; RVO2's examples break such equilibria with a tiny
   random perturbation of the preferred velocity, this one is fixed (deterministic).
2. **Neighbours**: the agent's obstacle entities (:func:`~sb3_robosoccer.sim.world.entity_distances`:
   every opponent, the teammates still in play, the targets other than its current one),
   each a disc, kept when its gap ``|p_a - p_o| - r_a - r_o`` is below ``neighbor_dist``;
   the ``max_neighbors`` closest by gap, ties broken by entity index.
   ``avoid_targets=False`` drops the targets, ``chasers`` can drop chasing opponents (see
   :class:`ORCAPolicy`).
3. **One ORCA half-plane per neighbour**: the velocity obstacle of the disc of combined
   radius ``r_a + r_o + radius_margin`` truncated at the time horizon ``tau``; ``u`` is the
   smallest change of the relative velocity that leaves it (projection on the cut-off
   circle or on a leg), and the half-plane's boundary passes through ``v_a + rho * u``
   perpendicular to ``u``. The responsibility ``rho`` is 1/2 for teammates (they run the
   same rule: reciprocal) and 1 for opponents and targets, which do not cooperate: static
   opponents and targets (``tau = obstacle_time_horizon``, zero velocity) and chasing
   opponents (``tau = time_horizon``, estimated velocity). When the discs already
   overlap, the cut-off circle is that of one time step (as RVO2), so the half-plane
   asks them to separate within the step.
4. **Linear program**: the velocity closest to the preferred one inside the disc of the
   agent's maximum speed and all half-planes, by RVO2's incremental 2-D program
   (``linearProgram2``, with ``linearProgram1`` on each violated line). When it is
   infeasible, ``linearProgram3`` minimizes the largest violation of the half-planes of
   the moving neighbours (teammates, chasers) while keeping those of the static discs,
   as RVO2 keeps its static obstacle lines hard; half-planes are ordered static first,
   then moving, each by gap. One departure from RVO2: where the static half-planes
   themselves cannot all be kept (an agent wedged between two discs), RVO2 keeps the
   partial result of linearProgram2, which runs into the disc it failed on; here
   linearProgram3 is run again with every half-plane soft.
5. The new velocity ``v`` (metres per step) becomes the action ``v / v_a`` (length at
   most 1, so the world's radial clip does not change it). Done agents get zero actions.

The linear programs agree with RVO2 (pyrvo 0.4.3, float32) to 1e-3 on 1998 of 2000 random
scenes of 2-6 reciprocal agents, about 1200 of them infeasible; the two others are
infeasible ones where RVO2's answer leaves the speed disc (rounding) at the same
largest violation.

Velocities. The policy reads no velocity off the world (a real robot's planner would not
see them either): it keeps the positions of the previous call and estimates every
velocity (the agent's own, its teammates', the moving opponents': chasers, interceptors,
patrols) as the last step's displacement; static opponents and targets have zero
velocity. The memory is used for a world only when that world's ``seed`` and ``problem``
are unchanged and its ``t`` is the remembered one plus one (or the same, with the same
positions: a repeated call gives the same actions); at ``t = 0``, for another problem,
or after a change of shapes, velocities are zero. The same state sequence thus gives the
same actions: nothing is random.
:meth:`ORCAPolicy.reset`
forgets the memory.

Units: positions in metres, velocities in metres per step, the horizons in seconds
(one step is 0.1 s, :data:`STEP_SECONDS`).

Known limits (ORCA is a local method): an agent whose target lies behind two touching
discs (a pocket) stops there, as in RVO2 without a roadmap; on seed 10 of the simple
domain about one problem in ten ends so. A chaser moves at its agent's own speed, so
once it overlaps the agent no velocity separates them; with ``chasers="avoid"`` the
agent then flees for the rest of the episode (measured in ``docs/performance.md``,
"Classical planners"). The field's edges are not constraints.

Cost: per step, a few numpy calls (the velocity memory, the preferred velocities, the
entity distances), then one compiled pass: for each agent in play, the gaps to its E =
O + A + M entities, an insertion selection of the K = min(max_neighbors, E) closest,
their K half-planes, linearProgram2 in O(K^2) and, only where that is infeasible,
linearProgram3 in O(K^3) at worst. The numpy calls are a fixed cost per step, so the
time per agent-step falls with the batch size. docs/performance.md ("ORCA, compiled")
gives the measured times per agent-step (``benchmarks/bench_orca.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from sb3_robosoccer.sim import kernels
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.kernels import _insert
from sb3_robosoccer.sim.policy import ObservingPolicy
from sb3_robosoccer.sim.world import WorldState, entity_distances

__all__ = ["STEP_SECONDS", "ORCAPolicy", "linear_program2", "linear_program3", "orca_lines"]

#: Duration of one world step in seconds (``SPEC.md``).
STEP_SECONDS = 0.1

#: Lines whose directions' cross product is below this are parallel (RVO2's RVO_EPSILON).
EPSILON = 1e-5

#: A hard line violated by more than this (metres per step) counts as not kept.
HARD_TOLERANCE = 1e-9

# The ``chasers`` options, as the kernel takes them.
_CHASERS = {"avoid": 0, "until_caught": 1, "ignore": 2}
_CHASERS_UNTIL_CAUGHT = 1
_CHASERS_IGNORE = 2


# --- the compiled kernels ------------------------------------------------------------
# One agent at a time, in float64 and in the order written (no fast-math): the same
# arithmetic, operation for operation, as the numpy version in ``tests/orca_numpy.py``, so the
# two agree to the last bit (tested).


@njit(cache=True)
def _orca_line(
    rx: float,
    ry: float,
    vx: float,
    vy: float,
    velx: float,
    vely: float,
    R: float,
    inv_tau: float,
    rho: float,
    inv_time_step: float,
) -> tuple[float, float, float, float]:
    """One half-plane of :func:`orca_lines`: (point x, point y, direction x, direction y)."""
    dist_sq = rx * rx + ry * ry
    r_sq = R * R
    if dist_sq > r_sq:
        # Not in collision: w from the cut-off centre rel_pos / tau to the relative velocity.
        wx, wy = vx - inv_tau * rx, vy - inv_tau * ry
        dot = wx * rx + wy * ry
        circle = dot < 0.0 and dot * dot > r_sq * (wx * wx + wy * wy)
        inv = inv_tau
    else:
        # In collision: the cut-off circle of one time step.
        wx, wy = vx - inv_time_step * rx, vy - inv_time_step * ry
        circle = True
        inv = inv_time_step
    if circle:
        w_len = math.sqrt(wx * wx + wy * wy)
        if w_len <= 0.0:
            # Degenerate w = 0 (relative velocity at the cut-off centre): push straight apart.
            d_len = math.sqrt(dist_sq)
            ux, uy = (-rx / d_len, -ry / d_len) if d_len > 0.0 else (1.0, 0.0)
        else:
            ux, uy = wx / w_len, wy / w_len
        dx, dy = uy, -ux
        c_len = R * inv - w_len
        ux, uy = c_len * ux, c_len * uy
    else:
        # Project on the nearer leg of the cone.
        leg = math.sqrt(max(dist_sq - r_sq, 0.0))
        inv_d = 1.0 / dist_sq
        if rx * wy - ry * wx > 0.0:
            dx, dy = (rx * leg - ry * R) * inv_d, (rx * R + ry * leg) * inv_d
        else:
            dx, dy = -(rx * leg + ry * R) * inv_d, -(-rx * R + ry * leg) * inv_d
        proj = vx * dx + vy * dy
        ux, uy = proj * dx - vx, proj * dy - vy
    return velx + rho * ux, vely + rho * uy, dx, dy


@njit(cache=True)
def _lp1(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    active: np.ndarray,
    i: int,
    radius: float,
    optx: float,
    opty: float,
    direction_opt: bool,
) -> tuple[bool, float, float]:
    """RVO2's linearProgram1 on line ``i``: the best point on it inside the disc and the
    half-planes of the active lines before it; (False, 0, 0) where there is none."""
    pix, piy, dix, diy = px[i], py[i], dx[i], dy[i]
    dot = pix * dix + piy * diy
    disc = dot * dot + radius * radius - (pix * pix + piy * piy)
    if not disc >= 0.0:
        return False, 0.0, 0.0
    s = math.sqrt(disc)
    t_left, t_right = -dot - s, -dot + s
    for j in range(i):
        if not active[j]:
            continue
        denom = dix * dy[j] - diy * dx[j]
        numer = dx[j] * (piy - py[j]) - dy[j] * (pix - px[j])
        if abs(denom) <= EPSILON:
            if numer < 0.0:  # parallel and on the forbidden side of line j
                return False, 0.0, 0.0
            continue
        t = numer / denom
        if denom >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
    if not t_left <= t_right:
        return False, 0.0, 0.0
    if direction_opt:
        t = t_right if optx * dix + opty * diy > 0.0 else t_left
    else:
        t = min(max(dix * (optx - pix) + diy * (opty - piy), t_left), t_right)
    return True, pix + t * dix, piy + t * diy


@njit(cache=True)
def _lp2(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    active: np.ndarray,
    radius: float,
    optx: float,
    opty: float,
    direction_opt: bool,
) -> tuple[float, float, int]:
    """RVO2's linearProgram2: (x, y, fail), ``fail`` the slot of the line it failed on
    (the result is then the one before that line), the number of slots on success."""
    K = px.shape[0]
    if direction_opt:
        x, y = optx * radius, opty * radius
    else:
        n_sq = optx * optx + opty * opty
        if n_sq > radius * radius:
            scale = radius / math.sqrt(n_sq)
            x, y = optx * scale, opty * scale
        else:
            x, y = optx, opty
    for i in range(K):
        if active[i] and dx[i] * (py[i] - y) - dy[i] * (px[i] - x) > 0.0:
            ok, nx, ny = _lp1(px, py, dx, dy, active, i, radius, optx, opty, direction_opt)
            if not ok:
                return x, y, i
            x, y = nx, ny
    return x, y, K


@njit(cache=True)
def _lp3(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    active: np.ndarray,
    hard: np.ndarray,
    begin: int,
    radius: float,
    x: float,
    y: float,
    qpx: np.ndarray,
    qpy: np.ndarray,
    qdx: np.ndarray,
    qdy: np.ndarray,
    qactive: np.ndarray,
) -> tuple[float, float]:
    """RVO2's linearProgram3 from the failed slot ``begin`` on: minimize the largest
    violation of the soft lines, keeping the ``hard`` ones (which come first). The
    projected program is built in the scratch lines ``q*``."""
    K = px.shape[0]
    distance = 0.0
    for i in range(begin, K):
        if not (active[i] and dx[i] * (py[i] - y) - dy[i] * (px[i] - x) > distance):
            continue
        pix, piy, dix, diy = px[i], py[i], dx[i], dy[i]
        for j in range(K):
            if hard[j]:
                qpx[j], qpy[j], qdx[j], qdy[j] = px[j], py[j], dx[j], dy[j]
                qactive[j] = active[j]
                continue
            det_ij = dix * dy[j] - diy * dx[j]
            parallel = abs(det_ij) <= EPSILON
            same = parallel and dix * dx[j] + diy * dy[j] > 0.0
            qactive[j] = active[j] and j < i and not same
            if not qactive[j]:
                continue
            if parallel:
                qpx[j], qpy[j] = 0.5 * (pix + px[j]), 0.5 * (piy + py[j])
            else:
                along = (dx[j] * (piy - py[j]) - dy[j] * (pix - px[j])) / det_ij
                qpx[j], qpy[j] = pix + along * dix, piy + along * diy
            ex, ey = dx[j] - dix, dy[j] - diy
            e_len = math.sqrt(ex * ex + ey * ey)
            if not e_len > 0.0:
                e_len = 1.0
            qdx[j], qdy[j] = ex / e_len, ey / e_len
        nx, ny, fail = _lp2(qpx, qpy, qdx, qdy, qactive, radius, -diy, dix, True)
        if fail == K:  # otherwise floating-point trouble: keep the result (as RVO2)
            x, y = nx, ny
        distance = dix * (piy - y) - diy * (pix - x)
    return x, y


@njit(cache=True)
def _solve(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    active: np.ndarray,
    hard: np.ndarray,
    radius: float,
    prefx: float,
    prefy: float,
    soft: np.ndarray,
    qpx: np.ndarray,
    qpy: np.ndarray,
    qdx: np.ndarray,
    qdy: np.ndarray,
    qactive: np.ndarray,
) -> tuple[float, float, int]:
    """One row of :func:`linear_program3`: (x, y, the fail slot of linearProgram2).
    ``soft`` is a scratch of K False values (every line soft)."""
    K = px.shape[0]
    x0, y0, fail = _lp2(px, py, dx, dy, active, radius, prefx, prefy, False)
    if fail == K:
        return x0, y0, fail
    x, y = _lp3(px, py, dx, dy, active, hard, fail, radius, x0, y0, qpx, qpy, qdx, qdy, qactive)
    for j in range(K):
        if active[j] and hard[j] and dx[j] * (py[j] - y) - dy[j] * (px[j] - x) > HARD_TOLERANCE:
            # The hard lines cannot all be kept: relax them too.
            x, y = _lp3(px, py, dx, dy, active, soft, fail, radius, x0, y0, qpx, qpy, qdx, qdy, qactive)
            break
    return x, y, fail


@njit(cache=True)
def _lp_rows(
    px: np.ndarray,
    py: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    active: np.ndarray,
    hard: np.ndarray,
    radius: np.ndarray,
    preferred: np.ndarray,
    lp3: bool,
    out: np.ndarray,
    fail: np.ndarray,
) -> None:
    """:func:`linear_program2` (``lp3`` False) or :func:`linear_program3` of R rows of K
    lines (R, K) into ``out`` (R, 2) and ``fail`` (R,)."""
    R, K = px.shape
    soft = np.zeros(K, dtype=np.bool_)
    qpx, qpy, qdx, qdy = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    qactive = np.empty(K, dtype=np.bool_)
    for r in range(R):
        if lp3:
            x, y, f = _solve(
                px[r], py[r], dx[r], dy[r], active[r], hard[r], radius[r], preferred[r, 0], preferred[r, 1],
                soft, qpx, qpy, qdx, qdy, qactive,
            )  # fmt: skip
        else:
            x, y, f = _lp2(
                px[r], py[r], dx[r], dy[r], active[r], radius[r], preferred[r, 0], preferred[r, 1], False
            )
        out[r, 0], out[r, 1] = x, y
        fail[r] = f


@njit(cache=True)
def _lines_rows(
    rel_pos: np.ndarray,
    rel_vel: np.ndarray,
    velocity: np.ndarray,
    combined_radius: np.ndarray,
    inv_tau: np.ndarray,
    responsibility: np.ndarray,
    inv_time_step: float,
    point: np.ndarray,
    direction: np.ndarray,
) -> None:
    """:func:`orca_lines` of S flat rows ((S, 2) vectors, (S,) scalars) into ``point``
    and ``direction``."""
    for s in range(rel_pos.shape[0]):
        point[s, 0], point[s, 1], direction[s, 0], direction[s, 1] = _orca_line(
            rel_pos[s, 0], rel_pos[s, 1], rel_vel[s, 0], rel_vel[s, 1], velocity[s, 0], velocity[s, 1],
            combined_radius[s], inv_tau[s], responsibility[s], inv_time_step,
        )  # fmt: skip


def _moving(state: WorldState) -> np.ndarray:
    """(B, O) the opponents that move (every motion but ``static``)."""
    return state.obstacle_kind != kernels.MOTION_STATIC


@njit(cache=True)
def _orca_worlds(
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
    dist: np.ndarray,
    valid: np.ndarray,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    in_play: np.ndarray,
    agent_vel: np.ndarray,
    obstacle_vel: np.ndarray,
    obstacle_chases: np.ndarray,
    obstacle_moving: np.ndarray,
    pref: np.ndarray,
    inv_tau_moving: float,
    inv_tau_static: float,
    neighbor_dist: float,
    max_neighbors: int,
    avoid_targets: bool,
    chasers: int,
    radius_margin: float,
    actions: np.ndarray,
) -> None:
    """The ORCA actions (B, A, 2) of every agent of every world into ``actions``.

    :param ent_pos: (B, E, 2), ``ent_radius`` (B, E), ``dist`` and ``valid`` (B, A, E):
        the obstacle entities (:func:`~sb3_robosoccer.sim.world.entity_distances`)
    :param in_play: (B, A) agents not done (the others get zero actions)
    :param agent_vel: (B, A, 2) and ``obstacle_vel`` (B, O, 2): the estimated velocities
    :param pref: (B, A, 2) the preferred velocities
    :param obstacle_chases: (B, O) the agent an opponent aims at (-1: none), which the
        ``chasers`` option reads; ``obstacle_moving`` (B, O): the opponents that move
        (chasers, interceptors, patrols), non-cooperative moving discs
    :param chasers: 0 avoid, 1 until caught, 2 ignore (:data:`_CHASERS`)
    """
    B, A = agent_radius.shape
    O = obstacle_chases.shape[1]
    E = ent_radius.shape[1]
    K = min(max_neighbors, E)
    best_d = np.empty(max(K, 1))
    best_i = np.empty(max(K, 1), dtype=np.int64)
    px, py, dx, dy = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    active = np.empty(K, dtype=np.bool_)
    hard = np.empty(K, dtype=np.bool_)
    soft = np.zeros(K, dtype=np.bool_)
    qpx, qpy, qdx, qdy = np.empty(K), np.empty(K), np.empty(K), np.empty(K)
    qactive = np.empty(K, dtype=np.bool_)
    for b in range(B):
        for a in range(A):
            if not in_play[b, a]:
                actions[b, a, 0] = 0.0
                actions[b, a, 1] = 0.0
                continue
            ra = agent_radius[b, a]
            # Neighbours: the K valid entities of smallest gap, ties by entity index.
            count = 0
            for e in range(E if K > 0 else 0):
                if not valid[b, a, e] or (e >= O + A and not avoid_targets):
                    continue
                gap = dist[b, a, e] - ent_radius[b, e] - ra
                if not gap < neighbor_dist:
                    continue
                if e < O and obstacle_chases[b, e] >= 0:
                    if chasers == _CHASERS_IGNORE or (chasers == _CHASERS_UNTIL_CAUGHT and gap < 0.0):
                        continue
                count = _insert(best_d, best_i, count, K, gap, e)
            # Half-planes, static discs first (hard), then the moving ones, each by gap.
            k = 0
            for moving_pass in (False, True):
                for n in range(count):
                    e = best_i[n]
                    agent = O <= e < O + A
                    moving = agent or (e < O and obstacle_moving[b, e])
                    if moving != moving_pass:
                        continue
                    if e < O:
                        vox, voy = obstacle_vel[b, e, 0], obstacle_vel[b, e, 1]
                    elif agent:
                        vox, voy = agent_vel[b, e - O, 0], agent_vel[b, e - O, 1]
                    else:
                        vox, voy = 0.0, 0.0
                    px[k], py[k], dx[k], dy[k] = _orca_line(
                        ent_pos[b, e, 0] - agent_pos[b, a, 0],
                        ent_pos[b, e, 1] - agent_pos[b, a, 1],
                        agent_vel[b, a, 0] - vox,
                        agent_vel[b, a, 1] - voy,
                        agent_vel[b, a, 0],
                        agent_vel[b, a, 1],
                        ra + ent_radius[b, e] + radius_margin,
                        inv_tau_moving if moving else inv_tau_static,
                        0.5 if agent else 1.0,
                        1.0,
                    )
                    active[k] = True
                    hard[k] = not moving
                    k += 1
            for n in range(count, K):
                active[n] = False
                hard[n] = False
            speed = agent_speed[b, a]
            x, y, _ = _solve(
                px, py, dx, dy, active, hard, speed, pref[b, a, 0], pref[b, a, 1],
                soft, qpx, qpy, qdx, qdy, qactive,
            )  # fmt: skip
            scale = speed if speed > 0.0 else 1.0
            actions[b, a, 0] = x / scale
            actions[b, a, 1] = y / scale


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
    vectors = [np.asarray(v, float) for v in (rel_pos, rel_vel, velocity)]
    scalars = [np.asarray(s, float) for s in (combined_radius, inv_tau, responsibility)]
    shape = np.broadcast_shapes(*(v.shape[:-1] for v in vectors), *(s.shape for s in scalars))
    flat_v = [np.ascontiguousarray(np.broadcast_to(v, (*shape, 2)).reshape(-1, 2)) for v in vectors]
    flat_s = [np.ascontiguousarray(np.broadcast_to(s, shape).reshape(-1)) for s in scalars]
    point, direction = np.empty_like(flat_v[0]), np.empty_like(flat_v[0])
    _lines_rows(*flat_v, *flat_s, float(inv_time_step), point, direction)
    return point.reshape(*shape, 2), direction.reshape(*shape, 2)


def _lp(
    point: np.ndarray,
    direction: np.ndarray,
    active: np.ndarray,
    hard: np.ndarray | None,
    radius: np.ndarray,
    preferred: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    point, direction = np.asarray(point, float), np.asarray(direction, float)
    active = np.ascontiguousarray(active, dtype=bool)
    R, K = active.shape
    lp3 = hard is not None
    hard = np.zeros((R, K), bool) if hard is None else np.ascontiguousarray(hard, dtype=bool)
    radius = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, float), (R,)))
    preferred = np.ascontiguousarray(np.asarray(preferred, float).reshape(R, 2))
    out, fail = np.empty((R, 2)), np.empty(R, dtype=np.int64)
    c = np.ascontiguousarray
    _lp_rows(
        c(point[..., 0]), c(point[..., 1]), c(direction[..., 0]), c(direction[..., 1]), active, hard,
        radius, preferred, lp3, out, fail,
    )  # fmt: skip
    return out, fail


def linear_program2(
    point: np.ndarray,
    direction: np.ndarray,
    active: np.ndarray,
    radius: np.ndarray,
    preferred: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity closest to ``preferred`` in the disc ``|v| <= radius`` and every active
    half-plane ``det(direction, point - v) <= 0`` (RVO2's linearProgram2), for R rows.

    :param point: (R, K, 2) a point of each line
    :param direction: (R, K, 2) unit directions (the permitted side is on their left)
    :param active: (R, K) lines in use
    :param radius: (R,) maximum speeds
    :param preferred: (R, 2) preferred velocities
    :return: (velocity (R, 2), fail (R,)): ``fail`` is the first infeasible slot (the
        velocity then satisfies the lines before it), ``K`` where the program is feasible
    """
    return _lp(point, direction, active, None, radius, preferred)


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
    return _lp(point, direction, active, hard, radius, preferred)[0]


@dataclass
class _Memory:
    """What the last call saw, to estimate velocities on the next one."""

    shapes: tuple[tuple[int, ...], ...]
    t: np.ndarray
    seed: np.ndarray
    problem: np.ndarray
    agent_pos: np.ndarray
    obstacle_pos: np.ndarray
    agent_vel: np.ndarray
    obstacle_vel: np.ndarray


class ORCAPolicy(ObservingPolicy):
    """ORCA for every agent of every world (module docstring: algorithm and memory).

    The numeric defaults were chosen on seed 10, problems 0-99 of the built-in domains.
    By default ORCA keeps clear of every entity; the options that relax that
    (``avoid_targets=False``, ``chasers="until_caught"`` or ``"ignore"``) score better
    there and are documented for comparison.

    :param domain: the domain (anything :func:`~sb3_robosoccer.sim.domains.load_domain` takes);
        its target radius is used
    :param time_horizon: seconds ahead within which collisions with moving neighbours
        (teammates, chasing opponents) are avoided; ORCA's ``tau``
    :param obstacle_time_horizon: the same for static discs (static opponents and the
        targets other than the current one); ORCA's ``tau_obst``
    :param neighbor_dist: neighbours whose gap ``|p_a - p_o| - r_a - r_o`` is at least this
        (metres) are ignored; RVO2's ``neighborDist`` (which counts centre distance)
    :param max_neighbors: at most this many neighbours, the closest by gap; RVO2's
        ``maxNeighbors``
    :param avoid_targets: treat the targets other than the current one as discs to avoid
        (they are obstacle entities in ``SPEC.md``, although entering one costs nothing)
    :param chasers: ``"avoid"``: chasing opponents are non-cooperative discs like any other
        (faithful ORCA; since a chaser moves at its agent's own speed, an agent it has
        caught cannot separate, and the infeasible program makes it flee instead of
        heading for its target); ``"until_caught"``: a chaser that overlaps the agent is
        dropped from its neighbours; ``"ignore"``: chasers are not avoided at all
    :param radius_margin: metres added to every combined radius; ORCA's optimum lies on
        the boundary of the velocity obstacle, and without a margin rounding leaves the
        discs overlapping by about 1e-16 m, which the world counts as a collision
    :raises ValueError: a parameter is out of range
    """

    name = "orca"

    def __init__(
        self,
        domain: str | DomainConfig = "simple",
        time_horizon: float = 0.5,
        obstacle_time_horizon: float = 1.0,
        neighbor_dist: float = 3.0,
        max_neighbors: int = 10,
        avoid_targets: bool = True,
        chasers: Literal["avoid", "until_caught", "ignore"] = "avoid",
        radius_margin: float = 0.001,
        symmetry_break: float = 1e-3,
    ) -> None:
        if time_horizon <= 0 or obstacle_time_horizon <= 0:
            raise ValueError("time horizons must be positive")
        if max_neighbors < 0 or neighbor_dist < 0:
            raise ValueError("max_neighbors and neighbor_dist must be non-negative")
        self.config = domain_config(domain)
        self.time_horizon = float(time_horizon)
        self.obstacle_time_horizon = float(obstacle_time_horizon)
        self.neighbor_dist = float(neighbor_dist)
        self.max_neighbors = int(max_neighbors)
        self.avoid_targets = bool(avoid_targets)
        if chasers not in ("avoid", "until_caught", "ignore"):
            raise ValueError(f"chasers must be 'avoid', 'until_caught' or 'ignore', got {chasers!r}")
        if radius_margin < 0:
            raise ValueError("radius_margin must be non-negative")
        self.chasers = chasers
        self.radius_margin = float(radius_margin)
        self.symmetry_break = float(symmetry_break)
        self._memory: _Memory | None = None

    def reset(self) -> None:
        """Forget the previous positions: the next call estimates zero velocities."""
        self._memory = None

    def velocities(self, state: WorldState) -> tuple[np.ndarray, np.ndarray]:
        """Estimated velocities (metres per step) of the agents (B, A, 2) and obstacles
        (B, O, 2): the displacement since the previous call, where it was the previous
        step of the same problem; zero elsewhere. Updates the memory."""
        shapes = (state.agent_pos.shape, state.obstacle_pos.shape, state.target_pos.shape)
        agent_vel = np.zeros_like(state.agent_pos, dtype=np.float64)
        obstacle_vel = np.zeros_like(state.obstacle_pos, dtype=np.float64)
        m = self._memory
        if m is not None and m.shapes == shapes:
            same = (m.seed == state.seed) & (m.problem == state.problem) & (state.t > 0)
            nxt = same & (state.t == m.t + 1)
            again = (
                same
                & (state.t == m.t)
                & (m.agent_pos == state.agent_pos).all(axis=(1, 2))
                & (m.obstacle_pos == state.obstacle_pos).all(axis=(1, 2))
            )
            agent_vel = np.where(nxt[:, None, None], state.agent_pos - m.agent_pos, agent_vel)
            agent_vel = np.where(again[:, None, None], m.agent_vel, agent_vel)
            obstacle_vel = np.where(nxt[:, None, None], state.obstacle_pos - m.obstacle_pos, obstacle_vel)
            obstacle_vel = np.where(again[:, None, None], m.obstacle_vel, obstacle_vel)
        obstacle_vel = np.where(_moving(state)[..., None], obstacle_vel, 0.0)
        self._memory = _Memory(
            shapes,
            state.t.copy(),
            state.seed.copy(),
            state.problem.copy(),
            state.agent_pos.astype(np.float64, copy=True),
            state.obstacle_pos.astype(np.float64, copy=True),
            agent_vel,
            obstacle_vel,
        )
        return agent_vel, obstacle_vel

    def preferred_velocity(self, state: WorldState) -> np.ndarray:
        """(B, A, 2) toward the current target at full speed, landing on its centre."""
        to = state.current_target_pos - state.agent_pos
        d = np.sqrt(to[..., 0] ** 2 + to[..., 1] ** 2)
        scale = np.where(d > 0.0, np.minimum(state.agent_speed, d) / np.where(d > 0.0, d, 1.0), 0.0)
        pref = to * scale[..., None]
        if self.symmetry_break:
            c, s = np.cos(self.symmetry_break), np.sin(self.symmetry_break)
            pref = np.stack([c * pref[..., 0] - s * pref[..., 1], s * pref[..., 0] + c * pref[..., 1]], -1)
        return pref

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        """(B, A, 2) actions; ``obs`` is ignored (everything is read from ``state``)."""
        agent_vel, obstacle_vel = self.velocities(state)
        return self._actions(state, agent_vel, obstacle_vel)

    def _actions(self, state: WorldState, agent_vel: np.ndarray, obstacle_vel: np.ndarray) -> np.ndarray:
        """(B, A, 2) actions for ``state`` with the estimated velocities, by the kernels
        (the memory is neither read nor advanced)."""
        ent = entity_distances(self.config, state)
        actions = np.empty(state.agent_pos.shape)
        c = np.ascontiguousarray
        _orca_worlds(
            ent.pos, ent.radius, ent.dist, ent.valid,
            c(state.agent_pos, dtype=np.float64), c(state.agent_radius, dtype=np.float64),
            c(state.agent_speed, dtype=np.float64), c(~state.done),
            c(agent_vel, dtype=np.float64), c(obstacle_vel, dtype=np.float64),
            c(state.obstacle_chases, dtype=np.int64), c(_moving(state)),
            c(self.preferred_velocity(state), dtype=np.float64),
            STEP_SECONDS / self.time_horizon, STEP_SECONDS / self.obstacle_time_horizon,
            self.neighbor_dist, self.max_neighbors, self.avoid_targets, _CHASERS[self.chasers],
            self.radius_margin, actions,
        )  # fmt: skip
        return actions
