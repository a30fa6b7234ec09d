"""Property-based tests (hypothesis) of the world's invariants."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.observation import observation_bounds, observe
from sb3_robosoccer.sim.world import World

DOMAINS = {name: load_domain(name) for name in ("simple", "dynamic", "large")}
finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
SETTINGS = settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)


@st.composite
def episodes(draw):
    name = draw(st.sampled_from(sorted(DOMAINS)))
    config = DOMAINS[name]
    seed = draw(st.integers(0, 2**32 - 1))
    problem = draw(st.integers(0, 2**20))
    steps = draw(st.integers(1, 12))
    actions = draw(arrays(np.float64, (steps, 1, config.n_agents, 2), elements=finite))
    return config, seed, problem, actions


@SETTINGS
@given(episodes())
def test_step_invariants(case):
    config, seed, problem, actions = case
    world = World(config)
    world.reset(seed, [problem])
    low, high = observation_bounds(config)
    for action in actions:
        before = world.get_state()
        events = world.step(action)
        state = world.state
        f = config.field
        # in the field, never farther than the step length, frozen once done
        assert (state.agent_pos[..., 0] >= 0).all() and (state.agent_pos[..., 0] <= f.length).all()
        assert (state.agent_pos[..., 1] >= 0).all() and (state.agent_pos[..., 1] <= f.width).all()
        moved = np.linalg.norm(state.agent_pos - before.agent_pos, axis=-1)
        assert (moved <= before.agent_speed + 1e-12).all()
        assert (moved[before.done] == 0).all()
        # obstacles move at most their chased agent's speed, static ones not at all
        om = np.linalg.norm(state.obstacle_pos - before.obstacle_pos, axis=-1)
        assert (om[before.obstacle_chases < 0] == 0).all()
        assert (om <= before.agent_speed.max() + 1e-12).all()
        # events are consistent
        assert np.isfinite(events.reward).all()
        assert (events.collided == (events.in_play & (events.clearance < 0))).all()
        assert (events.reward[~events.in_play] == 0).all()
        assert (state.agent_progress >= before.agent_progress).all()
        assert (state.agent_progress - before.agent_progress <= 1).all()
        assert (state.agent_progress <= config.n_targets).all()
        obs = observe(config, state, world.entities())
        assert np.isfinite(obs).all() and (obs >= low).all() and (obs <= high).all()


@SETTINGS
@given(episodes(), st.integers(1, 6))
def test_scoring_candidates_equals_stepping_them(case, k):
    config, seed, problem, actions = case
    world = World(config)
    world.reset(seed, [problem])
    for action in actions[:-1]:
        world.step(action)
    rng = np.random.default_rng(seed % 1000)
    candidates = rng.uniform(-2, 2, size=(1, k, config.n_agents, 2))
    saved = world.get_state()
    scores = world.score_actions(candidates)
    for j in range(k):
        world.set_state(saved)
        np.testing.assert_allclose(world.step(candidates[:, j]).reward, scores[:, j], rtol=1e-12)


@SETTINGS
@given(st.sampled_from(sorted(DOMAINS)), st.lists(st.integers(0, 10**6), min_size=1, max_size=6))
def test_batched_step_equals_steps_of_single_worlds(name, problems):
    config = DOMAINS[name]
    batch = World(config)
    batch.reset(7, problems)
    singles = []
    for i in problems:
        w = World(config)
        w.reset(7, [i])
        singles.append(w)
    rng = np.random.default_rng(len(problems))
    for _ in range(5):
        actions = rng.uniform(-1, 1, size=(len(problems), config.n_agents, 2))
        events = batch.step(actions)
        for b, w in enumerate(singles):
            e = w.step(actions[b : b + 1])
            np.testing.assert_array_equal(e.reward[0], events.reward[b])
            np.testing.assert_array_equal(w.state.agent_pos[0], batch.state.agent_pos[b])
            np.testing.assert_array_equal(w.state.obstacle_pos[0], batch.state.obstacle_pos[b])
