"""The PettingZoo ``ParallelEnv``: every agent of one world, each with its own spaces.

``from sb3_robosoccer import robosoccer_v0; env = robosoccer_v0.parallel_env(domain="large")``
(:mod:`sb3_robosoccer.envs.robosoccer_v0`). It needs the ``team`` extra
(``pip install "sb3-robosoccer[team]"``: PettingZoo).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from sb3_robosoccer.envs.core import (
    METADATA,
    ProblemDraws,
    Teams,
    Trails,
    check_render_mode,
    member_infos,
    member_names,
    observe_team,
    render_with_trails,
)
from sb3_robosoccer.envs.core import action_space as action_box
from sb3_robosoccer.envs.core import observation_space as observation_box
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.world import World

__all__ = ["RoboSoccerParallelEnv", "agent_names", "make_supersuit_vec_env", "opponent_names"]

#: What ``step`` returns: observations, rewards, terminations, truncations and infos by name.
_StepReturn = tuple[
    dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool], dict[str, dict[str, Any]]
]


def agent_names(config: DomainConfig) -> list[str]:
    """``agent_0 .. agent_{A-1}``: the names of a domain's agents (world index order)."""
    return member_names(config)["agents"]


def opponent_names(config: DomainConfig) -> list[str]:
    """``opponent_0 ..``: the opponents as agents (``obstacle_control: external``), else none."""
    return member_names(config).get("opponents", [])


class RoboSoccerParallelEnv(ParallelEnv):
    """
    ## Description

    One world of a domain (:mod:`sb3_robosoccer.sim.world`), every agent controlled: agent
    ``agent_i`` is agent ``i`` of the world, acting on its own observation (teammates in
    play, opponents and the targets other than its current one are obstacle entities),
    all acting at once. With ``obstacle_control: external`` in the domain the opponents
    are a second team, ``opponent_0 .. opponent_{O-1}``, that pursues it.

    ## Action Spaces

    ``Box(-1, 1, (2,), float32)`` for every agent and opponent: the displacement as a
    fraction of its step length, clipped radially (any finite vector is accepted).

    ## Observation Spaces

    An agent: the domain's observation (any mode, partial observability included;
    :mod:`sb3_robosoccer.sim.observation`). An opponent: the opponents' egocentric layout
    (:func:`sb3_robosoccer.sim.observation.observe_opponents`).

    ## Rewards

    An agent: the domain's reward (paper eq. 1 or the score reward). An opponent: the
    pursuit reward (:func:`sb3_robosoccer.sim.world.pursuit_rewards`): ``pursuit_contact``
    per step that ends in contact with its agent, plus ``pursuit_progress`` per own step
    length of distance closed.

    ## Starting State

    As :class:`~sb3_robosoccer.RoboSoccerEnv`: ``reset(seed=s, options={"problem": i})``
    loads problem ``i`` of seed ``s``; a reset without ``"problem"`` draws one from the
    env's generator. Other option keys are ignored (PettingZoo's API test passes some).

    ## Episode End

    An agent that reached all its targets is terminated and leaves ``agents`` (from then
    on it neither moves nor counts as an obstacle); an opponent is terminated when its
    agent is (it stands still from then on). Everyone still in play is truncated at the
    horizon. The dicts a step returns hold the agents that were in ``agents`` before it.
    ``infos[agent]``: ``targets_reached`` and ``collisions`` of the step (0 or 1),
    ``clearance`` (metres), the episode's ``seed`` and ``problem``; an opponent's:
    ``contact`` (0 or 1), ``seed``, ``problem``.

    ## Arguments

    - ``domain``: a domain name, YAML path, registered env id or
      :class:`~sb3_robosoccer.sim.domains.DomainConfig`.
    - ``render_mode``: ``None`` or ``"rgb_array"``.

    ## Version History

    - v0: initial release.
    """

    metadata = {"name": "robosoccer_v0", **METADATA}

    def __init__(self, domain: str | DomainConfig = "simple", render_mode: str | None = None) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.config = domain_config(domain)
        self.world = World(self.config)
        names = member_names(self.config)
        #: (name, team, index in the team) of every member, in ``possible_agents`` order.
        self._members = [(name, team, m) for team in names for m, name in enumerate(names[team])]
        self.possible_agents = [name for name, _, _ in self._members]
        self.agents: list[str] = []
        # One observation space per team, shared by its members (PettingZoo wants the same
        # object every time), and one action space per member.
        boxes = {team: observation_box(self.config, team) for team in names}
        self._observation_spaces = {name: boxes[team] for name, team, _ in self._members}
        self._action_spaces = {name: action_box() for name in self.possible_agents}
        self._teams = Teams(self.config, tuple(names))
        self._draws = ProblemDraws(1)
        self._episode: tuple[int, int] = (0, 0)
        self.trails = Trails()

    def observation_space(self, agent: str) -> spaces.Box:
        return self._space(self._observation_spaces, agent)

    def action_space(self, agent: str) -> spaces.Box:
        return self._space(self._action_spaces, agent)

    # -- PettingZoo API ---------------------------------------------------------------------
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        wanted = {k: v for k, v in (options or {}).items() if k == "problem"}
        problem_seed, problem = self._draws.draw(0, seed, wanted)
        self.trails.restart(self.world.reset(problem_seed, [problem]))
        self._teams.restart(self.world.state)
        self._episode = (problem_seed, problem)
        self.agents = self._in_play()
        info = {"seed": problem_seed, "problem": problem}
        return self._observations(self.agents), {name: dict(info) for name in self.agents}

    def step(self, actions: dict[str, np.ndarray]) -> _StepReturn:
        if self.world.state is None or not self.agents:
            raise RuntimeError("call reset() before step(): no agent is in play")
        unknown = set(actions) - set(self.possible_agents)
        if unknown:
            raise KeyError(
                f"unknown agents {sorted(unknown)}: expected some of {', '.join(self.possible_agents)}"
            )
        live = list(self.agents)
        step = self._teams.step(self.world, self._joint(actions))
        self.trails.record(self.world.state)
        seed, problem = self._episode
        columns = {  # per team, as lists: cheaper to index than numpy's scalars
            team: (
                *(array[0].tolist() for array in (part.live, part.rewards, part.terminated, part.truncated)),
                member_infos(part, **part.measures, seed=seed, problem=problem),
            )
            for team, part in step.members.items()
        }
        rewards, terminations, truncations, infos = {}, {}, {}, {}
        for name, team, m in self._members:
            in_play, reward, terminated, truncated, info = columns[team]
            if in_play[m]:
                rewards[name], terminations[name], truncations[name] = reward[m], terminated[m], truncated[m]
                infos[name] = info[m]
        self.agents = self._in_play()
        return self._observations(live), rewards, terminations, truncations, infos

    def render(self) -> np.ndarray | None:
        return render_with_trails(self)

    def close(self) -> None:
        pass

    def state(self) -> np.ndarray:
        """The global state: every agent's observation, then every opponent's, flattened."""
        return np.concatenate(list(self._observations(self.possible_agents).values()))

    # -- helpers ------------------------------------------------------------------------------
    def _space(self, table: dict[str, spaces.Box], agent: str) -> spaces.Box:
        try:
            return table[agent]
        except KeyError:
            expected = ", ".join(self.possible_agents)
            raise KeyError(f"unknown agent {agent!r}: expected one of {expected}") from None

    def _in_play(self) -> list[str]:
        live = {team: in_play[0].tolist() for team, in_play in self._teams.live.items()}
        return [name for name, team, m in self._members if live[team][m]]

    def _joint(self, actions: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """(1, n, 2) the actions of every team: a member in play without an action holds
        still, one out of play is ignored."""
        joint = {team: np.zeros((1, live.shape[1], 2)) for team, live in self._teams.live.items()}
        in_play = set(self.agents)
        for name, team, m in self._members:
            if name in actions and name in in_play:
                joint[team][0, m] = np.asarray(actions[name], dtype=np.float64).reshape(2)
        return joint

    def _observations(self, names: list[str]) -> dict[str, np.ndarray]:
        teams = {team: observe_team(self.world, team)[0] for team in self._teams.controlled}
        return {name: teams[team][m] for name, team, m in self._members if name in names}


def make_supersuit_vec_env(
    domain: str | DomainConfig = "dynamic", n_envs: int = 8, seed: int | None = 0
) -> Any:
    """The ecosystem route to SB3: this ParallelEnv through SuperSuit, one slot per agent.

    ``pettingzoo_env_to_vec_env_v1`` of the ParallelEnv (done agents kept in play as zero
    observations with zero reward until the episode ends: SuperSuit's *black death*),
    then ``concat_vec_envs_v1(..., n_envs, num_cpus=0, base_class="stable_baselines3")``.
    Slot ``b * A + a`` is agent ``a`` of copy ``b``, as in the team VecEnv; each step is
    a Python loop over the copies. Needs SuperSuit (the ``team`` extra).

    SuperSuit 3.11's ``black_death_v3`` ends an episode only when every agent is
    terminated *and* truncated in the same step (never, here); fixed upstream in
    Farama-Foundation/SuperSuit#265 (not yet released), so this route uses the same
    wrapper with the fix (terminated *or* truncated).
    """
    try:
        import supersuit as ss
    except ModuleNotFoundError as exc:
        from sb3_robosoccer.planners import MissingExtraError

        raise MissingExtraError('SuperSuit is not installed: pip install "sb3-robosoccer[team]"') from exc
    venv = ss.pettingzoo_env_to_vec_env_v1(_BlackDeath(RoboSoccerParallelEnv(domain)))
    venv = ss.concat_vec_envs_v1(venv, n_envs, num_cpus=0, base_class="stable_baselines3")
    concat = venv.venv

    def seed_copies(value: int | None = None) -> list[int | None]:
        # SuperSuit's ConcatVecEnv has no seed() (SB3's seed=... would fail): a seeded
        # reset gives copy b the seed value + b.
        concat.reset(seed=value)
        return [None if value is None else value + b for b in range(n_envs)]

    concat.seed = seed_copies
    if seed is not None:
        venv.seed(seed)
    return venv


class _BlackDeath(BaseParallelWrapper):
    """SuperSuit's ``black_death_v3`` with Farama-Foundation/SuperSuit#265 applied."""

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        obs, infos = self.env.reset(seed=seed, options=options)
        self.agents = self.env.agents[:]
        return obs, infos

    def step(self, actions: dict[str, np.ndarray]) -> Any:
        live = {name: actions[name] for name in self.env.agents}
        obs, rewards, terms, truncs, infos = self.env.step(live)
        dead = [name for name in self.agents if name not in obs]
        obs = {**{n: np.zeros_like(self.observation_space(n).low) for n in dead}, **obs}
        rewards = {**dict.fromkeys(dead, 0.0), **rewards}
        infos = {**{n: {} for n in dead}, **infos}
        over = all(terms[n] or truncs[n] for n in terms)
        dones = dict.fromkeys(self.agents, over)
        if over:
            self.agents = []
        return obs, rewards, dones, dict(dones), infos
