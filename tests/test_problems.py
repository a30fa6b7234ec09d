"""Problem generation: deterministic per (seed, problem), spawning rules of SPEC.md."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

from sb3_robosoccer.domains import DomainError, load_domain
from sb3_robosoccer.problems import generate_problem, generate_problems

SNIPPET = """
import hashlib, json, sys
import numpy as np
from sb3_robosoccer.domains import load_domain
from sb3_robosoccer.problems import generate_problems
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
