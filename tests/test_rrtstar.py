"""RRT* / RRTConnect replanning (OMPL) as a team policy."""

from __future__ import annotations

import importlib
import math
import sys

import numpy as np
import pytest

pytest.importorskip("ompl")

from conftest import build_state  # noqa: E402

from sb3_robosoccer.evaluation.runner import evaluate, evaluate_state
from sb3_robosoccer.planners.rrtstar import RRTStarPolicy, segment_free  # noqa: E402
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import load_domain

ONE_TARGET = load_domain("simple").replace(n_targets=1, n_obstacles=1)


def blocked_state():
    """An agent (r 0.1) at x = 1, its target at x = 5, a disc (r 0.5) in between at x = 3."""
    return build_state([[1.0, 3.0]], [[5.0, 3.0]], obstacle_pos=[[3.0, 3.0]], obstacle_radius=[0.5])


def enclosed_state():
    """The target inside a closed ring of 12 discs (r 0.35 at 0.8 m: gaps of -0.28 m)."""
    angles = np.arange(12) * 2 * np.pi / 12
    ring = np.stack([5.0 + 0.8 * np.cos(angles), 3.0 + 0.8 * np.sin(angles)], axis=1)
    return build_state([[1.0, 3.0]], [[5.0, 3.0]], obstacle_pos=ring, obstacle_radius=np.full(12, 0.35))


@pytest.mark.parametrize(
    "kwargs, name",
    [({}, "rrtstar"), ({"planner": "rrtconnect"}, "rrtconnect"), ({"time_limit_ms": 50}, "rrtstar_50ms")],
)
def test_a_blocking_disc_is_planned_around(kwargs, name):
    policy = RRTStarPolicy(ONE_TARGET, **kwargs)
    assert policy.name == name
    row = evaluate_state(policy, ONE_TARGET, blocked_state()).iloc[0]
    assert row.targets_reached == 1 and row.collisions == 0 and row.min_clearance > 0
    assert row.policy == name
    assert policy.plans > 0 and policy.failures == 0
    # The disc really blocks: the straight line drives through it.
    assert evaluate_state(TargetToTargetPolicy(), ONE_TARGET, blocked_state()).iloc[0].collisions > 0


def test_episodes_have_the_baseline_columns():
    ours = evaluate(RRTStarPolicy("simple"), "simple", seeds=(10,), problems=2)
    base = evaluate(TargetToTargetPolicy(), "simple", seeds=(10,), problems=2)
    assert list(ours.columns) == list(base.columns)
    assert (ours.policy == "rrtstar").all() and np.isfinite(ours.decision_ms).all()
    assert (ours.targets_reached == 3).all()


def test_done_agents_get_zero_actions():
    state = build_state([[1.0, 1.0], [4.0, 4.0]], [[8.0, 5.0]], progress=[1, 0])
    actions = RRTStarPolicy(ONE_TARGET)(None, state)
    assert actions.shape == (1, 2, 2)
    assert np.array_equal(actions[0, 0], [0.0, 0.0])
    assert np.linalg.norm(actions[0, 1]) == pytest.approx(1.0)


def test_no_path_falls_back_to_the_straight_line_and_counts_a_failure():
    domain = load_domain("simple").replace(n_targets=1, n_obstacles=12)
    state = enclosed_state()
    policy = RRTStarPolicy(domain, max_checks=300)
    actions = policy(None, state)
    assert (policy.plans, policy.failures) == (1, 1)
    assert actions[0, 0] == pytest.approx([1.0, 0.0])  # straight at the target
    stop = RRTStarPolicy(domain, planner="rrtconnect", max_time_ms=5, fallback="stop")
    assert np.array_equal(stop(None, state), np.zeros((1, 1, 2))) and stop.failures == 1


def test_a_start_in_collision_does_not_crash():
    # The agent overlaps the disc (gap -0.2): it plans from there and leaves it.
    state = build_state([[2.6, 3.0]], [[5.0, 3.0]], obstacle_pos=[[3.0, 3.0]], obstacle_radius=[0.5])
    for rule in ("ignore", "shrink"):
        policy = RRTStarPolicy(ONE_TARGET, start_overlap=rule)
        actions = policy(None, state)
        assert policy.start_overlaps == 1 and np.isfinite(actions).all()
        assert 0 < np.linalg.norm(actions) <= 1 + 1e-12
    # Shrink: the path may not go deeper, so the agent does not move toward the centre.
    assert actions[0, 0, 0] <= 1e-3


def test_the_last_step_stops_at_the_reach_disc():
    # 0.1 m short of the reach radius 0.35, at 0.2 m per step: half a step, then reached.
    state = build_state([[4.55, 3.0]], [[5.0, 3.0]])
    actions = RRTStarPolicy(ONE_TARGET.replace(n_obstacles=0))(None, state)
    assert np.linalg.norm(actions) == pytest.approx(0.5, abs=1e-5)
    assert actions[0, 0] == pytest.approx([0.5, 0.0], abs=1e-5)


def test_first_solution_mode_repeats():
    # A generous time cap: the motion-check cap (deterministic) is what stops a plan.
    cols = ["collisions", "targets_reached", "steps", "path_length", "min_clearance"]
    runs = [
        evaluate(RRTStarPolicy("dynamic", max_time_ms=1000), "dynamic", seeds=(10,), problems=n)[cols]
        for n in (2, 3)
    ]
    assert runs[0].equals(runs[1].iloc[:2])


def test_segment_check_is_exact():
    r = 0.5
    disc = [(0.0, 0.0, r, r * r)]
    eps = 1e-9
    assert segment_free(disc, -1.0, r + eps, 1.0, r + eps)  # passes just above
    assert not segment_free(disc, -1.0, r - eps, 1.0, r - eps)  # grazes it
    assert not segment_free(disc, -1.0, 0.0, -r + eps, 0.0)  # ends inside
    assert segment_free(disc, -1.0, 0.0, -r - eps, 0.0)  # ends short of it
    assert segment_free(disc, 0.6, 0.6, 0.6, 0.6)  # a point outside
    assert not segment_free(disc, 0.1, 0.1, 0.1, 0.1)  # a point inside
    # A diagonal at distance r * (1 + 1e-6) from the centre.
    d = r * (1 + 1e-6) * math.sqrt(2)
    assert segment_free(disc, d - 1.0, 1.0, d + 1.0, -1.0)


def test_bad_arguments_are_errors():
    with pytest.raises(ValueError, match="planner"):
        RRTStarPolicy("simple", planner="prm")
    with pytest.raises(ValueError, match="time_limit_ms"):
        RRTStarPolicy("simple", time_limit_ms=0)
    with pytest.raises(ValueError, match="fallback"):
        RRTStarPolicy("simple", fallback="teleport")


def test_without_ompl_the_import_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)
    monkeypatch.delitem(sys.modules, "sb3_robosoccer.planners.rrtstar")
    with pytest.raises(ImportError, match=r"sb3-robosoccer\[classical\]"):
        importlib.import_module("sb3_robosoccer.planners.rrtstar")
