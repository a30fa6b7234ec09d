"""The env core: every adapter takes the same domain forms and arguments, and the team
VecEnv's other team acts through act(state)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from sb3_robosoccer.envs import (
    RoboSoccerEnv,
    RoboSoccerTeamVecEnv,
    RoboSoccerVecEnv,
    RoboSoccerVectorEnv,
    robosoccer_v0,
)
from sb3_robosoccer.envs.core import ProblemDraws, as_state_policy
from sb3_robosoccer.envs.multi_vec_env import MultiDomainVecEnv
from sb3_robosoccer.sim.baselines import baseline_actions, pursuit_actions
from sb3_robosoccer.sim.domains import DomainError, domain_config, domain_to_dict, load_domain
from sb3_robosoccer.sim.world import World


def _adapters() -> dict:
    adapters = {
        "gymnasium": lambda d, **kw: RoboSoccerEnv(d, **kw),
        "vec": lambda d, **kw: RoboSoccerVecEnv(d, 2, **kw),
        "gym_vector": lambda d, **kw: RoboSoccerVectorEnv(2, d, **kw),
        "team": lambda d, **kw: RoboSoccerTeamVecEnv(d, 2, **kw),
    }
    try:
        import pettingzoo  # noqa: F401
    except ModuleNotFoundError:
        return adapters
    adapters["pettingzoo"] = lambda d, **kw: robosoccer_v0.parallel_env(d, **kw)
    return adapters


ADAPTERS = _adapters()


@pytest.fixture(scope="module")
def large_forms(tmp_path_factory) -> list:
    """The large domain as a name, a YAML path, a registered id (two spellings) and a config."""
    path = tmp_path_factory.mktemp("domains") / "large.yaml"
    path.write_text(yaml.safe_dump(domain_to_dict(load_domain("large"))), encoding="utf-8")
    return [
        "large",
        str(path),
        "RoboSoccerLarge-v0",
        "sb3_robosoccer:RoboSoccerLarge-v0",
        load_domain("large"),
    ]


@pytest.mark.parametrize("adapter", sorted(ADAPTERS))
def test_every_adapter_takes_every_domain_form(adapter, large_forms):
    make = ADAPTERS[adapter]
    configs = [make(form).config for form in large_forms]
    assert all(c == configs[0] for c in configs) and configs[0].n_agents == load_domain("large").n_agents


def test_the_multi_domain_vec_env_takes_every_domain_form(large_forms):
    venv = MultiDomainVecEnv(large_forms, n_envs=len(large_forms))
    assert len({c.n_agents for c in venv.configs}) == 1 and venv.configs[0].name == "large"


@pytest.mark.parametrize("adapter", sorted(ADAPTERS))
def test_every_adapter_names_the_bad_domain_and_the_bad_render_mode(adapter):
    make = ADAPTERS[adapter]
    with pytest.raises(DomainError, match=r"unknown domain 'CartPole-v1'.*registered env id"):
        make("CartPole-v1")
    with pytest.raises(ValueError, match="render_mode must be None or 'rgb_array', got 'human'"):
        make("simple", render_mode="human")


def test_domain_config_keeps_the_file_errors():
    with pytest.raises(DomainError, match="no such domain file"):
        domain_config("missing.yaml")


def test_problem_draws_are_the_single_envs_draws():
    env, draws = RoboSoccerEnv("simple"), ProblemDraws(2)
    _, info = env.reset(seed=5)
    assert draws.draw(1, 5) == (info["seed"], info["problem"])
    _, info = env.reset()
    assert draws.draw(1) == (info["seed"], info["problem"])
    _, info = env.reset(options={"problem": 3})
    assert info == {"seed": 5, "problem": 3} and draws.draw(1, options={"problem": 3}) == (5, 3)
    assert draws.rngs[0] is None  # world 0 never drew


def test_team_policies_are_state_policies():
    world = World("dynamic")
    state = world.reset(3, [0, 1])

    class Half:
        def act(self, state):
            return 0.5 * baseline_actions(state)

    half = Half()
    assert as_state_policy(half, pursuit_actions) is half
    np.testing.assert_array_equal(
        as_state_policy(baseline_actions, pursuit_actions).act(state), baseline_actions(state)
    )
    np.testing.assert_array_equal(as_state_policy(None, baseline_actions).act(state), baseline_actions(state))
    with pytest.raises(TypeError, match="callable\\(state\\) or have act\\(state\\)"):
        as_state_policy(3, baseline_actions)


def test_team_vec_env_plays_a_callable_and_an_act_object_alike():
    config = load_domain("agile").replace(obstacle_control="external")

    class Pursuit:
        def act(self, state):
            return pursuit_actions(state)

    runs = []
    for policy in (pursuit_actions, Pursuit(), None, lambda state: 0.0 * pursuit_actions(state)):
        venv = RoboSoccerTeamVecEnv(config, 2, opponent_policy=policy)
        venv.seed(4)
        obs = [venv.reset()]
        actions = np.full((venv.num_envs, 2), 0.3, dtype=np.float32)
        for _ in range(5):
            obs.append(venv.step(actions)[0])
        runs.append(np.stack(obs))
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])
    assert not np.array_equal(runs[0], runs[3])  # the opponents' policy is played


@pytest.mark.parametrize("n_envs", [1.5, True, "8", 0, -2])
def test_a_number_of_envs_is_a_whole_number_of_at_least_one(n_envs):
    from sb3_robosoccer import make_team_vec_env, make_vec_env

    for make in (make_vec_env, make_team_vec_env):
        with pytest.raises(ValueError, match=r"^n_envs must be a whole number >= 1, got "):
            make("dynamic", n_envs=n_envs)
    assert make_team_vec_env("dynamic", n_envs=np.int64(2), seed=10).num_envs == 6


def test_the_team_vec_env_and_the_parallel_env_play_the_same_members():
    """One teams' step under both multi-agent adapters: the same problem, actions, rewards,
    ends and counts for every member in play, until the world's episode ends."""
    pytest.importorskip("pettingzoo")
    config = load_domain("agile").replace(obstacle_control="external", horizon=60)
    venv = RoboSoccerTeamVecEnv(config, 1)
    venv.seed(3)
    venv.reset()
    parallel = robosoccer_v0.parallel_env(config)
    parallel.reset(seed=3)
    rng = np.random.default_rng(0)
    while parallel.agents:
        actions = rng.uniform(-1, 1, (config.n_agents, 2))
        named = {f"agent_{a}": actions[a] for a in range(config.n_agents)}
        opponents = parallel.possible_agents[config.n_agents :]
        named.update(zip(opponents, pursuit_actions(venv.world.state)[0], strict=True))
        _, rewards, terms, truncs, infos = parallel.step({n: named[n] for n in parallel.agents})
        _, slot_rewards, dones, slot_infos = venv.step(actions)
        for name in rewards:
            if name.startswith("agent_"):
                a = int(name.split("_")[1])
                assert rewards[name] == pytest.approx(slot_rewards[a], rel=1e-6)
                assert (terms[name] or truncs[name]) == bool(dones[a])
                assert infos[name]["collisions"] == slot_infos[a]["collisions"]
    assert venv.world.state.t[0] == 0  # the team VecEnv reset its world when the episode ended


def test_external_control_without_opponents_steps_both_multi_agent_adapters():
    config = load_domain("dynamic").replace(obstacle_control="external", n_obstacles=0)
    venv = RoboSoccerTeamVecEnv(config, 2)
    venv.reset()
    assert venv.step(np.zeros((6, 2)))[1].shape == (6,)
    if "pettingzoo" in ADAPTERS:
        env = robosoccer_v0.parallel_env(config)
        env.reset(seed=1)
        assert env.possible_agents == ["agent_0", "agent_1", "agent_2"]
        assert set(env.step({a: np.ones(2) for a in env.agents})[1]) == set(env.possible_agents)
