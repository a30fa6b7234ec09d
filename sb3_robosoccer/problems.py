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
6. with ``obstacle_motion: chase``, the agent each obstacle chases (uniform).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_robosoccer.domains import DomainConfig, DomainError

__all__ = ["generate_problem", "generate_problems"]

_BLOCK = 16
_MAX_BLOCKS = 2000


def _place(
    rng: np.random.Generator,
    low: np.ndarray,
    high: np.ndarray,
    radius: float,
    others: list[tuple[np.ndarray, np.ndarray, bool]],
    what: str,
) -> np.ndarray:
    """Draw the first candidate clear of every (centres, radii, strict) group in ``others``.

    A group is clear when ``|p - c| >= radius + r`` (``>`` when ``strict``).
    """
    for _ in range(_MAX_BLOCKS):
        cand = rng.uniform(low, high, size=(_BLOCK, 2))
        ok = np.ones(_BLOCK, dtype=bool)
        for centres, radii, strict in others:
            if len(centres) == 0:
                continue
            dist = np.linalg.norm(cand[:, None, :] - centres[None, :, :], axis=-1)
            need = radius + radii[None, :]
            ok &= np.all(dist > need if strict else dist >= need, axis=1)
        hits = np.flatnonzero(ok)
        if hits.size:
            return cand[hits[0]]
    raise DomainError(
        f"could not place {what} clear of the others after {_BLOCK * _MAX_BLOCKS} draws: "
        "the domain is too crowded for its field"
    )


def generate_problem(config: DomainConfig, seed: int, problem: int) -> dict[str, np.ndarray]:
    """Problem ``problem`` of seed ``seed`` (both non-negative integers), keyed like the
    fields of :class:`~sb3_robosoccer.world.WorldState` without the batch axis."""
    if seed < 0 or problem < 0:
        raise ValueError(f"seed and problem must be non-negative, got {seed} and {problem}")
    rng = np.random.default_rng([int(seed), int(problem)])
    A, M, O = config.n_agents, config.n_targets, config.n_obstacles
    f = config.field
    low = np.array([f.spawn_margin, f.spawn_margin])
    high = np.array([f.length - f.spawn_margin, f.width - f.spawn_margin])
    r_t = config.target_radius

    agent_radius = rng.uniform(*config.agent_radius, size=A)
    agent_speed = rng.uniform(*config.agent_speed, size=A)
    obstacle_radius = rng.uniform(*config.obstacle_radius, size=O)
    obstacle_pos = rng.uniform(low, high, size=(O, 2))

    target_pos = np.empty((M, 2))
    for m in range(M):
        target_pos[m] = _place(
            rng,
            low,
            high,
            r_t,
            [(obstacle_pos, obstacle_radius, False), (target_pos[:m], np.full(m, r_t), False)],
            f"target {m}",
        )
    agent_pos = np.empty((A, 2))
    for a in range(A):
        agent_pos[a] = _place(
            rng,
            low,
            high,
            agent_radius[a],
            [
                (obstacle_pos, obstacle_radius, False),
                (agent_pos[:a], agent_radius[:a], False),
                (target_pos, np.full(M, r_t), True),
            ],
            f"agent {a}",
        )
    agent_targets = np.stack([rng.permutation(M) for _ in range(A)]) if M else np.empty((A, 0), int)
    if config.obstacle_motion == "chase":
        chases = rng.integers(A, size=O)
    else:
        chases = np.full(O, -1)
    return dict(
        agent_pos=agent_pos,
        agent_radius=agent_radius,
        agent_speed=agent_speed,
        agent_targets=agent_targets.astype(np.int64),
        obstacle_pos=obstacle_pos,
        obstacle_radius=obstacle_radius,
        obstacle_chases=chases.astype(np.int64),
        target_pos=target_pos,
    )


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
    items = [generate_problem(config, int(s), int(i)) for s, i in zip(seeds, problems, strict=True)]
    return {k: np.stack([p[k] for p in items]) for k in items[0]}
