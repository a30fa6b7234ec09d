"""The world's inner loops, compiled with numba: one pass over every agent of every world.

:func:`sb3_robosoccer.sim.world.transition` and :func:`sb3_robosoccer.sim.observation.observe`
hand their arrays to these kernels. A kernel walks the worlds and, inside each world,
the agents and their obstacle entities, once: move, chase, entity distances, collisions,
reaching, reward, the next state's entity validity and, for the observed agents, the N
closest entities in :func:`step_worlds`; agent 0's rewards of K candidate moves, one
step (:func:`score_first_worlds`) or h steps from one shared roll of the world
(:func:`score_branches_worlds`); the observation features (and the selection where the
step did not make it) in :func:`observe_worlds`; the entities of a fresh state
in :func:`entities_worlds`; problem generation's rejection sampling in
:func:`place_discs`. The
numpy version of the same step spent most of its time in temporaries of shape
(B, A, E), two argpartitions and a dozen gathers; here every number is computed once,
in float64, in the order written (no fast-math), and the results are independent of the
batch: world ``b`` depends only on its own inputs.

**The N closest entities** are the N valid entities of smallest centre distance, ties
broken by entity index (obstacles, then agents, then targets), closest first. The
paper reward sums its per-entity terms in that order. Both rules are tested against a
plain numpy reference (``tests/reference_world.py``).

**Threads.** :func:`step_worlds` and :func:`observe_worlds` loop over the worlds on the
calling thread; ``*_parallel`` spread the same per-world function (``_step_world``,
``_observe_world``) over numba's threads with ``prange``, and :func:`over_worlds` picks
one by the batch size. World ``b`` reads its own inputs and writes only its own rows of
the outputs and scratch arrays, so the numbers do not depend on the number of threads
(``NUMBA_NUM_THREADS``, ``numba.set_num_threads``; tested).

Between parallel regions, OpenMP threads spin before they sleep: by default about
300,000 times (GNU OpenMP). Beside any other busy process, spinning threads take the
cores it needs and the step slows several fold; threads that sleep at once
(``OMP_WAIT_POLICY=PASSIVE``) lose some speed on an idle machine. Importing this module
sets :data:`SPIN_COUNT` (``GOMP_SPINCOUNT``) where the environment sets neither
``GOMP_SPINCOUNT`` nor ``OMP_WAIT_POLICY``, before numba starts its threads: a short
spin, which keeps most of the idle speed and gives way to another process
(``robosoccer bench --sections threads`` measures the settings).

Compiled functions are cached on disk (numba's ``cache=True``, next to this file, or in
``NUMBA_CACHE_DIR``): the first call after an install compiles them, the parallel
variants included, once (docs/performance.md gives the time).
"""

from __future__ import annotations

import math
import os
from typing import Any

#: Spins of an idle OpenMP thread before it sleeps (module docstring, "Threads").
SPIN_COUNT = 3000
# Before numba loads its OpenMP threading layer (at the first parallel call).
if "GOMP_SPINCOUNT" not in os.environ and "OMP_WAIT_POLICY" not in os.environ:
    os.environ["GOMP_SPINCOUNT"] = str(SPIN_COUNT)

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

__all__ = [
    "OBS_PAPER",
    "OBS_RELATIVE",
    "REWARD_PAPER",
    "REWARD_ROUTE",
    "REWARD_SCORE",
    "PARALLEL_MIN_WORLDS",
    "entities_worlds",
    "lookahead_gaps",
    "observe_worlds",
    "observe_worlds_parallel",
    "over_worlds",
    "place_discs",
    "score_branches_worlds",
    "score_branches_worlds_parallel",
    "score_first_worlds",
    "score_first_worlds_parallel",
    "step_worlds",
    "step_worlds_parallel",
]

#: Batches of at least this many worlds run on numba's threads (``*_parallel``); smaller
#: ones on the calling thread, where a parallel launch would cost more than it saves.
PARALLEL_MIN_WORLDS = 128

REWARD_PAPER = 0
REWARD_SCORE = 1
#: The score reward with progress along the route left (``reward.progress: route``).
REWARD_ROUTE = 2
OBS_PAPER = 0
OBS_RELATIVE = 1
OBS_ENTITIES = 2
#: ``entities`` mode: the agent's own features, and the features of one entity slot.
ENTITY_OWN = 13
ENTITY_SLOT = 13
# Opponent motions (the order of ``domains.OBSTACLE_MOTIONS``).
MOTION_STATIC = 0
MOTION_CHASE = 1
MOTION_INTERCEPT = 2
MOTION_PATROL = 3
# Not drawn by problem generation: ``obstacle_control: external`` turns every mover into
# one, moved by an action given with the step (opponents as agents).
MOTION_EXTERNAL = 4
# Streams of the counter-based random numbers (:func:`_uniform`), one per use.
STREAM_OBSTACLE_HEADING = 1
STREAM_OBS_NOISE = 2
STREAM_OBS_DROPOUT = 3

_U53 = 1.0 / 9007199254740992.0  # 2 ** -53


def over_worlds(serial: Any, parallel: Any, n_worlds: int) -> Any:
    """The kernel to run a batch of ``n_worlds`` with: ``parallel`` (over numba's
    threads) from :data:`PARALLEL_MIN_WORLDS` worlds on when numba has more than one
    thread and the process may run on more than one CPU, else ``serial``. Both give the
    same numbers.

    Several threads pinned to one CPU (``taskset``, a benchmark's child) wait for each
    other's time slices: a step of 1024 worlds then takes 16 ms instead of 3. The same
    happens, less, when another job keeps the other cores busy: there, set
    ``NUMBA_NUM_THREADS=1`` (or ``numba.set_num_threads(1)``)."""
    if n_worlds >= PARALLEL_MIN_WORLDS and numba.get_num_threads() > 1 and _cpus() > 1:
        return parallel
    return serial


def _cpus() -> int:
    """CPUs this process may run on (its affinity, where the platform tells)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


@njit(cache=True, inline="always")
def _mix(h: np.uint64) -> np.uint64:
    """SplitMix64's finalizer: a bijection of 64-bit words that scrambles every bit."""
    h = (h ^ (h >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    h = (h ^ (h >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return h ^ (h >> np.uint64(31))


@njit(cache=True, inline="always")
def _uniform(seed: int, problem: int, t: int, stream: int, i: int, j: int) -> float:
    """A U[0, 1) number that is a pure function of its six integer arguments.

    The world's random events (opponents' heading noise, observation noise and dropout)
    are counter-based: keyed by the episode's ``(seed, problem)``, the step ``t``, a
    stream per use and the entity indices, hashed with SplitMix64. So a step's noise is
    fixed by the episode's seed, whatever the batch, the order of calls or the number of
    threads, and copying a state copies its future noise too (what lets the MPC
    reference roll the true model forward).
    """
    h = _mix(np.uint64(seed) + np.uint64(0x9E3779B97F4A7C15))
    h = _mix(h ^ np.uint64(problem))
    h = _mix(h ^ np.uint64(t))
    h = _mix(h ^ np.uint64(stream))
    h = _mix(h ^ np.uint64(i))
    h = _mix(h ^ np.uint64(j))
    return float(h >> np.uint64(11)) * _U53


# Acklam's rational approximation of the standard normal quantile (relative error
# below 1.2e-9): no transcendental function in the central 95 %, cheaper than Box-Muller.
_QA = (-3.969683028665376e01, 2.209460984245205e02, -2.759285104469687e02, 1.383577518672690e02,
       -3.066479806614716e01, 2.506628277459239e00)  # fmt: skip
_QB = (-5.447609879822406e01, 1.615858368580409e02, -1.556989798598866e02, 6.680131188771972e01,
       -1.328068155288572e01)  # fmt: skip
_QC = (-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e00, -2.549732539343734e00,
       4.374664141464968e00, 2.938163982698783e00)  # fmt: skip
_QD = (7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e00, 3.754408661907416e00)
_QLOW = 0.02425


@njit(cache=True, inline="always")
def _tail(q: float) -> float:
    c, d = _QC, _QD
    num = ((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]
    return num / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0)


@njit(cache=True, inline="always")
def _normal(seed: int, problem: int, t: int, stream: int, i: int, j: int) -> float:
    """A standard normal number keyed like :func:`_uniform`: the normal quantile (Acklam's
    approximation) of a uniform in (0, 1)."""
    p = _uniform(seed, problem, t, stream, i, j) + 0.5 * _U53
    if p < _QLOW:
        return _tail(math.sqrt(-2.0 * math.log(p)))
    if p > 1.0 - _QLOW:
        return -_tail(math.sqrt(-2.0 * math.log(1.0 - p)))
    a, b = _QA, _QB
    q = p - 0.5
    r = q * q
    num = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q
    return num / (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0)


@njit(cache=True, inline="always")
def _insert(best_d: np.ndarray, best_i: np.ndarray, count: int, n: int, d: float, e: int) -> int:
    """Insert entity ``e`` at distance ``d`` into the sorted buffer of the ``n`` closest.

    Entities arrive in index order, so an equal distance goes after the ones already in
    the buffer: ties are broken by index. Returns the new count.
    """
    if count == n and not d < best_d[n - 1]:
        return count
    k = count if count < n else n - 1
    while k > 0 and best_d[k - 1] > d:
        best_d[k] = best_d[k - 1]
        best_i[k] = best_i[k - 1]
        k -= 1
    best_d[k] = d
    best_i[k] = e
    return count + 1 if count < n else n


@njit(cache=True, inline="always")
def _select(
    dist: np.ndarray,
    b: int,
    a: int,
    O: int,
    A: int,
    M: int,
    current: int,
    in_play: np.ndarray,
    best_d: np.ndarray,
    best_i: np.ndarray,
    n: int,
) -> int:
    """The ``n`` closest valid entities of agent ``a`` of world ``b`` into the buffers.

    Validity is that of ``in_play`` (teammates) and ``current`` (the agent's current
    target), the rule of :func:`sb3_robosoccer.sim.world.entity_distances`. Returns how many.
    """
    count = 0
    for o in range(O):
        count = _insert(best_d, best_i, count, n, dist[b, a, o], o)
    for j in range(A):
        if in_play[j] and j != a:
            count = _insert(best_d, best_i, count, n, dist[b, a, O + j], O + j)
    for m in range(M):
        if m != current:
            count = _insert(best_d, best_i, count, n, dist[b, a, O + A + m], O + A + m)
    return count


@njit(cache=True, inline="always")
def _write_entities(
    b: int,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    target_pos: np.ndarray,
    target_radius: float,
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
) -> None:
    """World ``b``'s entities, obstacles then agents then targets, into ``ent_pos`` and
    ``ent_radius``."""
    O, A, M = obstacle_radius.shape[1], agent_radius.shape[1], target_pos.shape[1]
    for o in range(O):
        ent_pos[b, o, 0] = obstacle_pos[b, o, 0]
        ent_pos[b, o, 1] = obstacle_pos[b, o, 1]
        ent_radius[b, o] = obstacle_radius[b, o]
    for j in range(A):
        ent_pos[b, O + j, 0] = agent_pos[b, j, 0]
        ent_pos[b, O + j, 1] = agent_pos[b, j, 1]
        ent_radius[b, O + j] = agent_radius[b, j]
    for m in range(M):
        ent_pos[b, O + A + m, 0] = target_pos[b, m, 0]
        ent_pos[b, O + A + m, 1] = target_pos[b, m, 1]
        ent_radius[b, O + A + m] = target_radius


@njit(cache=True, inline="always")
def _write_valid(
    b: int, a: int, O: int, A: int, M: int, in_play: np.ndarray, current: int, valid: np.ndarray
) -> None:
    """Agent ``a``'s obstacle entities: every obstacle, the other agents in play, and the
    targets but its ``current`` one (:func:`sb3_robosoccer.sim.world.entity_distances`)."""
    for o in range(O):
        valid[b, a, o] = True
    for j in range(A):
        valid[b, a, O + j] = in_play[j] and j != a
    for m in range(M):
        valid[b, a, O + A + m] = m != current


@njit(cache=True, inline="always")
def _move_external(
    b: int,
    o: int,
    in_play: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_chases: np.ndarray,
    step: float,
    obstacle_actions: np.ndarray,
    length: float,
    width: float,
    new_obstacle_pos: np.ndarray,
    new_obstacle_vel: np.ndarray,
) -> None:
    """An externally controlled opponent: its action, radially clipped, times its step
    length (as an agent's move), clipped to the field; it stands still once its agent is
    done (as a chaser does)."""
    ox, oy = obstacle_pos[b, o, 0], obstacle_pos[b, o, 1]
    nx, ny = ox, oy
    if in_play[obstacle_chases[b, o]]:
        ux, uy = obstacle_actions[b, o, 0], obstacle_actions[b, o, 1]
        scale = step / max(1.0, math.sqrt(ux * ux + uy * uy))
        nx = min(max(ox + ux * scale, 0.0), length)
        ny = min(max(oy + uy * scale, 0.0), width)
    new_obstacle_pos[b, o, 0] = nx
    new_obstacle_pos[b, o, 1] = ny
    new_obstacle_vel[b, o, 0] = nx - ox
    new_obstacle_vel[b, o, 1] = ny - oy


@njit(cache=True, inline="always")
def _move_obstacle(
    b: int,
    o: int,
    agent_pos: np.ndarray,
    agent_history: np.ndarray,
    in_play: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_kind: np.ndarray,
    obstacle_chases: np.ndarray,
    obstacle_step: np.ndarray,
    obstacle_vel: np.ndarray,
    waypoints: np.ndarray,
    waypoint: np.ndarray,
    delay: int,
    turn: float,
    turn_cos: float,
    turn_sin: float,
    turn_reach: float,
    noise: float,
    lead: float,
    length: float,
    width: float,
    seed: int,
    problem: int,
    t: int,
    obstacle_actions: np.ndarray,
    new_obstacle_pos: np.ndarray,
    new_obstacle_vel: np.ndarray,
    new_waypoint: np.ndarray,
) -> None:
    """Opponent ``o`` of world ``b`` by its motion (the rules: :mod:`sb3_robosoccer.sim.world`):
    its next position, velocity and patrol point into the ``new_*`` arrays.

    ``turn`` is the largest heading change per step in radians (negative: unlimited;
    ``turn_cos``, ``turn_sin`` its cosine and sine, ``turn_reach`` the radius of the
    tightest turn per unit step, 0 when unlimited), ``noise`` the heading noise's
    standard deviation in radians. Without either, a
    mover steps ``min(step, d) / d`` of the way to its aim point: the paper's chase,
    bit for bit.
    """
    P = waypoints.shape[2]
    ox, oy = obstacle_pos[b, o, 0], obstacle_pos[b, o, 1]
    kind = obstacle_kind[b, o]
    step = obstacle_step[b, o]
    new_waypoint[b, o] = waypoint[b, o]
    if kind == MOTION_EXTERNAL:
        _move_external(b, o, in_play, obstacle_pos, obstacle_chases, step, obstacle_actions, length,
                       width, new_obstacle_pos, new_obstacle_vel)  # fmt: skip
        return
    moving = kind != MOTION_STATIC
    ax, ay = ox, oy
    if kind == MOTION_CHASE or kind == MOTION_INTERCEPT:
        c = obstacle_chases[b, o]
        moving = in_play[c]
        if delay == 0:
            ax, ay = agent_pos[b, c, 0], agent_pos[b, c, 1]
        else:
            ax, ay = agent_history[b, delay - 1, c, 0], agent_history[b, delay - 1, c, 1]
        if kind == MOTION_INTERCEPT:
            # Constant-velocity lead: the aim point's last displacement, for the
            # time the interceptor needs to get there (at most ``lead`` steps).
            vx = ax - agent_history[b, delay, c, 0]
            vy = ay - agent_history[b, delay, c, 1]
            d0 = math.sqrt((ax - ox) ** 2 + (ay - oy) ** 2)
            tau = min(d0 / step, lead) if step > 0 else 0.0
            ax, ay = ax + vx * tau, ay + vy * tau
    elif kind == MOTION_PATROL:
        # Toward the current point; one within reach (a step, or with a turn rate the
        # radius of the tightest turn) is reached this step: the next one is next.
        w = waypoint[b, o]
        ax, ay = waypoints[b, o, w, 0], waypoints[b, o, w, 1]
        reach = max(step, step * turn_reach)
        if math.sqrt((ax - ox) ** 2 + (ay - oy) ** 2) <= reach:
            new_waypoint[b, o] = (w + 1) % P
    nx, ny = ox, oy
    if moving:
        dx, dy = ax - ox, ay - oy
        d = math.sqrt(dx * dx + dy * dy)
        if d > 0:
            if turn < 0 and noise == 0:
                frac = min(step, d) / d
                nx, ny = ox + dx * frac, oy + dy * frac
            else:
                ux, uy = dx / d, dy / d
                if noise > 0:  # turn the heading by a normal angle
                    eps = noise * _normal(seed, problem, t, STREAM_OBSTACLE_HEADING, o, 0)
                    ce, se = math.cos(eps), math.sin(eps)
                    ux, uy = ux * ce - uy * se, ux * se + uy * ce
                px, py = obstacle_vel[b, o, 0], obstacle_vel[b, o, 1]
                pn = math.sqrt(px * px + py * py)  # 0 also for a subnormal displacement
                if turn >= 0 and pn > 0:
                    # More than ``turn`` from the last heading: turn by ``turn``, toward it.
                    qx, qy = px / pn, py / pn
                    if qx * ux + qy * uy < turn_cos:
                        sign = 1.0 if qx * uy - qy * ux >= 0 else -1.0
                        ux = qx * turn_cos - sign * qy * turn_sin
                        uy = sign * qx * turn_sin + qy * turn_cos
                L = min(step, d)
                nx, ny = ox + L * ux, oy + L * uy
            nx = min(max(nx, 0.0), length)
            ny = min(max(ny, 0.0), width)
    new_obstacle_pos[b, o, 0] = nx
    new_obstacle_pos[b, o, 1] = ny
    new_obstacle_vel[b, o, 0] = nx - ox
    new_obstacle_vel[b, o, 1] = ny - oy


@njit(cache=True, inline="always")
def _moved(
    x: float, y: float, ax: float, ay: float, speed: float, length: float, width: float
) -> tuple[float, float]:
    """An agent's position after action ``(ax, ay)``: clipped radially to its step length
    ``speed`` (0 once done), then to the field."""
    norm = math.sqrt(ax * ax + ay * ay)
    scale = speed / max(1.0, norm)
    return min(max(x + ax * scale, 0.0), length), min(max(y + ay * scale, 0.0), width)


@njit(cache=True, inline="always")
def _agent_events(
    b: int,
    a: int,
    x: float,
    y: float,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    target_pos: np.ndarray,
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
    dist: np.ndarray,
    in_play: np.ndarray,
    current: np.ndarray,
    O: int,
    A: int,
    M: int,
    n: int,
    observed: bool,
    target_radius: float,
    reward_mode: int,
    alpha: float,
    beta1: float,
    beta2: float,
    target_bonus: float,
    collision_penalty: float,
    progress_weight: float,
    best_d: np.ndarray,
    best_i: np.ndarray,
    after: int,
) -> tuple[float, bool, bool, float, int]:
    """The events of agent ``a`` of world ``b`` once it has moved to ``(x, y)``, the other
    entities at their new positions (``ent_pos``): fills ``dist[b, a]`` and, if
    ``observed`` and ``n`` > 0, the buffers of its ``n`` closest (a caller that reads only
    the score reward passes 0: it does not depend on them); ``after`` is the target after
    its current one in its order (-1 if none), read only by the route reward; returns
    (clearance, in collision, reached its current target, reward (NaN if not observed),
    how many closest)."""
    E = ent_pos.shape[1]
    ra = agent_radius[b, a]
    for e in range(E):
        dx, dy = x - ent_pos[b, e, 0], y - ent_pos[b, e, 1]
        dist[b, a, e] = math.sqrt(dx * dx + dy * dy)
    # Collisions with obstacles and teammates in play (validity before the step).
    gap_min = np.inf
    for e in range(O + A):
        if e >= O and (e - O == a or not in_play[e - O]):
            continue
        gap = dist[b, a, e] - (ent_radius[b, e] + ra)
        if gap < gap_min:
            gap_min = gap
    hit = in_play[a] and gap_min < 0
    # Reaching the current target (the pre-switch target also scores the reward).
    t = current[a]
    tx, ty = x - target_pos[b, t, 0], y - target_pos[b, t, 1]
    reach = target_radius + ra
    got = in_play[a] and tx * tx + ty * ty <= reach * reach
    if not observed:
        return gap_min, hit, got, np.nan, 0
    count = _select(dist, b, a, O, A, M, t, in_play, best_d, best_i, n) if n > 0 else 0
    if not in_play[a]:
        return gap_min, hit, got, 0.0, count
    d_target = math.sqrt(tx * tx + ty * ty)
    if reward_mode == REWARD_PAPER:
        total = 0.0
        for k in range(count):
            g = best_d[k] - (ent_radius[b, best_i[k]] + ra)
            total += beta1 * g if g >= 0 else beta2 * g
        return gap_min, hit, got, -alpha * d_target + total, count
    bx = agent_pos[b, a, 0] - target_pos[b, t, 0]
    by = agent_pos[b, a, 1] - target_pos[b, t, 1]
    d_before = math.sqrt(bx * bx + by * by)
    if reward_mode == REWARD_ROUTE and got:
        # Progress along the route left: reaching the target swaps the distance to it for
        # the rest of the route, whose first leg now starts at the new position.
        d_after = 0.0
        if after >= 0:
            lx = target_pos[b, after, 0] - target_pos[b, t, 0]
            ly = target_pos[b, after, 1] - target_pos[b, t, 1]
            nx, ny = x - target_pos[b, after, 0], y - target_pos[b, after, 1]
            d_after = math.sqrt(nx * nx + ny * ny) - math.sqrt(lx * lx + ly * ly)
        progress = (d_before - d_after) / agent_speed[b, a]
    else:
        progress = (d_before - d_target) / agent_speed[b, a]
    r = (
        target_bonus * (1.0 if got else 0.0)
        - collision_penalty * (1.0 if hit else 0.0)
        + progress_weight * progress
    )
    return gap_min, hit, got, r, count


@njit(cache=True, inline="always")
def _in_play_and_current(
    b: int, progress: np.ndarray, agent_targets: np.ndarray, M: int, in_play: np.ndarray, current: np.ndarray
) -> None:
    """World ``b``'s agents in play (progress below M) and their current targets (the
    last one for an agent done), from ``progress`` (B, A), into the scratch rows."""
    for a in range(progress.shape[1]):
        p = progress[b, a]
        in_play[a] = p < M
        current[a] = agent_targets[b, a, min(p, M - 1)]


@njit(cache=True, inline="always")
def _after(agent_targets: np.ndarray, b: int, a: int, p: int, reward_mode: int) -> int:
    """The target after agent ``a``'s current one (progress ``p``), for the route reward;
    -1 when there is none or the reward does not read it."""
    if reward_mode != REWARD_ROUTE or p + 1 >= agent_targets.shape[2]:
        return -1
    return agent_targets[b, a, p + 1]


@njit(cache=True)
def _step_world(
    b: int,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    agent_targets: np.ndarray,
    agent_progress: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    obstacle_chases: np.ndarray,
    target_pos: np.ndarray,
    agent_history: np.ndarray,
    obstacle_kind: np.ndarray,
    obstacle_step: np.ndarray,
    obstacle_vel: np.ndarray,
    waypoints: np.ndarray,
    waypoint: np.ndarray,
    seeds: np.ndarray,
    problems: np.ndarray,
    steps: np.ndarray,
    delay: int,
    turn: float,
    turn_cos: float,
    turn_sin: float,
    turn_reach: float,
    noise: float,
    lead: float,
    actions: np.ndarray,
    obstacle_actions: np.ndarray,
    observed: np.ndarray,
    length: float,
    width: float,
    target_radius: float,
    reward_mode: int,
    n_closest: int,
    alpha: float,
    beta1: float,
    beta2: float,
    target_bonus: float,
    collision_penalty: float,
    progress_weight: float,
    new_agent_pos: np.ndarray,
    new_obstacle_pos: np.ndarray,
    new_progress: np.ndarray,
    new_history: np.ndarray,
    new_obstacle_vel: np.ndarray,
    new_waypoint: np.ndarray,
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
    dist: np.ndarray,
    valid: np.ndarray,
    nearest: np.ndarray,
    reward: np.ndarray,
    reached: np.ndarray,
    collided: np.ndarray,
    clearance: np.ndarray,
    step_length: np.ndarray,
    in_play_out: np.ndarray,
    in_play_s: np.ndarray,
    current_s: np.ndarray,
    best_d_s: np.ndarray,
    best_i_s: np.ndarray,
) -> None:
    """World ``b`` of :func:`step_worlds`; ``turn_cos``, ``turn_sin`` and ``turn_reach``
    are ``turn``'s cosine, sine and tightest-turn radius per unit step (0 if unlimited),
    ``in_play_s`` (B, A), ``current_s`` (B, A), ``best_d_s`` and ``best_i_s`` (B, n)
    scratch rows, one per world (so that worlds can run on any thread)."""
    A = agent_radius.shape[1]
    O = obstacle_radius.shape[1]
    M = target_pos.shape[1]
    E = O + A + M
    N = n_closest
    n = min(N, E)
    in_play, current, best_d, best_i = in_play_s[b], current_s[b], best_d_s[b], best_i_s[b]
    _in_play_and_current(b, agent_progress, agent_targets, M, in_play, current)
    for a in range(A):
        in_play_out[b, a] = in_play[a]
    # Agents: radial clip, own step length, frozen once done, clipped to the field.
    for a in range(A):
        x, y = _moved(
            agent_pos[b, a, 0], agent_pos[b, a, 1], actions[b, a, 0], actions[b, a, 1],
            agent_speed[b, a] if in_play[a] else 0.0, length, width,
        )  # fmt: skip
        new_agent_pos[b, a, 0] = x
        new_agent_pos[b, a, 1] = y
        mx, my = x - agent_pos[b, a, 0], y - agent_pos[b, a, 1]
        step_length[b, a] = math.sqrt(mx * mx + my * my)
    # The agents' position history: the position before this move goes first.
    H = agent_history.shape[1]
    for a in range(A):
        for h in range(H - 1, 0, -1):
            new_history[b, h, a, 0] = agent_history[b, h - 1, a, 0]
            new_history[b, h, a, 1] = agent_history[b, h - 1, a, 1]
        new_history[b, 0, a, 0] = agent_pos[b, a, 0]
        new_history[b, 0, a, 1] = agent_pos[b, a, 1]
    # Opponents: every one aims by its motion's rule at the state before the move.
    for o in range(O):
        _move_obstacle(
            b, o, agent_pos, agent_history, in_play, obstacle_pos, obstacle_kind, obstacle_chases,
            obstacle_step, obstacle_vel, waypoints, waypoint, delay, turn, turn_cos, turn_sin,
            turn_reach, noise, lead, length, width, seeds[b], problems[b], steps[b],
            obstacle_actions, new_obstacle_pos, new_obstacle_vel, new_waypoint,
        )  # fmt: skip
    _write_entities(
        b, new_obstacle_pos, obstacle_radius, new_agent_pos, agent_radius, target_pos, target_radius,
        ent_pos, ent_radius,
    )  # fmt: skip
    any_reached = False
    for a in range(A):
        gap_min, hit, got, r, count = _agent_events(
            b, a, new_agent_pos[b, a, 0], new_agent_pos[b, a, 1], agent_pos, agent_radius, agent_speed,
            target_pos, ent_pos, ent_radius, dist, in_play, current, O, A, M, n, bool(observed[a]),
            target_radius, reward_mode, alpha, beta1, beta2, target_bonus, collision_penalty,
            progress_weight, best_d, best_i, _after(agent_targets, b, a, agent_progress[b, a], reward_mode),
        )  # fmt: skip
        clearance[b, a] = gap_min
        collided[b, a] = hit
        reached[b, a] = got
        any_reached = any_reached or got
        new_progress[b, a] = agent_progress[b, a] + (1 if got else 0)
        reward[b, a] = r
        if not observed[a]:
            nearest[b, a, 0] = -2
            continue
        for k in range(N):
            nearest[b, a, k] = best_i[k] if k < count else -1
    # Validity for the next state: the new current targets, and who is still in play.
    if any_reached:
        _in_play_and_current(b, new_progress, agent_targets, M, in_play, current)
    for a in range(A):
        _write_valid(b, a, O, A, M, in_play, current[a], valid)
        if any_reached and observed[a]:
            count = _select(dist, b, a, O, A, M, current[a], in_play, best_d, best_i, n)
            for k in range(N):
                nearest[b, a, k] = best_i[k] if k < count else -1


@njit(cache=True)
def step_worlds(*args) -> None:  # noqa: ANN002 - the arguments of _step_world after b
    """One step of every world (``SPEC.md``; :func:`sb3_robosoccer.sim.world.transition`).

    Inputs are the state's arrays, the opponents' rules (``delay`` .. ``lead``, see
    :func:`_move_obstacle`), the (B, A, 2) actions, the (B, O, 2) actions of external
    opponents (read only for those; any shape (B, O, 2) otherwise) and ``observed`` (A,), the
    agents whose rewards and next observations are wanted; outputs are written into the
    arrays after ``progress_weight``: the next positions, progress, agent position
    history, opponent velocities and patrol points, the entities of
    the next state (positions, radii, distances from the new agent positions, their
    validity for the next state, and for observed agents the N closest, -1 padded, -2
    for the rows of other agents) and the step's events (NaN rewards for agents not
    observed).
    """
    for b in range(args[0].shape[0]):
        _step_world(b, *args)


@njit(cache=True, parallel=True)
def step_worlds_parallel(*args) -> None:  # noqa: ANN002
    """:func:`step_worlds` with the worlds spread over numba's threads (``prange``): the
    same numbers, whatever the number of threads, since world ``b`` reads and writes only
    its own rows."""
    for b in prange(args[0].shape[0]):
        _step_world(b, *args)


@njit(cache=True)
def _score_first_world(
    b: int,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    agent_targets: np.ndarray,
    agent_progress: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    obstacle_chases: np.ndarray,
    target_pos: np.ndarray,
    agent_history: np.ndarray,
    obstacle_kind: np.ndarray,
    obstacle_step: np.ndarray,
    obstacle_vel: np.ndarray,
    waypoints: np.ndarray,
    waypoint: np.ndarray,
    seeds: np.ndarray,
    problems: np.ndarray,
    steps: np.ndarray,
    delay: int,
    turn: float,
    turn_cos: float,
    turn_sin: float,
    turn_reach: float,
    noise: float,
    lead: float,
    actions: np.ndarray,
    obstacle_actions: np.ndarray,
    length: float,
    width: float,
    target_radius: float,
    reward_mode: int,
    n_closest: int,
    alpha: float,
    beta1: float,
    beta2: float,
    target_bonus: float,
    collision_penalty: float,
    progress_weight: float,
    candidates: np.ndarray,
    scores: np.ndarray,
    new_agent_pos: np.ndarray,
    new_obstacle_pos: np.ndarray,
    new_obstacle_vel: np.ndarray,
    new_waypoint: np.ndarray,
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
    dist: np.ndarray,
    in_play_s: np.ndarray,
    current_s: np.ndarray,
    best_d_s: np.ndarray,
    best_i_s: np.ndarray,
) -> None:
    """World ``b`` of :func:`score_first_worlds`: the step's reward of agent 0 for each
    of its K ``candidates`` (B, K, 2), the teammates playing ``actions[b, 1:]``.

    Nothing else in a step depends on agent 0's own move: every opponent aims by its rule
    at the state before the move, and the teammates' moves are given. So the world moves
    once, and each candidate costs only agent 0's own events (:func:`_agent_events`), the
    same arithmetic as :func:`_step_world` in the same order: the same rewards as K full
    steps of copies of the world, bit for bit."""
    A = agent_radius.shape[1]
    O = obstacle_radius.shape[1]
    M = target_pos.shape[1]
    n = min(n_closest, O + A + M) if reward_mode == REWARD_PAPER else 0  # the score reward reads none
    in_play, current, best_d, best_i = in_play_s[b], current_s[b], best_d_s[b], best_i_s[b]
    _in_play_and_current(b, agent_progress, agent_targets, M, in_play, current)
    for a in range(1, A):
        new_agent_pos[b, a, 0], new_agent_pos[b, a, 1] = _moved(
            agent_pos[b, a, 0], agent_pos[b, a, 1], actions[b, a, 0], actions[b, a, 1],
            agent_speed[b, a] if in_play[a] else 0.0, length, width,
        )  # fmt: skip
    new_agent_pos[b, 0, 0] = agent_pos[b, 0, 0]  # a placeholder: agent 0's entity is never read
    new_agent_pos[b, 0, 1] = agent_pos[b, 0, 1]
    for o in range(O):
        _move_obstacle(
            b, o, agent_pos, agent_history, in_play, obstacle_pos, obstacle_kind, obstacle_chases,
            obstacle_step, obstacle_vel, waypoints, waypoint, delay, turn, turn_cos, turn_sin,
            turn_reach, noise, lead, length, width, seeds[b], problems[b], steps[b],
            obstacle_actions, new_obstacle_pos, new_obstacle_vel, new_waypoint,
        )  # fmt: skip
    _write_entities(
        b, new_obstacle_pos, obstacle_radius, new_agent_pos, agent_radius, target_pos, target_radius,
        ent_pos, ent_radius,
    )  # fmt: skip
    speed = agent_speed[b, 0] if in_play[0] else 0.0
    after = _after(agent_targets, b, 0, agent_progress[b, 0], reward_mode)
    for k in range(candidates.shape[1]):
        x, y = _moved(
            agent_pos[b, 0, 0],
            agent_pos[b, 0, 1],
            candidates[b, k, 0],
            candidates[b, k, 1],
            speed,
            length,
            width,
        )
        scores[b, k] = _agent_events(
            b, 0, x, y, agent_pos, agent_radius, agent_speed, target_pos, ent_pos, ent_radius, dist,
            in_play, current, O, A, M, n, True, target_radius, reward_mode, alpha, beta1, beta2,
            target_bonus, collision_penalty, progress_weight, best_d, best_i, after,
        )[3]  # fmt: skip


@njit(cache=True)
def score_first_worlds(*args) -> None:  # noqa: ANN002 - the arguments of _score_first_world after b
    """Agent 0's one-step rewards of K candidate actions in every world, nothing
    committed (:func:`sb3_robosoccer.sim.world.score_first_agent`)."""
    for b in range(args[0].shape[0]):
        _score_first_world(b, *args)


@njit(cache=True, parallel=True)
def score_first_worlds_parallel(*args) -> None:  # noqa: ANN002
    """:func:`score_first_worlds` over numba's threads: the same numbers."""
    for b in prange(args[0].shape[0]):
        _score_first_world(b, *args)


@njit(cache=True, inline="always")
def _toward(x: float, y: float, tx: float, ty: float) -> tuple[float, float]:
    """The unit vector from ``(x, y)`` to ``(tx, ty)``, zero there: the straight line's
    action (:func:`sb3_robosoccer.sim.baselines.baseline_actions`, the same arithmetic)."""
    vx, vy = tx - x, ty - y
    norm = math.sqrt(vx * vx + vy * vy)
    return (vx / norm, vy / norm) if norm > 0 else (0.0, 0.0)


#: ``score_branches_worlds``' continuations after the held steps: the candidate again, or
#: straight at agent 0's current target (:func:`sb3_robosoccer.envs.core.score_controlled`).
CONTINUE_HOLD = 0
CONTINUE_BASELINE = 1


@njit(cache=True, inline="always")
def _reached(
    b: int, a: int, x: float, y: float, agent_radius: np.ndarray, target_pos: np.ndarray,
    in_play: np.ndarray, current: np.ndarray, target_radius: float,
) -> bool:  # fmt: skip
    """Whether agent ``a`` of world ``b``, moved to ``(x, y)``, reaches its current target:
    the arithmetic of :func:`_agent_events`, without the rest of its events."""
    t = current[a]
    tx, ty = x - target_pos[b, t, 0], y - target_pos[b, t, 1]
    reach = target_radius + agent_radius[b, a]
    return in_play[a] and tx * tx + ty * ty <= reach * reach


@njit(cache=True, inline="always")
def _roll_fits(
    b: int,
    agent_pos: np.ndarray,
    agent_progress: np.ndarray,
    agent_history: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_vel: np.ndarray,
    waypoint: np.ndarray,
    M: int,
    r_pos: np.ndarray,
    r_prog: np.ndarray,
    r_opos: np.ndarray,
    r_ovel: np.ndarray,
    r_wp: np.ndarray,
    r_hist: np.ndarray,
    r_in: np.ndarray,
) -> bool:
    """Whether world ``b``'s state is its kept roll's state after the roll's first step
    in all that the roll does not take from agent 0: the teammates (position, progress,
    history), the opponents (position, velocity, patrol point) and whether agent 0 is in
    play (its chasers stand still once it is done)."""
    A, O, H = agent_pos.shape[1], obstacle_pos.shape[1], agent_history.shape[1]
    if (agent_progress[b, 0] < M) != r_in[b]:
        return False
    for a in range(1, A):
        if agent_progress[b, a] != r_prog[b, 0, a]:
            return False
        for c in range(2):
            if agent_pos[b, a, c] != r_pos[b, 0, a, c]:
                return False
            for h in range(H):
                if agent_history[b, h, a, c] != r_hist[b, h, a, c]:
                    return False
    for o in range(O):
        if waypoint[b, o] != r_wp[b, 0, o]:
            return False
        for c in range(2):
            if obstacle_pos[b, o, c] != r_opos[b, 0, o, c] or obstacle_vel[b, o, c] != r_ovel[b, 0, o, c]:
                return False
    return True


@njit(cache=True)
def _score_branches_world(
    b: int,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    agent_targets: np.ndarray,
    agent_progress: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    obstacle_chases: np.ndarray,
    target_pos: np.ndarray,
    agent_history: np.ndarray,
    obstacle_kind: np.ndarray,
    obstacle_step: np.ndarray,
    obstacle_vel: np.ndarray,
    waypoints: np.ndarray,
    waypoint: np.ndarray,
    seeds: np.ndarray,
    problems: np.ndarray,
    steps: np.ndarray,
    delay: int,
    turn: float,
    turn_cos: float,
    turn_sin: float,
    turn_reach: float,
    noise: float,
    lead: float,
    length: float,
    width: float,
    target_radius: float,
    reward_mode: int,
    n_closest: int,
    alpha: float,
    beta1: float,
    beta2: float,
    target_bonus: float,
    collision_penalty: float,
    progress_weight: float,
    candidates: np.ndarray,
    horizon: int,
    hold: int,
    continuation: int,
    gamma: float,
    max_steps: int,
    scores: np.ndarray,
    keep: bool,
    r_t: np.ndarray,
    r_seed: np.ndarray,
    r_problem: np.ndarray,
    r_in: np.ndarray,
    r_hist: np.ndarray,
    r_pos: np.ndarray,
    r_prog: np.ndarray,
    r_opos: np.ndarray,
    r_ovel: np.ndarray,
    r_wp: np.ndarray,
    r_done: np.ndarray,
) -> None:
    """World ``b`` of :func:`score_branches_worlds`: agent 0's discounted returns over
    ``horizon`` steps of K branches, branch ``k`` playing ``candidates[b, k]`` for ``hold``
    steps and then ``continuation``, its teammates straight at their targets.

    Nothing a teammate, a patrol or an opponent chasing a teammate does depends on agent
    0: those roll once, shared by every branch (the one-world arrays below, ``b`` = 0 in
    the helpers). A branch carries only agent 0 (position, history, progress) and the
    opponents chasing it, which aim at its own history (up to step ``delay`` they aim
    where it was before the branch, and the shared roll moves them); its reward is agent
    0's events (:func:`_agent_events`) against the shared entities with its chasers in place. The
    arithmetic is that of :func:`_step_world`, in the same order: the same returns as h
    steps of a copy of the world per branch, bit for bit. A branch stops counting once
    its episode ends (every agent done, or ``max_steps``).

    With ``keep`` the roll is kept for the next call: the state after each of its steps
    0 to R = ``r_pos.shape[1] - 1`` = min(horizon - 1, delay) (``r_*[b, i]``: the
    teammates' positions and progress, the opponents' positions, velocities and patrol
    points, whether the teammates are done), the history after step 0, whether agent 0
    was in play, and the step ``r_t[b]`` it was made at. A call one step later that finds
    the world in the kept roll's state after its step 0 (:func:`_roll_fits`) takes the
    kept steps 1 to R as its own steps 0 to R - 1 (agent 0's chasers aim where it was
    ``delay`` steps before, which those steps have not passed) and rolls the rest: the
    same numbers as a fresh roll."""
    A = agent_radius.shape[1]
    O = obstacle_radius.shape[1]
    M = target_pos.shape[1]
    E = O + A + M
    H = agent_history.shape[1]
    K = candidates.shape[1]
    R = r_pos.shape[1] - 1
    n = min(n_closest, E)
    n_select = n if reward_mode == REWARD_PAPER else 0  # the score reward reads no selection
    radius, speed, targets = agent_radius[b : b + 1], agent_speed[b : b + 1], target_pos[b : b + 1]
    assigned = agent_targets[b : b + 1]
    kind, chases, ostep = obstacle_kind[b : b + 1], obstacle_chases[b : b + 1], obstacle_step[b : b + 1]
    oradius, wps = obstacle_radius[b : b + 1], waypoints[b : b + 1]
    no_actions = np.zeros((1, O, 2))  # read only for external opponents, which have no branches here
    # The kept roll's steps that hold (``start`` of them).
    start = 0
    same = keep and r_t[b] >= 0 and r_t[b] + 1 == steps[b]
    if same and r_seed[b] == seeds[b] and r_problem[b] == problems[b]:
        if _roll_fits(b, agent_pos, agent_progress, agent_history, obstacle_pos, obstacle_vel, waypoint, M,
                      r_pos, r_prog, r_opos, r_ovel, r_wp, r_hist, r_in):  # fmt: skip
            start = R
    # The shared roll.
    pos, new_pos = agent_pos[b : b + 1].copy(), np.empty((1, A, 2))
    hist, new_hist = agent_history[b : b + 1].copy(), np.empty((1, H, A, 2))
    prog = agent_progress[b : b + 1].copy()
    opos, new_opos = obstacle_pos[b : b + 1].copy(), np.empty((1, O, 2))
    ovel, new_ovel = obstacle_vel[b : b + 1].copy(), np.empty((1, O, 2))
    wp, new_wp = waypoint[b : b + 1].copy(), np.empty((1, O), dtype=np.int64)
    ent_pos, ent_radius, dist = np.empty((1, E, 2)), np.empty((1, E)), np.empty((1, A, E))
    in_play, current = np.empty(A, dtype=np.bool_), np.empty(A, dtype=np.int64)
    best_d, best_i = np.empty(max(n, 1)), np.empty(max(n, 1), dtype=np.int64)
    got_mates = np.zeros(A, dtype=np.bool_)
    if keep:
        r_t[b], r_seed[b], r_problem[b] = steps[b], seeds[b], problems[b]
        r_in[b] = agent_progress[b, 0] < M
    # The opponents chasing agent 0, and the branches.
    mine = np.zeros(O, dtype=np.bool_)
    for o in range(O):
        mine[o] = (kind[0, o] == MOTION_CHASE or kind[0, o] == MOTION_INTERCEPT) and chases[0, o] == 0
    own = np.nonzero(mine)[0]
    c_pos, c_hist = np.empty((K, 2)), np.empty((K, H, 2))
    c_prog = np.full(K, agent_progress[b, 0])
    c_opos, c_ovel = np.empty((K, own.size, 2)), np.empty((K, own.size, 2))
    parted = np.zeros(K, dtype=np.bool_)  # a branch whose chasers left the shared roll's
    for k in range(K):
        c_pos[k, 0], c_pos[k, 1] = agent_pos[b, 0, 0], agent_pos[b, 0, 1]
        for h in range(H):
            c_hist[k, h, 0], c_hist[k, h, 1] = agent_history[b, h, 0, 0], agent_history[b, h, 0, 1]
    total, live = np.zeros(K), np.ones(K, dtype=np.bool_)
    # One branch's view: agent 0's state before the move, its chasers, its entities.
    l_pos, l_hist = pos.copy(), hist.copy()
    l_in, l_cur = np.empty(A, dtype=np.bool_), np.empty(A, dtype=np.int64)
    l_opos, l_ovel = opos.copy(), ovel.copy()
    l_nopos, l_novel, l_nwp = np.empty((1, O, 2)), np.empty((1, O, 2)), np.empty((1, O), dtype=np.int64)
    discount = 1.0
    for i in range(horizon):
        t = steps[b] + i
        _in_play_and_current(0, prog, assigned, M, in_play, current)
        # Teammates: straight at their current targets (baselines.baseline_actions).
        new_pos[0, 0, 0], new_pos[0, 0, 1] = pos[0, 0, 0], pos[0, 0, 1]  # agent 0: in the branches
        for a in range(A):
            for h in range(H - 1, 0, -1):
                new_hist[0, h, a, 0] = hist[0, h - 1, a, 0]
                new_hist[0, h, a, 1] = hist[0, h - 1, a, 1]
            new_hist[0, 0, a, 0] = pos[0, a, 0]
            new_hist[0, 0, a, 1] = pos[0, a, 1]
        if i < start:  # the kept roll's step i + 1
            for a in range(1, A):
                new_pos[0, a, 0], new_pos[0, a, 1] = r_pos[b, i + 1, a, 0], r_pos[b, i + 1, a, 1]
                got_mates[a] = r_prog[b, i + 1, a] > prog[0, a]
            for o in range(O):
                new_opos[0, o, 0], new_opos[0, o, 1] = r_opos[b, i + 1, o, 0], r_opos[b, i + 1, o, 1]
                new_ovel[0, o, 0], new_ovel[0, o, 1] = r_ovel[b, i + 1, o, 0], r_ovel[b, i + 1, o, 1]
                new_wp[0, o] = r_wp[b, i + 1, o]
            mates_done = r_done[b, i + 1]
        else:
            for a in range(1, A):
                tx, ty = targets[0, current[a], 0], targets[0, current[a], 1]
                ux, uy = _toward(pos[0, a, 0], pos[0, a, 1], tx, ty)
                new_pos[0, a, 0], new_pos[0, a, 1] = _moved(
                    pos[0, a, 0], pos[0, a, 1], ux, uy, speed[0, a] if in_play[a] else 0.0, length, width
                )
            for o in range(O):  # agent 0's chasers too: the branches' own until they part (below)
                _move_obstacle(
                    0, o, pos, hist, in_play, opos, kind, chases, ostep, ovel, wps, wp, delay, turn,
                    turn_cos, turn_sin, turn_reach, noise, lead, length, width, seeds[b], problems[b], t,
                    no_actions, new_opos, new_ovel, new_wp,
                )  # fmt: skip
            mates_done = True
            for a in range(1, A):
                got_mates[a] = _reached(
                    0, a, new_pos[0, a, 0], new_pos[0, a, 1], radius, targets, in_play, current, target_radius
                )
                mates_done = mates_done and prog[0, a] + (1 if got_mates[a] else 0) >= M
        _write_entities(0, new_opos, oradius, new_pos, radius, targets, target_radius, ent_pos, ent_radius)
        if keep and i <= R:  # kept for the next call
            for a in range(A):
                r_pos[b, i, a, 0], r_pos[b, i, a, 1] = new_pos[0, a, 0], new_pos[0, a, 1]
                r_prog[b, i, a] = prog[0, a] + (1 if a > 0 and got_mates[a] else 0)
            for o in range(O):
                r_opos[b, i, o, 0], r_opos[b, i, o, 1] = new_opos[0, o, 0], new_opos[0, o, 1]
                r_ovel[b, i, o, 0], r_ovel[b, i, o, 1] = new_ovel[0, o, 0], new_ovel[0, o, 1]
                r_wp[b, i, o] = new_wp[0, o]
            r_done[b, i] = mates_done
            if i == 0:
                r_hist[b] = new_hist[0]
        truncated = t + 1 >= max_steps
        # Each branch: agent 0's move, its chasers', its events. Up to step ``delay`` its
        # chasers aim where agent 0 was before the branch: they are the shared roll's (whose
        # agent 0 stays where the branch began); after it, the branch moves them itself. (Once
        # agent 0 is done in a branch its chasers stop, but its reward is 0 whatever they do.)
        for a in range(A):
            l_in[a], l_cur[a] = in_play[a], current[a]
        for k in range(K):
            if not live[k]:
                continue
            p0 = c_prog[k]
            l_in[0] = p0 < M
            l_cur[0] = assigned[0, 0, min(p0, M - 1)]
            after = _after(agent_targets, b, 0, p0, reward_mode)
            x0, y0 = c_pos[k, 0], c_pos[k, 1]
            if i < hold or continuation == CONTINUE_HOLD:
                ux, uy = candidates[b, k, 0], candidates[b, k, 1]
            else:
                ux, uy = _toward(x0, y0, targets[0, l_cur[0], 0], targets[0, l_cur[0], 1])
            x, y = _moved(x0, y0, ux, uy, speed[0, 0] if l_in[0] else 0.0, length, width)
            l_pos[0, 0, 0], l_pos[0, 0, 1] = x0, y0
            if not parted[k] and i > delay:
                parted[k] = True
                for j in range(own.size):
                    o = own[j]
                    c_opos[k, j, 0], c_opos[k, j, 1] = opos[0, o, 0], opos[0, o, 1]
                    c_ovel[k, j, 0], c_ovel[k, j, 1] = ovel[0, o, 0], ovel[0, o, 1]
            if parted[k]:
                for h in range(H):
                    l_hist[0, h, 0, 0], l_hist[0, h, 0, 1] = c_hist[k, h, 0], c_hist[k, h, 1]
                for j in range(own.size):
                    o = own[j]
                    l_opos[0, o, 0], l_opos[0, o, 1] = c_opos[k, j, 0], c_opos[k, j, 1]
                    l_ovel[0, o, 0], l_ovel[0, o, 1] = c_ovel[k, j, 0], c_ovel[k, j, 1]
                    _move_obstacle(
                        0, o, l_pos, l_hist, l_in, l_opos, kind, chases, ostep, l_ovel, wps, wp, delay,
                        turn, turn_cos, turn_sin, turn_reach, noise, lead, length, width, seeds[b],
                        problems[b], t, no_actions, l_nopos, l_novel, l_nwp,
                    )  # fmt: skip
                    ent_pos[0, o, 0], ent_pos[0, o, 1] = l_nopos[0, o, 0], l_nopos[0, o, 1]
                    c_opos[k, j, 0], c_opos[k, j, 1] = l_nopos[0, o, 0], l_nopos[0, o, 1]
                    c_ovel[k, j, 0], c_ovel[k, j, 1] = l_novel[0, o, 0], l_novel[0, o, 1]
            _, _, got, r, _ = _agent_events(
                0, 0, x, y, l_pos, radius, speed, targets, ent_pos, ent_radius, dist, l_in, l_cur, O, A, M,
                n_select, True, target_radius, reward_mode, alpha, beta1, beta2, target_bonus,
                collision_penalty, progress_weight, best_d, best_i, after,
            )  # fmt: skip
            if parted[k]:  # the shared chasers back, for the next branch
                for j in range(own.size):
                    o = own[j]
                    ent_pos[0, o, 0], ent_pos[0, o, 1] = new_opos[0, o, 0], new_opos[0, o, 1]
            total[k] += discount * r
            for h in range(H - 1, 0, -1):
                c_hist[k, h, 0], c_hist[k, h, 1] = c_hist[k, h - 1, 0], c_hist[k, h - 1, 1]
            c_hist[k, 0, 0], c_hist[k, 0, 1] = x0, y0
            c_pos[k, 0], c_pos[k, 1] = x, y
            if got:
                c_prog[k] = p0 + 1
            if (mates_done and c_prog[k] >= M) or truncated:
                live[k] = False
        # The shared roll moves on.
        pos, new_pos = new_pos, pos
        hist, new_hist = new_hist, hist
        opos, new_opos = new_opos, opos
        ovel, new_ovel = new_ovel, ovel
        wp, new_wp = new_wp, wp
        for a in range(1, A):
            if got_mates[a]:
                prog[0, a] += 1
        discount *= gamma
    for k in range(K):
        scores[b, k] = total[k]


@njit(cache=True)
def score_branches_worlds(*args) -> None:  # noqa: ANN002 - the arguments of _score_branches_world after b
    """Agent 0's h-step returns of K branches in every world, nothing committed
    (:func:`sb3_robosoccer.sim.world.score_branches`)."""
    for b in range(args[0].shape[0]):
        _score_branches_world(b, *args)


@njit(cache=True, parallel=True)
def score_branches_worlds_parallel(*args) -> None:  # noqa: ANN002
    """:func:`score_branches_worlds` over numba's threads: the same numbers."""
    for b in prange(args[0].shape[0]):
        _score_branches_world(b, *args)


@njit(cache=True, inline="always")
def _seen(d: float, sensing: float, dropout: float, seed: int, problem: int, t: int, a: int, e: int) -> bool:
    """Whether agent ``a`` sees entity ``e`` at centre distance ``d`` in step ``t``: within
    the sensing radius (``sensing`` < 0: everywhere) and not dropped (probability
    ``dropout``, keyed by the episode, the step, the agent and the entity)."""
    if sensing >= 0 and d > sensing:
        return False
    return dropout <= 0 or _uniform(seed, problem, t, STREAM_OBS_DROPOUT, a, e) >= dropout


@njit(cache=True, inline="always")
def _own_entities(
    o: np.ndarray,
    b: int,
    a: int,
    x: float,
    y: float,
    ra: float,
    agent_speed: np.ndarray,
    ent_pos: np.ndarray,
    ent_vel: np.ndarray,
    O: int,
    A: int,
    current_idx: np.ndarray,
    next_idx: np.ndarray,
    s: float,
    vscale: float,
) -> None:
    """``entities`` mode's own features of agent ``a`` into ``o[2:13]`` (``o[:2]``, its
    centred position, is written by the caller): step length, radius, velocity, then the
    current and the next target, each relative with its distance, and whether there is a
    next one."""
    o[2] = agent_speed[b, a] * s
    o[3] = ra * s
    o[4] = ent_vel[b, O + a, 0] * vscale
    o[5] = ent_vel[b, O + a, 1] * vscale
    t = O + A + current_idx[b, a]
    rx, ry = ent_pos[b, t, 0] - x, ent_pos[b, t, 1] - y
    o[6] = rx * s
    o[7] = ry * s
    o[8] = math.hypot(rx, ry) * s
    if next_idx[b, a] >= 0:
        t = O + A + next_idx[b, a]
        rx, ry = ent_pos[b, t, 0] - x, ent_pos[b, t, 1] - y
        o[9] = rx * s
        o[10] = ry * s
        o[11] = math.hypot(rx, ry) * s
        o[12] = 1.0
    else:
        o[9] = o[10] = o[11] = o[12] = 0.0


@njit(cache=True)
def _observe_world(
    b: int,
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
    dist: np.ndarray,
    valid: np.ndarray,
    nearest: np.ndarray,
    rows: np.ndarray,
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    target: np.ndarray,
    mode: int,
    n_closest: int,
    s: float,
    cx: float,
    cy: float,
    diag: float,
    sensing: float,
    noise_std: float,
    dropout: float,
    seeds: np.ndarray,
    problems: np.ndarray,
    steps: np.ndarray,
    ent_vel: np.ndarray,
    n_obstacles: int,
    current_idx: np.ndarray,
    next_idx: np.ndarray,
    vscale: float,
    out: np.ndarray,
    best_i_s: np.ndarray,
    best_d_s: np.ndarray,
) -> None:
    """World ``b`` of :func:`observe_worlds`; ``best_i_s`` and ``best_d_s`` (B, N) are
    scratch rows, one per world. ``entities`` mode also reads ``ent_vel`` (B, E, 2), the
    entities' last displacements, ``n_obstacles`` and the agents' current and next
    target indices (B, A; -1: none), and scales velocities by ``vscale``."""
    E = dist.shape[2]
    N = n_closest
    n = min(N, E)
    best_i, best_d = best_i_s[b], best_d_s[b]
    own = 4 if mode == OBS_PAPER else 7 if mode == OBS_RELATIVE else ENTITY_OWN
    width = 4 if mode == OBS_PAPER else 5 if mode == OBS_RELATIVE else ENTITY_SLOT
    partial = sensing >= 0 or noise_std > 0 or dropout > 0
    O = n_obstacles
    A = agent_pos.shape[1]
    for r in range(rows.shape[0]):
        a = rows[r]
        if mode == OBS_ENTITIES:  # every entity, its current target included, closest first
            count = 0
            current = O + A + current_idx[b, a]
            for e in range(E):
                if not (valid[b, a, e] or e == current):
                    continue
                if partial and not _seen(
                    dist[b, a, e], sensing, dropout, seeds[b], problems[b], steps[b], a, e
                ):
                    continue
                count = _insert(best_d, best_i, count, n, dist[b, a, e], e)
        elif partial:
            count = 0
            for e in range(E):
                seen = _seen(dist[b, a, e], sensing, dropout, seeds[b], problems[b], steps[b], a, e)
                if valid[b, a, e] and seen:
                    count = _insert(best_d, best_i, count, n, dist[b, a, e], e)
        elif nearest[b, a, 0] == -2:
            count = 0
            for e in range(E):
                if valid[b, a, e]:
                    count = _insert(best_d, best_i, count, n, dist[b, a, e], e)
        else:
            count = 0
            while count < N and nearest[b, a, count] >= 0:
                best_i[count] = nearest[b, a, count]
                count += 1
        x, y = agent_pos[b, a, 0], agent_pos[b, a, 1]
        ra = agent_radius[b, a]
        o = out[b, r]
        o[0] = (x - cx) * s
        o[1] = (y - cy) * s
        if mode == OBS_PAPER:
            o[2] = (target[b, a, 0] - cx) * s
            o[3] = (target[b, a, 1] - cy) * s
        elif mode == OBS_ENTITIES:
            _own_entities(
                o, b, a, x, y, ra, agent_speed, ent_pos, ent_vel, O, A, current_idx, next_idx, s, vscale
            )
        else:
            rx, ry = target[b, a, 0] - x, target[b, a, 1] - y
            o[2] = rx * s
            o[3] = ry * s
            o[4] = math.hypot(rx, ry) * s
            o[5] = ra * s
            o[6] = agent_speed[b, a] * s
        for k in range(N):
            base = own + width * k
            if k < count:
                e = best_i[k]
                px, py, re, d = ent_pos[b, e, 0], ent_pos[b, e, 1], ent_radius[b, e], dist[b, a, e]
                if noise_std > 0:
                    key = a * E + e
                    px += noise_std * _normal(seeds[b], problems[b], steps[b], STREAM_OBS_NOISE, key, 0)
                    py += noise_std * _normal(seeds[b], problems[b], steps[b], STREAM_OBS_NOISE, key, 1)
                    px = min(max(px, 0.0), 2.0 * cx)  # a sensor knows the field
                    py = min(max(py, 0.0), 2.0 * cy)
                    d = math.sqrt((px - x) ** 2 + (py - y) ** 2)
                if mode == OBS_PAPER:
                    o[base] = (px - cx) * s
                    o[base + 1] = (py - cy) * s
                    o[base + 2] = re * s
                    o[base + 3] = d * s
                elif mode == OBS_ENTITIES:
                    o[base] = (px - x) * s
                    o[base + 1] = (py - y) * s
                    o[base + 2] = d * s
                    o[base + 3] = (d - re - ra) * s
                    o[base + 4] = re * s
                    o[base + 5] = ent_vel[b, e, 0] * vscale
                    o[base + 6] = ent_vel[b, e, 1] * vscale
                    m = e - O - A
                    kind = (
                        0
                        if e < O
                        else 1
                        if e < O + A
                        else 2
                        if m == current_idx[b, a]
                        else 3
                        if m == next_idx[b, a]
                        else 4
                    )
                    for f in range(5):
                        o[base + 7 + f] = 1.0 if f == kind else 0.0
                    o[base + 12] = 1.0
                else:
                    o[base] = (px - x) * s
                    o[base + 1] = (py - y) * s
                    o[base + 2] = re * s
                    o[base + 3] = (d - re - ra) * s
                    o[base + 4] = 1.0
            else:
                for f in range(width):
                    o[base + f] = 0.0
                o[base + 3] = diag
                if mode == OBS_ENTITIES:
                    o[base + 2] = diag


@njit(cache=True)
def observe_worlds(*args) -> None:  # noqa: ANN002 - the arguments of _observe_world after b
    """Observations (``sb3_robosoccer.sim.observation``) of the agents ``rows`` of every world.

    Partial observability (``sensing`` >= 0 metres, ``noise_std`` > 0 or ``dropout`` > 0):
    the N slots are selected here among the entities seen (within ``sensing`` and not
    dropped this step, :func:`_seen`), and each one's position is reported with seeded
    Gaussian noise (:func:`_uniform`'s keys: the world's seed, problem and step, the
    agent, the entity).

    :param nearest: (B, A, N) the N closest valid entities where known (-1 padded), -2
        in the first slot of rows to select here from ``dist`` and ``valid`` (B, A, E)
    :param agent_pos: (B, A, 2) all agents (and their radii, speeds, current target
        centres ``target``)
    :param out: (B, len(rows), D) float32, written
    """
    for b in range(args[0].shape[0]):
        _observe_world(b, *args)


@njit(cache=True, parallel=True)
def observe_worlds_parallel(*args) -> None:  # noqa: ANN002
    """:func:`observe_worlds` with the worlds spread over numba's threads."""
    for b in prange(args[0].shape[0]):
        _observe_world(b, *args)


@njit(cache=True)
def lookahead_gaps(
    pos: np.ndarray,
    vel: np.ndarray,
    radius: np.ndarray,
    mask: np.ndarray,
    step: np.ndarray,
    steps: int,
    target: np.ndarray,
    speed: np.ndarray,
    hold: int = 0,
) -> np.ndarray:
    """Every move's least predicted gap to every entity over ``steps`` steps of the move
    (the heading policy's ``lookahead`` inputs, :mod:`sb3_robosoccer.policies.choice`).

    ``pos`` (n, S, 2) the entities relative to the agent, ``vel`` (n, S, 2) their
    displacements per step, ``radius`` (n, S) their radii plus the agent's, ``mask``
    (n, S) which slots hold an entity (the others get 0), ``step`` (n, K, 2) the agent's
    displacement per step of every move. The move is held for ``hold`` steps (0: all
    ``steps``), then the agent steps ``speed`` (n,) straight at ``target`` (n, 2, relative
    to it like ``pos``), as a branch of the learner's continues. Returns (n, S, 2 K)
    float32: the least gap at the end of steps 1 to ``steps`` with the entity at constant
    velocity (the first K), then with the entity chasing the agent (the last K): each
    step it moves ``min(|v|, d)`` toward where the agent is at the step's start, ``d``
    the distance to it, the chase rule of :func:`_move_obstacle`.
    """
    n, S = radius.shape
    K = step.shape[1]
    held = steps if hold <= 0 else min(hold, steps)
    out = np.zeros((n, S, 2 * K), dtype=np.float32)
    path = np.empty((steps + 1, 2))  # the agent's positions after 0 to ``steps`` steps of a move
    for i in range(n):
        tx, ty, v = np.float64(target[i, 0]), np.float64(target[i, 1]), np.float64(speed[i])
        for k in range(K):
            ux, uy = np.float64(step[i, k, 0]), np.float64(step[i, k, 1])
            ax, ay = 0.0, 0.0
            path[0, 0], path[0, 1] = 0.0, 0.0
            for j in range(1, steps + 1):
                if j > held:
                    ux, uy = _toward(ax, ay, tx, ty)
                    ux, uy = ux * v, uy * v
                ax, ay = ax + ux, ay + uy
                path[j, 0], path[j, 1] = ax, ay
            for s in range(S):
                if not mask[i, s]:
                    continue
                px, py = np.float64(pos[i, s, 0]), np.float64(pos[i, s, 1])
                vx, vy = np.float64(vel[i, s, 0]), np.float64(vel[i, s, 1])
                chase = math.sqrt(vx * vx + vy * vy)
                cx, cy = px, py
                least_cv, least_chase = np.inf, np.inf  # squared distances: one root at the end
                for j in range(1, steps + 1):
                    ox, oy = path[j - 1, 0] - cx, path[j - 1, 1] - cy
                    d = math.sqrt(ox * ox + oy * oy)
                    if d > 0:
                        f = min(chase, d) / d
                        cx, cy = cx + ox * f, cy + oy * f
                    ax, ay = path[j, 0], path[j, 1]
                    gx, gy = ax - (px + j * vx), ay - (py + j * vy)
                    least_cv = min(least_cv, gx * gx + gy * gy)
                    hx, hy = ax - cx, ay - cy
                    least_chase = min(least_chase, hx * hx + hy * hy)
                r = np.float64(radius[i, s])
                out[i, s, k] = math.sqrt(least_cv) - r
                out[i, s, K + k] = math.sqrt(least_chase) - r
    return out


@njit(cache=True)
def entities_worlds(
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_targets: np.ndarray,
    agent_progress: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    target_pos: np.ndarray,
    target_radius: float,
    ent_pos: np.ndarray,
    ent_radius: np.ndarray,
    dist: np.ndarray,
    valid: np.ndarray,
) -> None:
    """The obstacle entities of every agent (:func:`sb3_robosoccer.sim.world.entity_distances`)."""
    B, A = agent_radius.shape
    O = obstacle_radius.shape[1]
    M = target_pos.shape[1]
    E = O + A + M
    in_play = np.empty(A, dtype=np.bool_)
    for b in range(B):
        for a in range(A):
            in_play[a] = agent_progress[b, a] < M
        _write_entities(
            b, obstacle_pos, obstacle_radius, agent_pos, agent_radius, target_pos, target_radius,
            ent_pos, ent_radius,
        )  # fmt: skip
        for a in range(A):
            x, y = agent_pos[b, a, 0], agent_pos[b, a, 1]
            for e in range(E):
                dx, dy = x - ent_pos[b, e, 0], y - ent_pos[b, e, 1]
                dist[b, a, e] = math.sqrt(dx * dx + dy * dy)
            _write_valid(b, a, O, A, M, in_play, agent_targets[b, a, min(agent_progress[b, a], M - 1)], valid)


@njit(cache=True)
def place_discs(
    pool: np.ndarray,
    low: np.ndarray,
    span: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    n_fixed: int,
    n_targets: int,
    max_blocks: int,
) -> tuple[int, int]:
    """Rejection-sample the targets, then the agents, into ``centres`` (problem generation).

    ``centres`` (O + M + A, 2) holds the O = ``n_fixed`` obstacles first; ``radii`` the
    radii of all the discs in that order (targets, then agents). Disc ``i`` takes blocks
    of candidates ``low + span * u`` from ``pool`` (K, block, 2) of U[0, 1) numbers, in
    order, and keeps the first one clear of every disc before it: ``|p - c| >= r_i +
    r_c``, and strictly ``>`` for an agent and a target.

    :return: (status, blocks used): status -1 when every disc is placed, the index of a
        disc that found no place in ``max_blocks`` blocks, or -2 when the pool ran out
    """
    O, M = n_fixed, n_targets
    used = 0
    for i in range(O, centres.shape[0]):
        agent = i >= O + M
        placed = False
        for _ in range(max_blocks):
            if used == pool.shape[0]:
                return -2, used
            cand = pool[used]
            used += 1
            for k in range(cand.shape[0]):
                x = low[0] + span[0] * cand[k, 0]
                y = low[1] + span[1] * cand[k, 1]
                ok = True
                for c in range(i):
                    dx, dy = x - centres[c, 0], y - centres[c, 1]
                    d = math.sqrt(dx * dx + dy * dy)
                    need = radii[i] + radii[c]
                    if d < need or (agent and O <= c < O + M and d == need):
                        ok = False
                        break
                if ok:
                    centres[i, 0] = x
                    centres[i, 1] = y
                    placed = True
                    break
            if placed:
                break
        if not placed:
            return i, used
    return -1, used
