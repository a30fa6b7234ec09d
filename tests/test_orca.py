"""ORCA as a team policy: the LP pieces and half-planes against hand computations, and
hand-built episodes (head-on crossing, a disc on the path) against the baseline."""

from __future__ import annotations

import numpy as np
import orca_numpy
import pytest
from conftest import build_state
from conftest import rollout as shared_rollout

from sb3_robosoccer.evaluation.runner import evaluate, evaluate_state
from sb3_robosoccer.planners.orca import ORCAPolicy, linear_program2, linear_program3, orca_lines
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.world import World, WorldState

# Half-planes: the permitted side is left of the direction. Direction (0, 1) through
# (c, 0) permits x <= c; direction (0, -1) through (c, 0) permits x >= c.
X_AT_MOST_1 = ((1.0, 0.0), (0.0, 1.0))
Y_AT_MOST_1 = ((0.0, 1.0), (-1.0, 0.0))
X_AT_LEAST_1 = ((1.0, 0.0), (0.0, -1.0))
X_AT_MOST_MINUS_1 = ((-1.0, 0.0), (0.0, 1.0))


def one_row(lines):
    """(point, direction, active) of one row of half-planes given as (point, direction)."""
    point = np.array([p for p, _ in lines], dtype=float).reshape(1, len(lines), 2)
    direction = np.array([d for _, d in lines], dtype=float).reshape(1, len(lines), 2)
    return point, direction, np.ones((1, len(lines)), bool)


def lp2(lines, radius, preferred):
    v, fail = linear_program2(*one_row(lines), [radius], np.array([preferred]))
    return v[0], int(fail[0])


def lp3(lines, radius, preferred, hard=None):
    hard = np.zeros((1, len(lines)), bool) if hard is None else np.array([hard])
    point, direction, active = one_row(lines)
    return linear_program3(point, direction, active, hard, [radius], np.array([preferred]))[0]


# --- the linear programs ------------------------------------------------------------


def test_feasible_preferred_velocity_is_unchanged():
    v, fail = lp2([X_AT_MOST_1], 2.0, (0.5, -0.3))
    np.testing.assert_allclose(v, [0.5, -0.3])
    assert fail == 1


def test_one_violated_half_plane_projects_onto_its_line():
    v, _ = lp2([X_AT_MOST_1], 2.0, (1.5, 0.3))
    np.testing.assert_allclose(v, [1.0, 0.3])


def test_max_speed_clips_radially():
    v, fail = lp2([], 1.0, (3.0, 4.0))
    np.testing.assert_allclose(v, [0.6, 0.8])
    assert fail == 0


def test_projection_is_clamped_to_the_speed_disc():
    # On the line x = 1 the disc of radius 1.2 allows |y| <= sqrt(0.44).
    v, _ = lp2([X_AT_MOST_1], 1.2, (3.0, 1.0))
    np.testing.assert_allclose(v, [1.0, np.sqrt(0.44)])


def test_two_half_planes_meet_at_their_corner():
    v, _ = lp2([X_AT_MOST_1, Y_AT_MOST_1], 10.0, (3.0, 3.0))
    np.testing.assert_allclose(v, [1.0, 1.0])


def test_infeasible_program_minimizes_the_largest_violation():
    # x <= -1 and x >= 1: lp2 fails on the second line; lp3 splits the violation.
    _, fail = lp2([X_AT_MOST_MINUS_1, X_AT_LEAST_1], 2.0, (0.0, 0.5))
    assert fail == 1
    v = lp3([X_AT_MOST_MINUS_1, X_AT_LEAST_1], 2.0, (0.0, 0.5))
    assert v[0] == pytest.approx(0.0, abs=1e-12)
    assert np.hypot(*v) <= 2.0 + 1e-12
    # A hard line is kept: only the soft one is violated.
    v = lp3([X_AT_MOST_MINUS_1, X_AT_LEAST_1], 2.0, (0.0, 0.5), hard=[True, False])
    assert v[0] == pytest.approx(-1.0, abs=1e-12)
    # Hard lines that cannot all be kept are relaxed together (not: keep the first one).
    v = lp3([X_AT_MOST_MINUS_1, X_AT_LEAST_1], 2.0, (0.0, 0.5), hard=[True, True])
    assert v[0] == pytest.approx(0.0, abs=1e-12)


def test_rows_are_independent():
    point = np.array([X_AT_MOST_1[0], X_AT_MOST_1[0]])[:, None, :]
    direction = np.array([X_AT_MOST_1[1], X_AT_MOST_1[1]])[:, None, :]
    active = np.array([[True], [False]])
    v, _ = linear_program2(point, direction, active, np.array([2.0, 2.0]), np.array([[1.5, 0.0], [1.5, 0.0]]))
    np.testing.assert_allclose(v, [[1.0, 0.0], [1.5, 0.0]])


# --- the half-planes ----------------------------------------------------------------


def line(rel_pos, rel_vel, velocity, radius, inv_tau, rho):
    p, d = orca_lines(
        np.array(rel_pos, float), np.array(rel_vel, float), np.array(velocity, float),
        np.array(radius, float), np.array(inv_tau, float), np.array(rho, float),
    )  # fmt: skip
    return p, d


def test_cutoff_half_plane_with_full_and_half_responsibility():
    # Disc 2 m ahead, combined radius 1, tau = 1 step, at rest: moving more than 1 m
    # toward it in one step collides, so x <= 1 alone, x <= 0.5 when shared.
    p, d = line([2.0, 0.0], [0.0, 0.0], [0.0, 0.0], 1.0, 1.0, 1.0)
    np.testing.assert_allclose(p, [1.0, 0.0])
    np.testing.assert_allclose(d, [0.0, 1.0])
    p, _ = line([2.0, 0.0], [0.0, 0.0], [0.0, 0.0], 1.0, 1.0, 0.5)
    np.testing.assert_allclose(p, [0.5, 0.0])


def test_leg_half_plane():
    # Heading straight at a disc 2 m ahead (combined radius 1: the cone's half-angle is
    # 30 degrees), tau = 10 steps: the velocity is projected onto the right leg.
    p, d = line([2.0, 0.0], [1.0, 0.0], [1.0, 0.0], 1.0, 0.1, 1.0)
    s3 = np.sqrt(3.0)
    np.testing.assert_allclose(d, [-s3 / 2, 0.5])
    np.testing.assert_allclose(p, [0.75, -s3 / 4])


def test_overlapping_discs_separate_within_one_step():
    # Centres 0.5 apart, combined radius 1: move 0.5 away in one step.
    p, d = line([0.5, 0.0], [0.0, 0.0], [0.0, 0.0], 1.0, 0.1, 1.0)
    np.testing.assert_allclose(p, [-0.5, 0.0])
    np.testing.assert_allclose(d, [0.0, 1.0])


# --- episodes -----------------------------------------------------------------------


def head_on():
    # Agent 0 at x = 2 heads for x = 7 and back; agent 1 at x = 6 for x = 1 and back.
    state = build_state([[2.0, 3.0], [6.0, 3.0]], [[7.0, 3.0], [1.0, 3.0]], agent_targets=[[0, 1], [1, 0]])
    domain = load_domain("simple").replace(n_agents=2, n_targets=2, n_obstacles=0)
    return state, domain


def test_head_on_crossing_stays_apart_and_reaches_every_target():
    state, domain = head_on()
    baseline = evaluate_state(TargetToTargetPolicy(), domain, state).iloc[0]
    assert baseline.collisions > 0  # the case is real
    row = evaluate_state(ORCAPolicy(domain), domain, state).iloc[0]
    assert row.collisions == 0 and row.min_clearance >= 0
    assert row.targets_reached == 4 and row.success


def test_agent_goes_around_a_static_disc():
    state = build_state([[1.0, 3.0]], [[5.0, 3.0]], obstacle_pos=[[3.0, 3.0]], obstacle_radius=[0.4])
    domain = load_domain("simple").replace(n_targets=1, n_obstacles=1)
    assert evaluate_state(TargetToTargetPolicy(), domain, state).iloc[0].collisions > 0
    row = evaluate_state(ORCAPolicy(domain), domain, state).iloc[0]
    assert row.collisions == 0 and row.min_clearance >= 0
    assert row.targets_reached == 1 and row.steps < 40


def test_exact_symmetry_is_an_equilibrium_without_the_symmetry_break():
    # ORCA's own optimum dead ahead of a disc: slow down straight and stop at it.
    state = build_state([[1.0, 3.0]], [[5.0, 3.0]], obstacle_pos=[[3.0, 3.0]], obstacle_radius=[0.4])
    domain = load_domain("simple").replace(n_targets=1, n_obstacles=1)
    row = evaluate_state(ORCAPolicy(domain, symmetry_break=0.0), domain, state).iloc[0]
    assert row.targets_reached == 0 and row.collisions == 0
    assert row.path_length == pytest.approx(3.0 - 0.4 - 0.1 - 0.001 - 1.0)  # stopped at the margin


def test_episodes_have_the_baselines_columns():
    orca = evaluate(ORCAPolicy("simple"), "simple", seeds=(10,), problems=2)
    base = evaluate(TargetToTargetPolicy(), "simple", seeds=(10,), problems=2)
    assert list(orca.columns) == list(base.columns)
    assert (orca.policy == "orca").all() and len(orca) == 2
    assert np.isfinite(orca.decision_ms).all()


def test_done_agents_get_zero_actions():
    state = build_state([[2.0, 3.0], [4.0, 3.0]], [[7.0, 3.0]], progress=[1, 0])
    actions = ORCAPolicy("simple")(None, state)
    assert actions.shape == (1, 2, 2)
    np.testing.assert_array_equal(actions[0, 0], [0.0, 0.0])
    assert np.hypot(*actions[0, 1]) == pytest.approx(1.0)  # full speed at the target
    assert (np.hypot(actions[..., 0], actions[..., 1]) <= 1.0 + 1e-12).all()


def rollout(policy, domain, problems, steps=30):
    return shared_rollout(policy, domain, problems, steps=steps, seed=10)


def test_deterministic_and_repeated_calls_agree():
    a = rollout(ORCAPolicy("dynamic"), "dynamic", [0, 1, 2])
    b = rollout(ORCAPolicy("dynamic"), "dynamic", [0, 1, 2])
    np.testing.assert_array_equal(a, b)
    # Calling twice on the same state gives the same actions (the memory is not advanced).
    world = World("dynamic")
    world.reset(10, [0, 1, 2])
    policy = ORCAPolicy("dynamic")
    for _ in range(5):
        world.step(policy(None, world.state))
    np.testing.assert_array_equal(policy(None, world.state), policy(None, world.state))


def test_a_batch_acts_like_its_worlds_one_by_one():
    batch = rollout(ORCAPolicy("dynamic"), "dynamic", [3, 4], steps=20)
    for i, problem in enumerate([3, 4]):
        alone = rollout(ORCAPolicy("dynamic"), "dynamic", [problem], steps=20)
        np.testing.assert_allclose(batch[:, i], alone[:, 0], atol=1e-12)


def test_velocities_are_last_displacements_and_reset_with_the_problem():
    world = World("dynamic")
    world.reset(10, [0])
    policy = ORCAPolicy("dynamic")
    agent_vel, obstacle_vel = policy.velocities(world.state)
    assert not agent_vel.any() and not obstacle_vel.any()  # t = 0: zero
    before = world.state.copy()
    world.step(policy(None, world.state))
    agent_vel, obstacle_vel = policy.velocities(world.state)
    np.testing.assert_allclose(agent_vel, world.state.agent_pos - before.agent_pos)
    np.testing.assert_allclose(obstacle_vel, world.state.obstacle_pos - before.obstacle_pos)
    assert np.abs(obstacle_vel).sum() > 0  # the chasers moved
    world.step(np.zeros((1, 3, 2)))
    other = world.state.copy()
    other.problem[:] = 5  # another problem at the same t: no velocity carried over
    agent_vel, _ = policy.velocities(other)
    assert not agent_vel.any()


def test_parameters_are_checked():
    with pytest.raises(ValueError, match="horizon"):
        ORCAPolicy("simple", time_horizon=0.0)
    with pytest.raises(ValueError, match="chasers"):
        ORCAPolicy("simple", chasers="run")  # type: ignore[arg-type]


# --- the compiled kernels against the numpy implementation they replaced --------------
# Both compute in float64 with the same operations in the same order (sqrt and division
# are exactly rounded; the only transcendental functions, the symmetry break's cos and
# sin, are numpy's in both), so the decisions are compared bit for bit.


def random_lines(rng, R, K):
    """R rows of K random half-planes, with parallel, antiparallel and nearly parallel pairs."""
    angle = rng.uniform(0, 2 * np.pi, (R, K))
    angle[:, 1:] += np.where(rng.random((R, max(K - 1, 0))) < 0.1, 1e-7 - angle[:, 1:] + angle[:, :-1], 0.0)
    direction = np.stack([np.cos(angle), np.sin(angle)], -1)
    for k in range(1, K):  # the previous line's direction, or its opposite
        twin = rng.random(R) < 0.2
        sign = np.where(rng.random(R) < 0.5, 1.0, -1.0)[twin, None]
        direction[twin, k] = sign * direction[twin, k - 1]
    point = rng.normal(0.0, 1.0, (R, K, 2))
    active = rng.random((R, K)) < 0.9
    hard = np.arange(K) < rng.integers(0, K + 1, (R, 1))  # a prefix of each row
    radius = rng.uniform(0.0, 2.0, R)
    radius[rng.random(R) < 0.05] = 0.0
    preferred = rng.normal(0.0, 1.5, (R, 2))
    return point, direction, active, hard, radius, preferred


@pytest.mark.parametrize("K", [0, 1, 2, 5, 10])
def test_compiled_linear_programs_match_numpy(K):
    rng = np.random.default_rng(K)
    point, direction, active, hard, radius, preferred = random_lines(rng, 3000, K)
    v, fail = linear_program2(point, direction, active, radius, preferred)
    v_ref, fail_ref = orca_numpy.linear_program2(point, direction, active, radius, preferred)
    np.testing.assert_array_equal(fail, fail_ref)
    np.testing.assert_array_equal(v, v_ref)
    v = linear_program3(point, direction, active, hard, radius, preferred)
    np.testing.assert_array_equal(
        v, orca_numpy.linear_program3(point, direction, active, hard, radius, preferred)
    )
    if K >= 5:  # the cases are real: infeasible programs, hard lines that cannot be kept
        assert (fail < K).mean() > 0.3
        _, hard_fail = linear_program2(point, direction, active & hard, radius, preferred)
        assert (hard_fail < K).sum() > 100


def test_compiled_half_planes_match_numpy():
    rng = np.random.default_rng(7)
    n = 20000
    rel_pos = rng.normal(0.0, 1.0, (n, 2))
    rel_vel = rng.normal(0.0, 0.5, (n, 2))
    radius = rng.uniform(0.1, 1.5, n)  # about half of the pairs overlap
    inv_tau = rng.choice([0.1, 0.2, 1.0], n)
    # Degenerate cases: relative velocity at the cut-off centre (w = 0), coincident centres.
    rel_vel[:500] = inv_tau[:500, None] * rel_pos[:500]
    rel_vel[500:1000] = rel_pos[500:1000]
    rel_pos[1000:1100] = 0.0
    rel_vel[1050:1100] = 0.0
    args = (rel_pos, rel_vel, rng.normal(0.0, 0.3, (n, 2)), radius, inv_tau, rng.choice([0.5, 1.0], n))
    for got, want in zip(orca_lines(*args), orca_numpy.orca_lines(*args), strict=True):
        np.testing.assert_array_equal(got, want)
    point, _ = orca_lines(rel_pos[:3], rel_vel[0], [0.0, 0.0], 1.0, inv_tau[:3], 1.0)
    assert point.shape == (3, 2)  # arguments broadcast


def random_scene(rng, B=150, A=6, O=8, M=4):
    """Crowded worlds: overlapping discs, done agents, chasers, still and moving agents,
    and estimated velocities (agents (B, A, 2), obstacles (B, O, 2))."""
    side = 3.0
    speed = rng.uniform(0.1, 0.3, (B, A))
    speed[rng.random((B, A)) < 0.03] = 0.0
    chases = np.where(rng.random((B, O)) < 0.5, rng.integers(0, A, (B, O)), -1)
    state = WorldState(
        agent_pos=rng.uniform(0, side, (B, A, 2)),
        agent_radius=rng.uniform(0.05, 0.3, (B, A)),
        agent_speed=speed,
        agent_targets=np.argsort(rng.random((B, A, M)), axis=-1),
        agent_progress=rng.integers(0, M + 1, (B, A)),
        obstacle_pos=rng.uniform(0, side, (B, O, 2)),
        obstacle_radius=rng.uniform(0.1, 0.6, (B, O)),
        obstacle_chases=chases,
        target_pos=rng.uniform(0, side, (B, M, 2)),
        t=np.full(B, 5),
        seed=np.zeros(B, dtype=np.int64),
        problem=np.arange(B),
    )
    state.target_pos[:5, 0] = state.agent_pos[:5, 0]  # an agent on its target: no preference
    agent_vel = rng.normal(0.0, 0.15, (B, A, 2)) * (rng.random((B, A, 1)) < 0.8)
    obstacle_vel = rng.normal(0.0, 0.15, (B, O, 2)) * (chases >= 0)[..., None]
    return state, agent_vel, obstacle_vel


ORCA_OPTIONS = [
    {},
    {"avoid_targets": False},
    {"chasers": "until_caught"},
    {"chasers": "ignore"},
    {"symmetry_break": 0.0, "radius_margin": 0.0},
    {"max_neighbors": 3},
    {"max_neighbors": 0},
    {"max_neighbors": 100, "neighbor_dist": np.inf},
    {"neighbor_dist": 0.2, "time_horizon": 2.0, "obstacle_time_horizon": 0.3},
]


@pytest.mark.parametrize("options", ORCA_OPTIONS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()))
def test_compiled_policy_matches_numpy_on_random_scenes(options, monkeypatch):
    rng = np.random.default_rng(len(str(options)))
    state, agent_vel, obstacle_vel = random_scene(rng)
    policy = ORCAPolicy("large", **options)
    # Count the infeasible programs the reference meets, to know the scenes reach lp3.
    infeasible = []

    def counting_lp3(point, direction, active, hard, radius, preferred):
        _, fail = orca_numpy.linear_program2(point, direction, active, radius, preferred)
        infeasible.append(int((fail < active.shape[1]).sum()))
        return lp3_ref(point, direction, active, hard, radius, preferred)

    lp3_ref = orca_numpy.linear_program3
    monkeypatch.setattr(orca_numpy, "linear_program3", counting_lp3)
    want = orca_numpy.reference_actions(policy, state, agent_vel, obstacle_vel)
    got = policy._actions(state, agent_vel, obstacle_vel)
    np.testing.assert_array_equal(got, want)
    assert (got[state.done] == 0).all() and state.done.any()
    if options.get("max_neighbors") != 0:
        assert sum(infeasible) > 30


@pytest.mark.parametrize("domain", ["dynamic", "large"])
def test_compiled_policy_matches_numpy_along_episodes(domain):
    # Chasers and teammates with velocities estimated from the previous call.
    world = World(domain)
    world.reset(10, np.arange(6))
    policy = ORCAPolicy(domain)
    for _ in range(40):
        state = world.state.copy()
        actions = policy(None, state)
        np.testing.assert_array_equal(
            actions,
            orca_numpy.reference_actions(
                policy, state, policy._memory.agent_vel, policy._memory.obstacle_vel
            ),
        )
        world.step(actions)
    assert np.abs(policy._memory.obstacle_vel).sum() > 0
