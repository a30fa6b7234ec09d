"""ORCA as a team policy: the LP pieces and half-planes against hand computations, and
hand-built episodes (head-on crossing, a disc on the path) against the baseline."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import build_state

from sb3_robosoccer.domains import load_domain
from sb3_robosoccer.evaluation import BaselinePolicy, evaluate, evaluate_state
from sb3_robosoccer.planners.orca import ORCAPolicy, linear_program2, linear_program3, orca_lines
from sb3_robosoccer.world import World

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
    baseline = evaluate_state(BaselinePolicy(), domain, state).iloc[0]
    assert baseline.collisions > 0  # the case is real
    row = evaluate_state(ORCAPolicy(domain), domain, state).iloc[0]
    assert row.collisions == 0 and row.min_clearance >= 0
    assert row.targets_reached == 4 and row.success


def test_agent_goes_around_a_static_disc():
    state = build_state([[1.0, 3.0]], [[5.0, 3.0]], obstacle_pos=[[3.0, 3.0]], obstacle_radius=[0.4])
    domain = load_domain("simple").replace(n_targets=1, n_obstacles=1)
    assert evaluate_state(BaselinePolicy(), domain, state).iloc[0].collisions > 0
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
    base = evaluate(BaselinePolicy(), "simple", seeds=(10,), problems=2)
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
    world = World(domain)
    world.reset(10, problems)
    out = []
    for _ in range(steps):
        actions = policy(None, world.state)
        out.append(actions)
        world.step(actions)
    return np.stack(out)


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
