"""ORCA (optimal reciprocal collision avoidance) as a team policy, vectorized in numpy.

The algorithm is the one of van den Berg, Guy, Lin and Manocha, "Reciprocal n-body
collision avoidance" (ISRR 2009 / STAR 2011), following the logic of RVO2's
``Agent::computeNewVelocity`` (the reference implementation, Apache 2.0; no code of it
is copied). Every agent of every world is planned at once: the geometry is array
arithmetic over (agents, neighbours), and the linear programs iterate over the
neighbour slots (at most ``max_neighbors``) with masks over agents; there is no Python
loop over agents or worlds.

Per agent and step:

1. **Preferred velocity**: straight at the current target at full speed, shortened to
   land on its centre when it is closer than one step, then turned by
   ``symmetry_break`` radians (counter-clockwise). In an exactly symmetric situation (a
   disc dead ahead, two agents head-on at rest) ORCA's optimum is to slow down in a
   straight line and stop at the disc; RVO2's examples break such equilibria with a tiny
   random perturbation of the preferred velocity, this one is fixed (deterministic).
2. **Neighbours**: the agent's obstacle entities (:func:`~sb3_robosoccer.world.entity_distances`:
   every opponent, the teammates still in play, the targets other than its current one),
   each a disc, kept when its gap ``|p_a - p_o| - r_a - r_o`` is below ``neighbor_dist``;
   the ``max_neighbors`` closest by gap. ``avoid_targets=False`` drops the targets,
   ``chasers`` can drop chasing opponents (see :class:`ORCAPolicy`).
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

Velocities. Neither the world state nor the observation holds velocities. The policy
keeps the positions of the previous call and estimates every velocity (the agent's own,
its teammates', chasing opponents') as the last step's displacement; static opponents
and targets have zero velocity. The memory is used for a world only when that world's
``seed`` and ``problem`` are unchanged and its ``t`` is the remembered one plus one (or
the same, with the same positions: a repeated call gives the same actions); at ``t = 0``,
for another problem, or after a change of shapes, velocities are zero. The same state
sequence thus gives the same actions: nothing is random. :meth:`ORCAPolicy.reset`
forgets the memory.

Units: positions in metres, velocities in metres per step, the horizons in seconds
(one step is 0.1 s, :data:`STEP_SECONDS`).

Known limits (ORCA is a local method): an agent whose target lies behind two touching
discs (a pocket) stops there, as in RVO2 without a roadmap; on seed 10 of the simple
domain about one problem in ten ends so. A chaser moves at its agent's own speed, so
once it overlaps the agent no velocity separates them; with ``chasers="avoid"`` the
agent then flees for the rest of the episode (measured in ``docs/performance.md``,
"Classical planners"). The field's edges are not constraints.

Cost: per step, a sort of the (B, A, E) entity gaps (E = O + A + M), the half-planes of
the R agents in play in K = min(max_neighbors, E) slots, then linearProgram2: K
iterations of a few (R', K) array operations over the R' agents that violate the line;
linearProgram3 (only for infeasible agents) costs up to K times that. The work is a
fixed number of numpy calls per step plus a part linear in the agents, so the time per
agent-step falls with the batch size.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from sb3_robosoccer.domains import DomainConfig, load_domain
from sb3_robosoccer.world import WorldState, entity_distances, gather

__all__ = ["STEP_SECONDS", "ORCAPolicy", "linear_program2", "linear_program3", "orca_lines"]

#: Duration of one world step in seconds (``SPEC.md``).
STEP_SECONDS = 0.1

#: Lines whose directions' cross product is below this are parallel (RVO2's RVO_EPSILON).
EPSILON = 1e-5

#: A hard line violated by more than this (metres per step) counts as not kept.
HARD_TOLERANCE = 1e-9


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


class ORCAPolicy:
    """ORCA for every agent of every world (module docstring: algorithm and memory).

    The defaults were chosen on seed 10, problems 0-99 of the built-in domains; the
    options that depart from the issue's setting (``avoid_targets=False``,
    ``chasers="until_caught"`` or ``"ignore"``) score better there and are documented
    for comparison.

    :param domain: the domain (anything :func:`~sb3_robosoccer.domains.load_domain` takes);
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
        self.config = load_domain(domain)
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
        obstacle_vel = np.where((state.obstacle_chases >= 0)[..., None], obstacle_vel, 0.0)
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
        B, A = state.agent_radius.shape
        O, M = state.obstacle_radius.shape[1], state.target_pos.shape[1]
        actions = np.zeros((B, A, 2))
        in_play = ~state.done
        if not in_play.any():
            return actions
        pref = self.preferred_velocity(state)

        ent = entity_distances(self.config, state)
        E = O + A + M
        ent_vel = np.concatenate([obstacle_vel, agent_vel, np.zeros((B, M, 2))], axis=1)
        moving = np.concatenate(
            [state.obstacle_chases >= 0, np.ones((B, A), bool), np.zeros((B, M), bool)], axis=1
        )
        reciprocal = np.zeros((B, E), bool)
        reciprocal[:, O : O + A] = True
        valid = ent.valid & in_play[..., None]
        if not self.avoid_targets:
            valid[..., O + A :] = False
        gap = ent.dist - ent.radius[:, None, :] - state.agent_radius[..., None]
        valid &= gap < self.neighbor_dist
        chasing = (state.obstacle_chases >= 0)[:, None, :]
        if self.chasers == "ignore":
            valid[..., :O] &= ~chasing
        elif self.chasers == "until_caught":
            valid[..., :O] &= ~(chasing & (gap[..., :O] < 0.0))

        # Rows: the agents in play; slots: the K closest neighbours, static ones first.
        rows = np.flatnonzero(in_play.ravel())
        world = rows // A
        K = min(self.max_neighbors, E)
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
        inv_tau = STEP_SECONDS / np.where(mov, self.time_horizon, self.obstacle_time_horizon)
        point, direction = orca_lines(
            pos_o - pos_a[:, None, :],
            vel_a[:, None, :] - vel_o,
            np.broadcast_to(vel_a[:, None, :], pos_o.shape),
            r_a[:, None] + r_o + self.radius_margin,
            inv_tau,
            rho,
        )
        v = linear_program3(point, direction, active, hard, speed, pref.reshape(B * A, 2)[rows])
        actions.reshape(B * A, 2)[rows] = v / np.where(speed > 0.0, speed, 1.0)[:, None]
        return actions
