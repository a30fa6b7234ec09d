"""The compiled world step and observations equal a plain numpy reference, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import reference_world as ref
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import World, entity_distances, transition

# Domains that exercise every branch: static and chasing obstacles, several agents, both
# rewards and observation modes, fewer entities than observation slots.
CASES = {
    "simple": load_domain("simple"),
    "large": load_domain("large"),
    "dynamic-relative-score": load_domain("dynamic").replace(
        observation={"mode": "relative"}, reward={"mode": "score"}
    ),
    "large-route": load_domain("large").replace(reward={"mode": "score", "progress": "route"}),
    "few-entities": load_domain("large").replace(n_obstacles=1, n_targets=2, observation={"n_closest": 10}),
    "crowded-teams": load_domain("large").replace(n_agents=6, n_targets=3, observation={"n_closest": 4}),
}


def _episode(config, seed: int, n_worlds: int = 24, steps: int = 120):
    """States along an episode with random actions, some far outside the unit disc."""
    world = World(config)
    world.reset(seed, np.arange(n_worlds))
    rng = np.random.default_rng(seed)
    state = world.state
    for _ in range(steps):
        actions = rng.uniform(-1.5, 1.5, size=state.agent_pos.shape)
        yield state, actions
        state, _, _ = transition(config, state, actions)


@pytest.mark.parametrize("name", sorted(CASES))
def test_step_matches_the_numpy_reference(name):
    config = CASES[name]
    for state, actions in _episode(config, seed=3):
        nxt, events, ent = transition(config, state, actions)
        r_next, reward, reached, collided, clearance, step_length, dist, valid = ref.transition(
            config, state, actions
        )
        for field in ("agent_pos", "obstacle_pos", "agent_progress", "t"):
            np.testing.assert_array_equal(getattr(nxt, field), getattr(r_next, field), err_msg=field)
        np.testing.assert_array_equal(events.reward, reward)
        np.testing.assert_array_equal(events.reached, reached)
        np.testing.assert_array_equal(events.collided, collided)
        np.testing.assert_array_equal(events.clearance, clearance)
        np.testing.assert_array_equal(events.step_length, step_length)
        np.testing.assert_array_equal(ent.dist, dist)
        np.testing.assert_array_equal(ent.valid, valid)
        # The observation from the step's entities (selection reused) and from scratch.
        expected = ref.observe(config, nxt)
        np.testing.assert_array_equal(observe(config, nxt, ent), expected)
        np.testing.assert_array_equal(observe(config, nxt, entity_distances(config, nxt)), expected)
        np.testing.assert_array_equal(observe(config, nxt, ent, agents=slice(1, None)), expected[:, 1:])


def test_ties_are_broken_by_entity_order():
    """Chasers that pile onto their agent sit at one point: equal distances, different radii."""
    config = load_domain("large")
    world = World(config)
    world.reset(0, [0])
    state = world.state
    state.obstacle_pos[0, 3] = state.obstacle_pos[0, 7] = [4.0, 3.0]
    state.obstacle_radius[0, 3], state.obstacle_radius[0, 7] = 0.45, 0.21
    state.agent_pos[0, 0] = [4.0, 3.05]  # both are the agent's two closest entities
    ent = entity_distances(config, state)
    assert ent.dist[0, 0, 3] == ent.dist[0, 0, 7]
    obs = observe(config, state, ent)
    np.testing.assert_array_equal(obs, ref.observe(config, state))
    slots = obs[0, 0, 4:].reshape(-1, 4)
    s = 2 / config.field.length
    np.testing.assert_allclose(slots[:2, 2], [0.45 * s, 0.21 * s], rtol=1e-6)  # obstacle 3 first
    # The paper reward sums over the same set whichever way the tie is listed.
    _, events, _ = transition(config, state, np.zeros_like(state.agent_pos))
    _, reward, *_ = ref.transition(config, state, np.zeros_like(state.agent_pos))
    np.testing.assert_array_equal(events.reward, reward)


def test_only_observed_agents_get_rewards():
    config = load_domain("large")
    world = World(config)
    world.reset(1, np.arange(5))
    state = world.state
    actions = np.zeros_like(state.agent_pos)
    _, full, _ = transition(config, state, actions)
    _, part, ent = transition(config, state, actions, observed=slice(0, 1))
    np.testing.assert_array_equal(part.reward[:, 0], full.reward[:, 0])
    assert np.isnan(part.reward[:, 1:]).all()
    assert (ent.nearest[:, 1:, 0] == -2).all()  # not selected: observe selects itself
    np.testing.assert_array_equal(part.collided, full.collided)


@st.composite
def tied_states(draw):
    """A problem with entities snapped onto each other: exact distance ties, overlaps,
    agents on targets and done agents, then a random step."""
    config = draw(st.sampled_from([CASES["large"], CASES["crowded-teams"], CASES["dynamic-relative-score"]]))
    world = World(config)
    world.reset(draw(st.integers(0, 2**31)), [draw(st.integers(0, 2**20))])
    state = world.state
    O, A, M = state.obstacle_radius.shape[1], state.agent_radius.shape[1], state.target_pos.shape[1]
    points = [state.agent_pos[0, 0].copy(), state.target_pos[0, 0].copy(), np.array([4.5, 3.0])]
    for o in draw(st.lists(st.integers(0, O - 1), max_size=O)):
        state.obstacle_pos[0, o] = points[draw(st.integers(0, 2))]
    for a in draw(st.lists(st.integers(0, A - 1), max_size=A)):
        state.agent_pos[0, a] = state.target_pos[0, draw(st.integers(0, M - 1))]
    for a in draw(st.lists(st.integers(0, A - 1), max_size=A - 1)):
        state.agent_progress[0, a] = draw(st.integers(0, M))
    actions = draw(arrays(np.float64, (1, A, 2), elements=st.floats(-2, 2, allow_nan=False)))
    return config, state, actions


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(tied_states())
def test_ties_overlaps_and_done_agents_match_the_reference(case):
    config, state, actions = case
    nxt, events, ent = transition(config, state, actions)
    r_next, reward, reached, collided, clearance, step_length, dist, valid = ref.transition(
        config, state, actions
    )
    np.testing.assert_array_equal(nxt.agent_pos, r_next.agent_pos)
    np.testing.assert_array_equal(nxt.obstacle_pos, r_next.obstacle_pos)
    np.testing.assert_array_equal(nxt.agent_progress, r_next.agent_progress)
    np.testing.assert_array_equal(events.reward, reward)
    np.testing.assert_array_equal(events.collided, collided)
    np.testing.assert_array_equal(events.clearance, clearance)
    np.testing.assert_array_equal(ent.valid, valid)
    np.testing.assert_array_equal(observe(config, nxt, ent), ref.observe(config, nxt))
    np.testing.assert_array_equal(
        observe(config, state, entity_distances(config, state)), ref.observe(config, state)
    )


def test_parallel_kernels_give_the_same_numbers_on_any_thread_count():
    import numba

    from sb3_robosoccer.sim import kernels
    from sb3_robosoccer.sim.baselines import baseline_actions
    from sb3_robosoccer.sim.observation import observe
    from sb3_robosoccer.sim.world import World

    config = World("agile_partial").config
    B = kernels.PARALLEL_MIN_WORLDS + 3
    runs = []
    for threads in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(threads)
        try:
            world = World(config)
            world.reset(5, np.arange(B))
            out = []
            for _ in range(15):
                events = world.step(baseline_actions(world.state) + 0.3)
                out += [
                    events.reward,
                    world.state.obstacle_pos,
                    observe(config, world.state, world.entities()),
                ]
            runs.append(out)
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)


def test_one_cpu_runs_the_serial_kernels(monkeypatch):
    """Threads pinned to one CPU wait for each other's time slices: never go parallel there."""
    import numba

    from sb3_robosoccer.sim import kernels

    monkeypatch.setattr(numba, "get_num_threads", lambda: 2)
    big = kernels.PARALLEL_MIN_WORLDS
    monkeypatch.setattr(kernels, "_cpus", lambda: 2)
    assert kernels.over_worlds("s", "p", big) == "p" and kernels.over_worlds("s", "p", big - 1) == "s"
    monkeypatch.setattr(kernels, "_cpus", lambda: 1)
    assert kernels.over_worlds("s", "p", big) == "s"


@pytest.mark.parametrize(
    "env, expected",
    [({}, "3000"), ({"OMP_WAIT_POLICY": "PASSIVE"}, None), ({"GOMP_SPINCOUNT": "10"}, "10")],
)
def test_the_kernels_set_a_short_openmp_spin_unless_the_environment_chooses(env, expected):
    import os
    import subprocess
    import sys

    clean = {k: v for k, v in os.environ.items() if k not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
    code = "import os, sb3_robosoccer.sim.kernels; print(os.environ.get('GOMP_SPINCOUNT'))"
    done = subprocess.run([sys.executable, "-c", code], env={**clean, **env}, capture_output=True, text=True)
    assert done.stdout.strip() == str(expected)
