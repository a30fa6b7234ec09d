"""The world's inner loops, compiled with numba: one pass over every agent of every world.

:func:`sb3_robosoccer.world.transition` and :func:`sb3_robosoccer.observation.observe`
hand their arrays to these kernels. A kernel walks the worlds and, inside each world,
the agents and their obstacle entities, once: move, chase, entity distances, collisions,
reaching, reward, the next state's entity validity and, for the observed agents, the N
closest entities in :func:`step_worlds`; the observation features (and the selection
where the step did not make it) in :func:`observe_worlds`; the entities of a fresh state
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

Compiled functions are cached on disk (numba's ``cache=True``, next to this file, or in
``NUMBA_CACHE_DIR``): the first call after an install compiles them (about 10 s here,
once).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "OBS_PAPER",
    "OBS_RELATIVE",
    "REWARD_PAPER",
    "REWARD_SCORE",
    "entities_worlds",
    "observe_worlds",
    "place_discs",
    "step_worlds",
]

REWARD_PAPER = 0
REWARD_SCORE = 1
OBS_PAPER = 0
OBS_RELATIVE = 1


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
    target), the rule of :func:`sb3_robosoccer.world.entity_distances`. Returns how many.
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
    targets but its ``current`` one (:func:`sb3_robosoccer.world.entity_distances`)."""
    for o in range(O):
        valid[b, a, o] = True
    for j in range(A):
        valid[b, a, O + j] = in_play[j] and j != a
    for m in range(M):
        valid[b, a, O + A + m] = m != current


@njit(cache=True)
def step_worlds(
    agent_pos: np.ndarray,
    agent_radius: np.ndarray,
    agent_speed: np.ndarray,
    agent_targets: np.ndarray,
    agent_progress: np.ndarray,
    obstacle_pos: np.ndarray,
    obstacle_radius: np.ndarray,
    obstacle_chases: np.ndarray,
    target_pos: np.ndarray,
    actions: np.ndarray,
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
) -> None:
    """One step of every world (``SPEC.md``; :func:`sb3_robosoccer.world.transition`).

    Inputs are the state's arrays, the (B, A, 2) actions and ``observed`` (A,), the
    agents whose rewards and next observations are wanted; outputs are written into the
    arrays after ``progress_weight``: the next positions and progress, the entities of
    the next state (positions, radii, distances from the new agent positions, their
    validity for the next state, and for observed agents the N closest, -1 padded, -2
    for the rows of other agents) and the step's events (NaN rewards for agents not
    observed).
    """
    B, A = agent_radius.shape
    O = obstacle_radius.shape[1]
    M = target_pos.shape[1]
    E = O + A + M
    N = n_closest
    n = min(N, E)
    in_play = np.empty(A, dtype=np.bool_)
    current = np.empty(A, dtype=np.int64)
    best_d = np.empty(n)
    best_i = np.empty(n, dtype=np.int64)
    nan, inf = np.nan, np.inf
    for b in range(B):
        for a in range(A):
            p = agent_progress[b, a]
            in_play[a] = p < M
            current[a] = agent_targets[b, a, min(p, M - 1)]
            in_play_out[b, a] = in_play[a]
        # Agents: radial clip, own step length, frozen once done, clipped to the field.
        for a in range(A):
            ax, ay = actions[b, a, 0], actions[b, a, 1]
            norm = math.sqrt(ax * ax + ay * ay)
            scale = agent_speed[b, a] / max(1.0, norm) if in_play[a] else 0.0
            x = min(max(agent_pos[b, a, 0] + ax * scale, 0.0), length)
            y = min(max(agent_pos[b, a, 1] + ay * scale, 0.0), width)
            new_agent_pos[b, a, 0] = x
            new_agent_pos[b, a, 1] = y
            mx, my = x - agent_pos[b, a, 0], y - agent_pos[b, a, 1]
            step_length[b, a] = math.sqrt(mx * mx + my * my)
        # Obstacles: chase the chased agent's position before the move, by its step length.
        for o in range(O):
            ox, oy = obstacle_pos[b, o, 0], obstacle_pos[b, o, 1]
            c = obstacle_chases[b, o]
            if c >= 0 and in_play[c]:
                dx, dy = agent_pos[b, c, 0] - ox, agent_pos[b, c, 1] - oy
                d = math.sqrt(dx * dx + dy * dy)
                if d > 0:
                    frac = min(agent_speed[b, c], d) / d
                    ox, oy = ox + dx * frac, oy + dy * frac
            new_obstacle_pos[b, o, 0] = ox
            new_obstacle_pos[b, o, 1] = oy
        _write_entities(
            b, new_obstacle_pos, obstacle_radius, new_agent_pos, agent_radius, target_pos, target_radius,
            ent_pos, ent_radius,
        )  # fmt: skip
        any_reached = False
        for a in range(A):
            x, y, ra = new_agent_pos[b, a, 0], new_agent_pos[b, a, 1], agent_radius[b, a]
            for e in range(E):
                dx, dy = x - ent_pos[b, e, 0], y - ent_pos[b, e, 1]
                dist[b, a, e] = math.sqrt(dx * dx + dy * dy)
            # Collisions with obstacles and teammates in play (validity before the step).
            gap_min = inf
            for e in range(O + A):
                if e >= O and (e - O == a or not in_play[e - O]):
                    continue
                gap = dist[b, a, e] - (ent_radius[b, e] + ra)
                if gap < gap_min:
                    gap_min = gap
            clearance[b, a] = gap_min
            hit = in_play[a] and gap_min < 0
            collided[b, a] = hit
            # Reaching the current target (the pre-switch target also scores the reward).
            t = current[a]
            tx, ty = x - target_pos[b, t, 0], y - target_pos[b, t, 1]
            reach = target_radius + ra
            got = in_play[a] and tx * tx + ty * ty <= reach * reach
            reached[b, a] = got
            any_reached = any_reached or got
            new_progress[b, a] = agent_progress[b, a] + (1 if got else 0)
            if not observed[a]:
                reward[b, a] = nan
                nearest[b, a, 0] = -2
                continue
            count = _select(dist, b, a, O, A, M, t, in_play, best_d, best_i, n)
            for k in range(N):
                nearest[b, a, k] = best_i[k] if k < count else -1
            if not in_play[a]:
                reward[b, a] = 0.0
                continue
            d_target = math.sqrt(tx * tx + ty * ty)
            if reward_mode == REWARD_PAPER:
                total = 0.0
                for k in range(count):
                    g = best_d[k] - (ent_radius[b, best_i[k]] + ra)
                    total += beta1 * g if g >= 0 else beta2 * g
                reward[b, a] = -alpha * d_target + total
            else:
                bx = agent_pos[b, a, 0] - target_pos[b, t, 0]
                by = agent_pos[b, a, 1] - target_pos[b, t, 1]
                progress = (math.sqrt(bx * bx + by * by) - d_target) / agent_speed[b, a]
                reward[b, a] = (
                    target_bonus * (1.0 if got else 0.0)
                    - collision_penalty * (1.0 if hit else 0.0)
                    + progress_weight * progress
                )
        # Validity for the next state: the new current targets, and who is still in play.
        if any_reached:
            for a in range(A):
                p = new_progress[b, a]
                in_play[a] = p < M
                current[a] = agent_targets[b, a, min(p, M - 1)]
        for a in range(A):
            _write_valid(b, a, O, A, M, in_play, current[a], valid)
            if any_reached and observed[a]:
                count = _select(dist, b, a, O, A, M, current[a], in_play, best_d, best_i, n)
                for k in range(N):
                    nearest[b, a, k] = best_i[k] if k < count else -1


@njit(cache=True)
def observe_worlds(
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
    out: np.ndarray,
) -> None:
    """Observations (``sb3_robosoccer.observation``) of the agents ``rows`` of every world.

    :param nearest: (B, A, N) the N closest valid entities where known (-1 padded), -2
        in the first slot of rows to select here from ``dist`` and ``valid`` (B, A, E)
    :param agent_pos: (B, A, 2) all agents (and their radii, speeds, current target
        centres ``target``)
    :param out: (B, len(rows), D) float32, written
    """
    B, A, E = dist.shape
    N = n_closest
    n = min(N, E)
    best_i = np.empty(N, dtype=np.int64)
    best_d = np.empty(N)
    own = 4 if mode == OBS_PAPER else 7
    width = 4 if mode == OBS_PAPER else 5
    for b in range(B):
        for r in range(rows.shape[0]):
            a = rows[r]
            if nearest[b, a, 0] == -2:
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
                    if mode == OBS_PAPER:
                        o[base] = (px - cx) * s
                        o[base + 1] = (py - cy) * s
                        o[base + 2] = re * s
                        o[base + 3] = d * s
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
    """The obstacle entities of every agent (:func:`sb3_robosoccer.world.entity_distances`)."""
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
