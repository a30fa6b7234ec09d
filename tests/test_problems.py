"""Problem generation: deterministic per (seed, problem), spawning rules of SPEC.md."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

from sb3_robosoccer.sim import problems
from sb3_robosoccer.sim.domains import DomainError, load_domain
from sb3_robosoccer.sim.problems import generate_problem, generate_problems

SNIPPET = """
import hashlib, json, sys
import numpy as np
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.problems import generate_problems
out = {}
for name in ("simple", "dynamic", "large"):
    arrays = generate_problems(load_domain(name), [10] * 5, range(5))
    h = hashlib.sha256()
    for key in sorted(arrays):
        h.update(key.encode()); h.update(np.ascontiguousarray(arrays[key]).tobytes())
    out[name] = h.hexdigest()
print(json.dumps(out))
"""


def digests() -> dict[str, str]:
    result = subprocess.run([sys.executable, "-c", SNIPPET], capture_output=True, text=True, check=True)
    return json.loads(result.stdout)


def test_same_problem_in_two_processes():
    assert digests() == digests()


def test_problem_does_not_depend_on_its_batch():
    config = load_domain("large")
    batch = generate_problems(config, [10, 11, 10], [7, 7, 3])
    alone = generate_problem(config, 11, 7)
    for key, value in alone.items():
        np.testing.assert_array_equal(batch[key][1], value)
    assert not np.array_equal(batch["agent_pos"][0], batch["agent_pos"][1])


def test_pinned_problem_values():
    """Problem 0 of seed 10 is the same on every machine (PCG64 streams are stable)."""
    p = generate_problem(load_domain("simple"), 10, 0)
    h = hashlib.sha256(np.round(p["agent_pos"], 9).tobytes() + np.round(p["target_pos"], 9).tobytes())
    np.testing.assert_allclose(p["agent_pos"], [[6.39241354, 4.30507008]], atol=1e-8)
    assert p["agent_targets"].tolist() == [[1, 0, 2]]
    assert h.hexdigest()[:16] == "20256a56c99c5ad7"


@pytest.mark.parametrize("name", ["simple", "dynamic", "large"])
def test_spawning_rules(name):
    config = load_domain(name)
    m, r_t = config.field.spawn_margin, config.target_radius
    for i in range(50):
        p = generate_problem(config, 12, i)
        for key in ("agent_pos", "obstacle_pos", "target_pos"):
            pos = p[key]
            assert (pos >= m).all() and (pos[:, 0] <= 9 - m).all() and (pos[:, 1] <= 6 - m).all()
        lo, hi = config.agent_radius
        assert ((p["agent_radius"] >= lo) & (p["agent_radius"] <= hi)).all()
        lo, hi = config.agent_speed
        assert ((p["agent_speed"] >= lo) & (p["agent_speed"] <= hi)).all()
        lo, hi = config.obstacle_radius
        assert ((p["obstacle_radius"] >= lo) & (p["obstacle_radius"] <= hi)).all()
        a, o, t = p["agent_pos"], p["obstacle_pos"], p["target_pos"]
        ra, ro = p["agent_radius"], p["obstacle_radius"]
        d_ao = np.linalg.norm(a[:, None] - o[None], axis=-1)
        assert (d_ao >= ra[:, None] + ro[None]).all()  # no agent starts in collision
        d_aa = np.linalg.norm(a[:, None] - a[None], axis=-1) + np.eye(len(a)) * 99
        assert (d_aa >= ra[:, None] + ra[None]).all()
        d_at = np.linalg.norm(a[:, None] - t[None], axis=-1)
        assert (d_at > r_t + ra[:, None]).all()  # no agent starts inside a target
        d_to = np.linalg.norm(t[:, None] - o[None], axis=-1)
        assert (d_to >= r_t + ro[None]).all()  # targets do not overlap obstacles
        for order in p["agent_targets"]:
            assert sorted(order) == list(range(config.n_targets))
        if config.obstacle_motion == "chase":
            assert ((p["obstacle_chases"] >= 0) & (p["obstacle_chases"] < config.n_agents)).all()
        else:
            assert (p["obstacle_chases"] == -1).all()


def test_agents_get_their_own_visiting_orders():
    config = load_domain("large")
    orders = [generate_problem(config, 10, i)["agent_targets"] for i in range(10)]
    assert any(not np.array_equal(o[0], o[1]) for o in orders)


def test_too_crowded_a_domain_is_a_clear_error():
    config = load_domain("simple").replace(n_obstacles=400, obstacle_radius=[0.5, 0.5])
    with pytest.raises(DomainError, match="too crowded"):
        generate_problem(config, 0, 0)


def test_negative_seed_is_rejected():
    with pytest.raises(ValueError, match="non-negative"):
        generate_problem(load_domain("simple"), -1, 0)


def _one_block_at_a_time(config, seed: int, problem: int) -> dict[str, np.ndarray]:
    """SPEC's spawning procedure drawn literally: one rng.uniform block per try."""
    rng = np.random.default_rng([seed, problem])
    A, M, O = config.n_agents, config.n_targets, config.n_obstacles
    f, r_t = config.field, config.target_radius
    low = np.array([f.spawn_margin, f.spawn_margin])
    high = np.array([f.length - f.spawn_margin, f.width - f.spawn_margin])
    agent_radius = rng.uniform(*config.agent_radius, size=A)
    agent_speed = rng.uniform(*config.agent_speed, size=A)
    obstacle_radius = rng.uniform(*config.obstacle_radius, size=O)
    obstacle_pos = rng.uniform(low, high, size=(O, 2))

    def place(radius, groups):
        while True:
            cand = rng.uniform(low, high, size=(16, 2))
            ok = np.ones(16, dtype=bool)
            for centres, radii, strict in groups:
                d = np.linalg.norm(cand[:, None] - centres[None], axis=-1)
                need = radius + radii[None]
                ok &= np.all(d > need if strict else d >= need, axis=1)
            if ok.any():
                return cand[np.flatnonzero(ok)[0]]

    target_pos = np.empty((M, 2))
    for m in range(M):
        target_pos[m] = place(
            r_t, [(obstacle_pos, obstacle_radius, False), (target_pos[:m], np.full(m, r_t), False)]
        )
    agent_pos = np.empty((A, 2))
    for a in range(A):
        agent_pos[a] = place(
            agent_radius[a],
            [
                (obstacle_pos, obstacle_radius, False),
                (agent_pos[:a], agent_radius[:a], False),
                (target_pos, np.full(M, r_t), True),
            ],
        )
    orders = np.stack([rng.permutation(M) for _ in range(A)])
    chases = rng.integers(A, size=O) if config.obstacle_motion == "chase" else np.full(O, -1)
    return dict(agent_pos=agent_pos, agent_radius=agent_radius, agent_speed=agent_speed,
                agent_targets=orders, obstacle_pos=obstacle_pos, obstacle_radius=obstacle_radius,
                obstacle_chases=chases, target_pos=target_pos)  # fmt: skip


@pytest.mark.parametrize(
    "config",
    [
        load_domain("simple"),
        load_domain("large"),
        load_domain("large").replace(n_obstacles=45, obstacle_radius=[0.3, 0.45], n_targets=12),
    ],
    ids=["simple", "large", "crowded"],
)
@pytest.mark.parametrize("pool", [2.0, 0.01], ids=["pool", "pool-runs-out"])
def test_generation_draws_as_one_block_at_a_time(config, pool, monkeypatch):
    """The blocks drawn ahead and the generator rewound give SPEC's draws exactly, also
    when the pool runs out (a tiny pool) and is redrawn bigger."""
    monkeypatch.setattr(problems, "_POOL_PER_DISC", pool)
    for problem in range(6):
        fast, slow = generate_problem(config, 4, problem), _one_block_at_a_time(config, 4, problem)
        for key, value in slow.items():
            np.testing.assert_array_equal(fast[key], value, err_msg=key)
