"""Opponent motions beyond the paper, against hand computation (``world.py``'s rules)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import build_state, world_with

from sb3_robosoccer.sim import kernels
from sb3_robosoccer.sim.domains import DomainError, load_domain, parse_domain
from sb3_robosoccer.sim.problems import generate_problem, motion_counts
from sb3_robosoccer.sim.world import World


def one_chaser(obstacle_pos, kind=kernels.MOTION_CHASE, step=0.2, vel=(0.0, 0.0), history=None, **extra):
    """A one-agent world (agent at (1, 3), speed 0.2) with one obstacle aimed at it."""
    state = build_state(
        [[1.0, 3.0]],
        [[8.0, 5.0]],
        agent_speed=[0.2],
        obstacle_pos=[obstacle_pos],
        obstacle_radius=[0.2],
        obstacle_chases=[0],
    )
    state = dataclasses.replace(
        state,
        obstacle_kind=np.array([[kind]]),
        obstacle_step=np.array([[step]]),
        obstacle_vel=np.array([[vel]], dtype=float),
        **({} if history is None else {"agent_history": np.asarray(history, float)[None, :, None]}),
        **extra,
    )
    return state


def step(world, action=(0.0, 0.0)):
    return world.step(np.asarray(action, dtype=float).reshape(1, 1, 2))


def test_a_slower_chaser_steps_its_fraction_of_the_agent_step():
    world = world_with(one_chaser([5.0, 3.0], step=0.1), n_obstacles=1, obstacle_motion="chase")
    step(world, [0.0, 1.0])
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [4.9, 3.0])
    np.testing.assert_allclose(world.state.obstacle_vel[0, 0], [-0.1, 0.0])


def test_a_late_chaser_aims_where_its_agent_was_k_steps_ago():
    # The agent runs up (+y) 0.2 per step from (1, 3); the chaser, k = 2 steps late,
    # starts at (5, 3). Steps 1-3 aim at (1, 3): where the agent was two steps before its
    # pre-move position (before the first step it "was" at its start). Step 4 starts
    # with the agent at (1, 3.6) and aims at (1, 3.2).
    world = world_with(one_chaser([5.0, 3.0]), n_obstacles=1, obstacle_motion="chase", obstacle_delay=2)
    for _ in range(3):
        step(world, [0.0, 1.0])
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [4.4, 3.0])
    np.testing.assert_allclose(world.state.agent_history[0, :, 0], [[1.0, 3.4], [1.0, 3.2], [1.0, 3.0]])
    step(world, [0.0, 1.0])
    d = np.array([1.0 - 4.4, 3.2 - 3.0])
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [4.4, 3.0] + 0.2 * d / np.linalg.norm(d))


def test_turn_rate_limits_the_change_of_heading():
    # Heading east (last displacement (0.2, 0)); the agent is due north: with 30 degrees
    # per step the chaser turns to 30 degrees, then 60, then 90 (it faces the agent).
    state = one_chaser([1.0, 1.0], vel=(0.2, 0.0))
    world = world_with(state, n_obstacles=1, obstacle_motion="chase", obstacle_turn_rate=30.0)
    step(world)
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [1.0 + 0.2 * math.cos(math.pi / 6), 1.1])
    for _ in range(3):
        before = world.state.obstacle_pos[0, 0].copy()
        step(world)
    heading = np.degrees(np.arctan2(*(world.state.obstacle_pos[0, 0] - before)[::-1]))
    to_agent = np.degrees(np.arctan2(*(np.array([1.0, 3.0]) - before)[::-1]))
    assert heading == pytest.approx(to_agent)


def test_without_a_last_displacement_the_first_turn_is_free():
    state = one_chaser([1.0, 1.0])  # velocity 0: at rest
    world = world_with(state, n_obstacles=1, obstacle_motion="chase", obstacle_turn_rate=1.0)
    step(world)
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [1.0, 1.2])


def test_an_interceptor_leads_its_agent_by_the_time_it_needs():
    # The agent moved +0.2 in x last step (history (0.8, 3)); the interceptor at (1, 1),
    # step 0.2, is 2 m away: 10 steps, so it aims 10 x (0.2, 0) ahead, at (3, 3).
    state = one_chaser([1.0, 1.0], kind=kernels.MOTION_INTERCEPT, history=[[0.8, 3.0]])
    world = world_with(state, n_obstacles=1, obstacle_motion="intercept")
    step(world)
    aim = np.array([3.0, 3.0]) - [1.0, 1.0]
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [1.0, 1.0] + 0.2 * aim / np.linalg.norm(aim))
    # The lead is capped at obstacle_lead_steps: 4 steps ahead, (1.8, 3).
    world = world_with(state, n_obstacles=1, obstacle_motion="intercept", obstacle_lead_steps=4.0)
    step(world)
    aim = np.array([1.8, 3.0]) - [1.0, 1.0]
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [1.0, 1.0] + 0.2 * aim / np.linalg.norm(aim))


def test_a_patrol_loops_through_its_points():
    points = np.array([[[2.0, 1.0], [2.0, 1.5], [1.75, 1.5]]])
    state = one_chaser([2.0, 0.8], kind=kernels.MOTION_PATROL, step=0.3)
    state = dataclasses.replace(
        state,
        obstacle_chases=np.array([[-1]]),
        obstacle_waypoints=points[None],
        obstacle_waypoint=np.array([[0]]),
    )
    world = world_with(state, n_obstacles=1, obstacle_motion="patrol")
    path = []
    for _ in range(6):
        step(world)
        s = world.state
        path.append((s.obstacle_pos[0, 0].round(9).tolist(), int(s.obstacle_waypoint[0, 0])))
    back = 0.3 / math.hypot(0.25, 0.5)  # a step along the way from point 2 back to point 0
    assert path == [
        ([2.0, 1.0], 1),  # point 0 within a step: landed on, point 1 next
        ([2.0, 1.3], 1),
        ([2.0, 1.5], 2),
        ([1.75, 1.5], 0),
        ([round(1.75 + 0.25 * back, 9), round(1.5 - 0.5 * back, 9)], 0),
        ([2.0, 1.0], 1),
    ]


def test_heading_noise_is_seeded_by_the_episode():
    def run(seed, problem):
        state = one_chaser([5.0, 3.0])
        state = dataclasses.replace(state, seed=np.array([seed]), problem=np.array([problem]))
        world = world_with(state, n_obstacles=1, obstacle_motion="chase", obstacle_noise=0.5)
        step(world)
        return world.state.obstacle_pos[0, 0].copy()

    a, b, c = run(1, 0), run(1, 0), run(2, 0)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.linalg.norm(a - [5.0, 3.0]) == pytest.approx(0.2)  # a full step, turned


def test_heading_noise_has_the_configured_spread():
    config = load_domain("dynamic").replace(obstacle_noise=0.3)
    world = World(config)
    world.reset(3, np.arange(400))
    before = world.state.copy()
    world.step(np.zeros((400, 3, 2)))
    chased = np.take_along_axis(before.agent_pos, before.obstacle_chases[..., None], axis=1)
    aim = chased - before.obstacle_pos
    move = world.state.obstacle_pos - before.obstacle_pos
    err = np.arctan2(move[..., 1], move[..., 0]) - np.arctan2(aim[..., 1], aim[..., 0])
    err = (err + np.pi) % (2 * np.pi) - np.pi
    assert abs(err.mean()) < 0.03
    assert err.std() == pytest.approx(0.3, rel=0.1)


def test_noise_does_not_depend_on_the_batch():
    config = load_domain("dynamic").replace(obstacle_noise=0.3)
    big, small = World(config), World(config)
    big.reset(3, np.arange(8))
    small.reset(3, [5])
    for _ in range(10):
        big.step(np.ones((8, 3, 2)))
        small.step(np.ones((1, 3, 2)))
    np.testing.assert_array_equal(big.state.obstacle_pos[5], small.state.obstacle_pos[0])


@pytest.mark.parametrize(
    ("mix", "n", "counts"),
    [
        ({"chase": 1.0}, 10, [0, 10, 0, 0]),
        ({"chase": 0.5, "patrol": 0.5}, 5, [0, 3, 0, 2]),
        ({"chase": 0.5, "intercept": 0.3, "patrol": 0.2}, 12, [0, 6, 4, 2]),
        ({"static": 1 / 3, "chase": 1 / 3, "patrol": 1 / 3}, 4, [2, 1, 0, 1]),
    ],
)
def test_motion_counts_by_largest_remainder(mix, n, counts):
    assert motion_counts(mix, n).tolist() == counts


def test_generated_mix_assigns_kinds_agents_and_steps():
    config = load_domain("large").replace(
        n_obstacles=12,
        obstacle_motion={"chase": 0.5, "intercept": 0.25, "patrol": 0.25},
        obstacle_speed=[0.6, 0.8],
        obstacle_patrol_points=3,
    )
    p = generate_problem(config, 0, 7)
    kind, chases = p["obstacle_kind"], p["obstacle_chases"]
    assert np.bincount(kind, minlength=4).tolist() == [0, 6, 3, 3]
    aims = (kind == kernels.MOTION_CHASE) | (kind == kernels.MOTION_INTERCEPT)
    assert ((chases >= 0) == aims).all()
    fraction = p["obstacle_step"][aims] / p["agent_speed"][chases[aims]]
    assert ((fraction >= 0.6) & (fraction <= 0.8)).all()
    patrol_step = p["obstacle_step"][kind == kernels.MOTION_PATROL] / 0.2  # middle of [0.15, 0.25]
    assert ((patrol_step >= 0.6) & (patrol_step <= 0.8)).all()
    assert p["obstacle_waypoints"].shape == (12, 3, 2)
    assert p["agent_history"].shape == (1, 3, 2)


def test_paper_domains_draw_what_they_always_drew():
    """The new options only add draws after the paper's: a domain that spells out the
    paper's defaults generates the same problem as the built-in one."""
    explicit = load_domain("large").replace(obstacle_motion={"chase": 1.0}, obstacle_speed=[1.0, 1.0])
    for problem in range(3):
        a, b = generate_problem(load_domain("large"), 10, problem), generate_problem(explicit, 10, problem)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"obstacle_motion": "teleport"}, "obstacle_motion: must be one of static, chase, intercept, patrol"),
        ({"obstacle_motion": {"chase": 0.5, "fly": 0.5}}, "obstacle_motion.fly: unknown motion"),
        ({"obstacle_motion": {"chase": 0.5, "patrol": 0.2}}, "the fractions must sum to 1"),
        ({"obstacle_motion": {"chase": -1, "patrol": 2}}, "obstacle_motion.chase: must be a fraction"),
        ({"obstacle_motion": {}}, "an empty mapping"),
        ({"obstacle_speed": [0.0, 1.0]}, "obstacle_speed: must be > 0"),
        ({"obstacle_delay": -1}, "obstacle_delay: must be >= 0"),
        ({"obstacle_turn_rate": 0}, "obstacle_turn_rate: must be > 0"),
        ({"obstacle_turn_rate": 270}, "obstacle_turn_rate: must be <= 180"),
        ({"obstacle_noise": -0.1}, "obstacle_noise: must be >= 0"),
        ({"observation": {"dropout": 1.0}}, "observation.dropout: must be < 1"),
        ({"observation": {"sensing_radius": 0}}, "observation.sensing_radius: must be > 0"),
    ],
)
def test_invalid_opponent_and_sensing_options_are_named(data, message):
    with pytest.raises(DomainError, match=message):
        parse_domain(data, source="d.yaml")


@pytest.mark.parametrize("env_id", ["RoboSoccerAgile-v0", "RoboSoccerCrowd-v0", "RoboSoccerAgilePartial-v0"])
def test_beyond_paper_domains_are_registered_envs_that_pass_check_env(env_id):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    env = gym.make(f"sb3_robosoccer:{env_id}")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3, options={"problem": 1})
    again, _ = env.reset(seed=3, options={"problem": 1})
    np.testing.assert_array_equal(obs, again)  # the seed fixes observation noise too


def test_a_subnormal_last_displacement_counts_as_at_rest():
    """A turn-limited chaser that crept a subnormal distance last step (its squared length
    underflows to 0) turns freely instead of dividing by zero (found on agile at 1024
    worlds by benchmarks/bench_threads.py)."""
    state = one_chaser([1.0, 1.0], vel=(1e-170, 1e-170))
    world = world_with(state, n_obstacles=1, obstacle_motion="chase", obstacle_turn_rate=30.0)
    step(world)
    np.testing.assert_allclose(world.state.obstacle_pos[0, 0], [1.0, 1.2])


def test_agile_runs_long_episodes_of_pinned_agents():
    world = World("agile")
    world.reset(0, np.arange(64))
    joint = np.tile([[1.0, 1.0]], (64, 3, 1))  # everyone runs into the top-right corner
    for _ in range(200):
        world.step(joint)
    assert np.isfinite(world.state.obstacle_pos).all()
