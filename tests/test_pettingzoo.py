"""The PettingZoo ParallelEnv: PettingZoo's own checks, done agents leaving, the same world."""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test  # noqa: E402

from sb3_robosoccer import RoboSoccerEnv, World, baseline_actions, robosoccer_v0
from sb3_robosoccer.planners import MissingExtraError  # noqa: E402
from sb3_robosoccer.sim.domains import load_domain

EXTERNAL = load_domain("agile").replace(obstacle_control="external", observation={"mode": "relative"})


@pytest.mark.parametrize("domain", ["simple", "large", "agile_partial", EXTERNAL], ids=str)
def test_pettingzoo_api_and_seed_tests_pass(domain):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo's warnings are failures here
        parallel_api_test(robosoccer_v0.parallel_env(domain), num_cycles=250)
    parallel_seed_test(lambda: robosoccer_v0.parallel_env(domain), num_cycles=50)


def test_parallel_to_aec_passes_the_aec_api_test():
    api_test(robosoccer_v0.env("dynamic"), num_cycles=50)


def test_agents_and_opponents_have_their_own_spaces():
    env = robosoccer_v0.parallel_env(EXTERNAL)
    assert env.possible_agents[:3] == ["agent_0", "agent_1", "agent_2"]
    assert env.possible_agents[3:] == [f"opponent_{o}" for o in range(12)]
    assert env.observation_space("agent_0").shape == (57,)  # relative mode, N = 10
    assert env.observation_space("opponent_0").shape == (25,)
    assert env.observation_space("agent_1") is env.observation_space("agent_1")
    with pytest.raises(KeyError, match="unknown agent"):
        env.observation_space("agent_9")


def test_the_parallel_env_steps_the_batched_world_and_done_agents_leave():
    env = robosoccer_v0.parallel_env("dynamic")
    obs, infos = env.reset(seed=10, options={"problem": 3})
    world = World("dynamic")
    world.reset(10, [3])
    assert infos["agent_0"] == {"seed": 10, "problem": 3}
    totals = {name: [0, 0] for name in env.possible_agents}
    left = []
    while env.agents:
        live = list(env.agents)
        actions = {n: baseline_actions(env.world.state)[0, int(n[-1])] for n in live}
        obs, rewards, terms, truncs, infos = env.step(actions)
        events = world.step(baseline_actions(world.state))
        assert set(obs) == set(rewards) == set(terms) == set(infos) == set(live)
        for name in live:
            a = int(name[-1])
            assert rewards[name] == pytest.approx(events.reward[0, a])
            totals[name][0] += infos[name]["targets_reached"]
            totals[name][1] += infos[name]["collisions"]
            if terms[name]:
                left.append(name)
                assert name not in env.agents
        np.testing.assert_array_equal(env.world.state.agent_pos, world.state.agent_pos)
    assert [t[0] for t in totals.values()] == list(world.state.agent_progress[0])
    assert left  # the baseline finishes this problem's agents before the horizon
    assert int(env.world.state.t[0]) < 200


def test_truncation_at_the_horizon_and_reset_options_like_the_gymnasium_env():
    env = robosoccer_v0.parallel_env("simple")
    obs, _ = env.reset(seed=11, options={"problem": 5})
    single = RoboSoccerEnv("simple")
    ref, _ = single.reset(seed=11, options={"problem": 5})
    np.testing.assert_array_equal(obs["agent_0"], ref)
    for _ in range(199):
        _, _, terms, truncs, _ = env.step({"agent_0": np.zeros(2, np.float32)})
        assert not truncs["agent_0"] and not terms["agent_0"]
    _, _, terms, truncs, _ = env.step({"agent_0": np.zeros(2, np.float32)})
    assert truncs == {"agent_0": True} and terms == {"agent_0": False} and env.agents == []


def test_render_rgb_array_and_bad_input():
    env = robosoccer_v0.parallel_env("large", render_mode="rgb_array")
    env.reset(seed=10)
    env.step({n: np.ones(2) for n in env.agents})
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    with pytest.raises(KeyError, match="unknown agents"):
        env.step({"agent_7": np.zeros(2)})
    with pytest.raises(ValueError, match="render_mode"):
        robosoccer_v0.parallel_env("large", render_mode="human")


def test_opponents_as_agents_get_pursuit_rewards_and_leave_with_their_agent():
    env = robosoccer_v0.parallel_env(EXTERNAL)
    env.reset(seed=10, options={"problem": 0})
    chased = env.world.state.obstacle_chases[0]
    contacts = 0
    while env.agents:
        state = env.world.state
        actions = {}
        for name in env.agents:
            kind, index = name.split("_")
            if kind == "agent":
                actions[name] = baseline_actions(state)[0, int(index)]
            else:  # straight at its agent
                c = chased[int(index)]
                actions[name] = state.agent_pos[0, c] - state.obstacle_pos[0, int(index)]
        _, rewards, terms, _, infos = env.step(actions)
        for name, info in infos.items():
            if name.startswith("opponent"):
                contacts += info["contact"]
                agent = f"agent_{chased[int(name.split('_')[1])]}"
                assert terms[name] == bool(env.world.state.done[0, int(agent[-1])])
    assert contacts > 0


def test_without_pettingzoo_the_constructor_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pettingzoo", None)
    monkeypatch.delitem(sys.modules, "sb3_robosoccer.envs.pettingzoo_env", raising=False)
    with pytest.raises(MissingExtraError, match=r'pip install "sb3-robosoccer\[team\]"'):
        robosoccer_v0.parallel_env("large")
