"""The team VecEnv: every agent of every world is one slot, one shared policy for all.

``make_team_vec_env(domain, n_envs, seed)`` holds ``n_envs`` worlds in one batched
:class:`~sb3_robosoccer.World`; with A agents per world it is an SB3 ``VecEnv`` of
``n_envs * A`` slots, slot ``b * A + a`` being agent ``a`` of world ``b``. A model trained
on it acts for every agent (parameter sharing), and each agent trains beside teammates
that run the same policy, all stepped as one array operation per step.

**Slots of done agents.** An agent that reached its last target leaves play, but its
world goes on until every agent is done or the horizon is reached, and only then is the
world reset (all its slots start a new episode together). Meanwhile the done agent's
slot is *inert*: every step it returns its last observation, reward 0 and ``done=True``
with ``infos[i]["inert"] = True`` (and ``terminal_observation``, the same observation).
Its action changes nothing. So a learner sees an inert step as a one-step episode with
zero reward: BatchMeanREINFORCE's K candidate rewards are all 0 there (advantage 0, no
gradient), PPO's value target is 0. Inert steps carry no ``targets_reached`` or
``collisions`` key and no ``episode`` entry, so episode statistics count the real
episodes only: the env writes ``infos[i]["episode"] = {"r", "l", "t"}`` itself when an
agent's episode ends (do not wrap it in ``VecMonitor``, which would count inert steps).
A truncation at the horizon is reported with ``TimeLimit.truncated``, as in SB3.

**Opponents as the team** (``team="opponents"``, with ``obstacle_control: external``):
the slots are the opponents of every world (``b * O + o``), with the opponents'
observations and pursuit rewards (:func:`sb3_robosoccer.sim.world.pursuit_rewards`); an
opponent is done when its agent is. The other team follows ``agent_policy`` (default:
the straight-line baseline) or, when the agents are the team, ``opponent_policy``
(default: :func:`~sb3_robosoccer.sim.baselines.pursuit_actions`): a
:class:`~sb3_robosoccer.sim.policy.TeamPolicy` (an object with ``act(state)``: the
baseline, a planner, or a trained model through
:class:`~sb3_robosoccer.agents.adapters.ModelPolicy`), or any callable ``state -> actions``.

**Candidate scoring** (what BatchMeanREINFORCE needs): :meth:`score_actions` gives
every slot's reward for each of its K candidate actions from the current state, nothing
committed. With ``chosen`` (the index of the candidate each slot will play, which
BatchMeanREINFORCE draws before scoring) a slot's candidates are scored with its
teammates' actions fixed as they will be played (their chosen candidates), the other
team's as its policy plays them; so the chosen candidate's score is the reward the step
then returns. Without ``chosen``, candidate ``k`` of every teammate is played together
(K joint actions per world, one batched transition instead of one per team member).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_robosoccer.envs.core import (
    Teams,
    WorldVecEnv,
    candidate_actions,
    check_count,
    check_team,
    member_infos,
    observation_space,
    observe_team,
    team_size,
)
from sb3_robosoccer.sim.domains import DomainConfig, domain_config

__all__ = ["RoboSoccerTeamVecEnv", "make_team_vec_env"]


class RoboSoccerTeamVecEnv(WorldVecEnv):
    """Every agent (or every opponent) of ``n_envs`` worlds as one slot (module docstring).

    :param domain: a domain name, YAML path, registered env id or :class:`DomainConfig`
    :param n_envs: the number of worlds (the VecEnv has ``n_envs * A`` slots, or
        ``n_envs * O`` with ``team="opponents"``)
    :param team: ``"agents"`` or ``"opponents"`` (needs ``obstacle_control: external``)
    :param agent_policy: with ``team="opponents"``, the agents' actions (default: the baseline)
    :param opponent_policy: with ``team="agents"`` and external opponents, theirs
        (default: :func:`~sb3_robosoccer.sim.baselines.pursuit_actions`)
    :param render_mode: ``None`` or ``"rgb_array"`` (``get_images``: each slot's world)
    """

    _MEMBERS = "slots"
    #: :meth:`score_actions` takes ``chosen`` (BatchMeanREINFORCE passes it).
    scores_with_chosen = True

    def __init__(
        self,
        domain: str | DomainConfig = "dynamic",
        n_envs: int = 8,
        team: Literal["agents", "opponents"] = "agents",
        agent_policy: Any = None,
        opponent_policy: Any = None,
        render_mode: str | None = None,
    ) -> None:
        n_worlds = check_count("n_envs", n_envs)
        self.team = check_team(team)
        config = domain_config(domain)
        #: The members in play and the other team's policy (:class:`~sb3_robosoccer.envs.core.Teams`).
        self.teams = Teams(config, (team,), agent_policy, opponent_policy)
        self.n_members = team_size(config, team)
        super().__init__(config, n_worlds, self.n_members, observation_space(config, team), render_mode)
        self._last_obs: np.ndarray | None = None
        self._ep_return = np.zeros((self.n_worlds, self.n_members))
        self._ep_length = np.zeros((self.n_worlds, self.n_members), dtype=np.int64)
        self._t0 = time.perf_counter()

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Seed the worlds: world ``b`` gets ``seed + b`` (its slots share it)."""
        if seed is None:
            seed = int(np.random.randint(0, 2**31 - 1, dtype=np.int64))
        self._seeds = [seed + i // self.n_members for i in range(self.num_envs)]
        return self._seeds

    def _observe(self) -> np.ndarray:
        return observe_team(self.world, self.team).reshape(self.num_envs, -1)

    # -- VecEnv API ---------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        self._load_problems()
        self.teams.restart(self.world.state)
        self._ep_return[:] = 0
        self._ep_length[:] = 0
        self._last_obs = self._observe()
        return self._last_obs

    def step_wait(self) -> VecEnvStepReturn:
        if self.world.state is None or self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(self._actions, dtype=np.float64).reshape(self.n_worlds, self.n_members, 2)
        step = self.teams.step(self.world, {self.team: actions})
        slots = step.members[self.team]
        ended = slots.terminated | slots.truncated
        self._ep_return += slots.rewards
        self._ep_length += slots.live
        # Inert slots show the observation they ended on, with the infos of the module docstring.
        obs = np.where(slots.live.reshape(-1, 1), self._observe(), self._last_obs)
        dones = (ended | ~slots.live).reshape(-1)
        infos = member_infos(slots, **{"TimeLimit.truncated": slots.truncated})
        for i in np.flatnonzero(~slots.live).tolist():
            infos[i] = {"inert": True, "TimeLimit.truncated": False}
        now = round(time.perf_counter() - self._t0, 6)
        for b, m in zip(*np.nonzero(ended), strict=True):
            r, length = float(self._ep_return[b, m]), int(self._ep_length[b, m])
            infos[b * self.n_members + m]["episode"] = {"r": r, "l": length, "t": now}
        self._ep_return[ended] = 0
        self._ep_length[ended] = 0
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i]
        if step.over.any():
            index = np.flatnonzero(step.over)
            self._load_problems(index)
            self.teams.restart(self.world.state, index)
            obs = np.where(np.repeat(step.over, self.n_members)[:, None], self._observe(), obs)
        self._last_obs = obs
        return obs, slots.rewards.reshape(-1).astype(np.float32), dones, infos

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "get_state":
            return [self.world.state.take([i // self.n_members]) for i in idx]
        if method_name == "set_state":
            (state,) = method_args or (method_kwargs["state"],)
            worlds = sorted({i // self.n_members for i in idx})
            self.world.put(np.array(worlds), state.repeat(len(worlds)) if state.n_worlds == 1 else state)
            self.teams.restart(self.world.state, worlds)
            self._last_obs = self._observe()
            return [None] * len(idx)
        raise AttributeError(
            f"RoboSoccerTeamVecEnv supports env_method 'get_state', 'set_state'; not {method_name!r} "
            "(score_actions is batched: call it on the VecEnv)"
        )

    def score_actions(
        self,
        actions: np.ndarray,
        chosen: np.ndarray | None = None,
        horizon: int = 1,
        gamma: float = 1.0,
        continuation: str = "hold",
        hold: int = 1,
    ) -> np.ndarray:
        """Rewards of K candidate actions per slot from the current states (module docstring;
        :meth:`~sb3_robosoccer.envs.core.Teams.score`).

        :param actions: (num_envs, K, 2) every slot's candidates
        :param chosen: (num_envs,) the candidate each slot will play: teammates' actions
            are fixed to those; ``None``: candidate ``k`` of every teammate together
        :param horizon: score over this many steps, ``gamma`` discounting: the candidate
            for ``hold`` steps, then ``continuation`` (``"hold"`` or ``"baseline"``), the
            other team on its policy throughout
        :return: (num_envs, K); 0 for inert slots; nothing is committed
        """
        actions = candidate_actions(self.world.state, actions, self.num_envs)
        B, n, K = self.n_worlds, self.n_members, actions.shape[1]
        chosen = None if chosen is None else np.asarray(chosen).reshape(B, n)
        scores = self.teams.score(
            self.world.state,
            self.team,
            actions.reshape(B, n, K, 2),
            chosen,
            horizon,
            gamma,
            continuation,
            hold,
        )
        return scores.reshape(self.num_envs, K)


def make_team_vec_env(
    domain: str | DomainConfig = "dynamic",
    n_envs: int = 8,
    seed: int | None = 0,
    team: Literal["agents", "opponents"] = "agents",
    agent_policy: Any = None,
    opponent_policy: Any = None,
    render_mode: str | None = None,
) -> RoboSoccerTeamVecEnv:
    """The team VecEnv of ``n_envs`` worlds, seeded (world ``b`` gets ``seed + b``).

    It reports episode statistics itself (``infos[i]["episode"]``); do not wrap it in
    ``VecMonitor`` (see the module docstring, "Slots of done agents").
    """
    venv = RoboSoccerTeamVecEnv(
        domain,
        n_envs,
        team=team,
        agent_policy=agent_policy,
        opponent_policy=opponent_policy,
        render_mode=render_mode,
    )
    if seed is not None:
        venv.seed(seed)
    return venv
