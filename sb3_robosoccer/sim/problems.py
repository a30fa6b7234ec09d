"""Problem generation: problem ``i`` of seed ``s`` of a domain, the same everywhere.

Every draw of a problem comes from one generator,
``numpy.random.default_rng([seed, problem])`` (PCG64 over a ``SeedSequence``), in a
fixed order, so problem ``i`` of seed ``s`` is the same in every command, process and
machine and does not depend on which other problems are generated with it.

The order of draws (``SPEC.md``, "Spawning"):

1. agent radii, then agent step lengths (``U[lo, hi]`` each, one per agent);
2. obstacle radii, then obstacle centres (uniform in the field less the spawn margin);
3. targets one by one: candidates are drawn in blocks of 16 and the first that overlaps
   no obstacle (``|p_t - p_o| >= r_t + r_o``) and no earlier target (``>= 2 r_t``) is kept;
4. agents one by one, the same way: the first candidate clear of every obstacle
   (``>= r_a + r_o``), every earlier agent (``>= r_a + r_b``) and outside every target
   (``> r_t + r_a``, so nothing is reached at reset);
5. every agent's visiting order, a permutation of all M targets;
6. when some obstacles chase or intercept, the agent each obstacle aims at (uniform;
   drawn for every obstacle, kept by those that need one);
7. with a mix of motions, which obstacle moves how: the counts of each motion by largest
   remainder (``OBSTACLE_MOTIONS`` order breaks ties), laid out in that order and then
   shuffled by one permutation of the obstacles;
8. when ``obstacle_speed`` is a proper range, each obstacle's speed fraction;
9. with patrols, ``obstacle_patrol_points`` loop points per obstacle, uniform in the
   field less the spawn margin.

Draws 7-9 happen only when the domain uses them, so the paper's domains draw exactly
what they did before these options existed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_robosoccer.sim import kernels
from sb3_robosoccer.sim.domains import OBSTACLE_MOTIONS, DomainConfig, DomainError, check_worlds_fit

__all__ = ["generate_problem", "generate_problems", "largest_remainder", "motion_counts"]

_BLOCK = 16
_MAX_BLOCKS = 2000
_POOL_PER_DISC = 2.0  # blocks drawn ahead per disc to place (see _place)


def _place(
    rng: np.random.Generator,
    low: np.ndarray,
    span: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    n_fixed: int,
    n_targets: int,
) -> int:
    """Place the targets and agents (:func:`~sb3_robosoccer.sim.kernels.place_discs`).

    The candidates are the blocks ``rng.uniform(low, low + span, size=(16, 2))`` would
    give, one after the other. They are drawn ahead, a pool of two blocks per disc
    (usually plenty), and the generator is then set to where it would be had only the
    blocks used been drawn (its saved state, advanced by that many doubles), so the
    draws that follow are the same as with one block drawn at a time. A pool that runs
    out is doubled and the placement redone.

    :return: -1, or the index of a disc that found no place
    """
    bits = rng.bit_generator
    saved = bits.state
    blocks = max(1, int(_POOL_PER_DISC * (centres.shape[0] - n_fixed)))
    while True:
        pool = rng.random((blocks, _BLOCK, 2))
        status, used = kernels.place_discs(pool, low, span, centres, radii, n_fixed, n_targets, _MAX_BLOCKS)
        if status != -2:
            break
        bits.state = saved
        blocks *= 2
    bits.state = saved
    bits.advance(used * _BLOCK * 2)  # one 64-bit draw per double
    return status


def generate_problem(config: DomainConfig, seed: int, problem: int) -> dict[str, np.ndarray]:
    """Problem ``problem`` of seed ``seed`` (both non-negative integers), keyed like the
    fields of :class:`~sb3_robosoccer.sim.world.WorldState` without the batch axis."""
    if seed < 0 or problem < 0:
        raise ValueError(f"seed and problem must be non-negative, got {seed} and {problem}")
    rng = np.random.default_rng([int(seed), int(problem)])
    A, M, O = config.n_agents, config.n_targets, config.n_obstacles
    f = config.field
    low = np.array([f.spawn_margin, f.spawn_margin])
    span = np.array([f.length - f.spawn_margin, f.width - f.spawn_margin]) - low

    # U[lo, hi] as lo + (hi - lo) U[0, 1): the values of rng.uniform(lo, hi), cheaper.
    (r_lo, r_hi), (v_lo, v_hi) = config.agent_radius, config.agent_speed
    agent_radius = r_lo + (r_hi - r_lo) * rng.random(A)
    agent_speed = v_lo + (v_hi - v_lo) * rng.random(A)
    o_lo, o_hi = config.obstacle_radius
    obstacle_radius = o_lo + (o_hi - o_lo) * rng.random(O)
    centres = np.empty((O + M + A, 2))  # obstacles, targets, agents
    centres[:O] = low + span * rng.random((O, 2))
    radii = np.concatenate([obstacle_radius, np.full(M, config.target_radius), agent_radius])
    failed = _place(rng, low, span, centres, radii, O, M)
    if failed >= 0:
        what = f"target {failed - O}" if failed < O + M else f"agent {failed - O - M}"
        raise DomainError(
            f"could not place {what} clear of the others after {_BLOCK * _MAX_BLOCKS} draws: "
            "the domain is too crowded for its field"
        )
    obstacle_pos, target_pos, agent_pos = centres[:O], centres[O : O + M], centres[O + M :]
    agent_targets = np.stack([rng.permutation(M) for _ in range(A)]) if M else np.empty((A, 0), int)
    mix = config.motion_mix
    chases = rng.integers(A, size=O) if ("chase" in mix or "intercept" in mix) else np.full(O, -1)
    kind = np.repeat(np.arange(len(OBSTACLE_MOTIONS)), motion_counts(mix, O))
    if len(mix) > 1:
        kind = kind[rng.permutation(O)]
    aims = (kind == kernels.MOTION_CHASE) | (kind == kernels.MOTION_INTERCEPT)
    chases = np.where(aims, chases, -1)
    s_lo, s_hi = config.obstacle_speed
    fraction = s_lo + (s_hi - s_lo) * rng.random(O) if s_hi > s_lo else np.full(O, s_lo)
    reference = np.where(aims, agent_speed[np.maximum(chases, 0)], 0.5 * (v_lo + v_hi))
    step = np.where(kind == kernels.MOTION_STATIC, 0.0, fraction * reference)
    if "patrol" in mix:
        waypoints = low + span * rng.random((O, config.obstacle_patrol_points, 2))
    else:
        waypoints = obstacle_pos[:, None].copy()
    return dict(
        agent_pos=agent_pos,
        agent_radius=agent_radius,
        agent_speed=agent_speed,
        agent_targets=agent_targets.astype(np.int64),
        obstacle_pos=obstacle_pos,
        obstacle_radius=obstacle_radius,
        obstacle_chases=chases.astype(np.int64),
        target_pos=target_pos,
        obstacle_kind=kind.astype(np.int64),
        obstacle_step=step,
        obstacle_vel=np.zeros((O, 2)),
        obstacle_waypoints=waypoints,
        obstacle_waypoint=np.zeros(O, dtype=np.int64),
        agent_history=np.repeat(agent_pos[None], config.obstacle_delay + 1, axis=0),
    )


def largest_remainder(shares: Sequence[float] | np.ndarray, n: int) -> np.ndarray:
    """``n`` split by ``shares`` (fractions summing to 1) into integers: the floors, then
    one more for the largest remainders (ties to the earlier share)."""
    share = np.asarray(shares, dtype=np.float64) * n
    counts = np.floor(share + 1e-9).astype(np.int64)
    rest = share - counts
    for k in np.argsort(-rest, kind="stable")[: n - counts.sum()]:
        counts[k] += 1
    return counts


def motion_counts(mix: dict[str, float], n: int) -> np.ndarray:
    """How many of ``n`` obstacles move by each motion of ``OBSTACLE_MOTIONS``, by largest
    remainder (ties in that order): ``{chase: 0.5, patrol: 0.5}`` of 5 gives 3 and 2."""
    return largest_remainder([mix.get(m, 0.0) for m in OBSTACLE_MOTIONS], n)


def generate_problems(
    config: DomainConfig, seeds: Sequence[int] | np.ndarray, problems: Sequence[int] | np.ndarray
) -> dict[str, np.ndarray]:
    """Problems ``(seeds[i], problems[i])`` stacked along a leading batch axis."""
    seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
    problems = np.asarray(problems, dtype=np.int64).reshape(-1)
    if seeds.shape != problems.shape:
        raise ValueError(f"seeds and problems differ in length: {seeds.size} and {problems.size}")
    if seeds.size == 0:
        raise ValueError("at least one problem is needed")
    check_worlds_fit(config, seeds.size)
    items = [generate_problem(config, int(s), int(i)) for s, i in zip(seeds, problems, strict=True)]
    return {k: np.stack([p[k] for p in items]) for k in items[0]}
