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
    TEAMS,
    WorldVecEnv,
    as_state_policy,
    candidate_actions,
    check_count,
    member_done,
    observation_space,
    observe_team,
    team_rewards,
)
from sb3_robosoccer.sim.baselines import baseline_actions, pursuit_actions
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.world import StepEvents, WorldState, transition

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
        if team not in TEAMS:
            raise ValueError(f"team must be 'agents' or 'opponents', got {team!r}")
        config = domain_config(domain)
        self.external = config.obstacle_control == "external"
        if team == "opponents" and not self.external:
            raise ValueError(
                f"team='opponents' needs a domain with obstacle_control: external ({config.name!r} has none)"
            )
        if team == "opponents" and config.n_obstacles == 0:
            raise ValueError(f"team='opponents': domain {config.name!r} has no opponents")
        self.team = team
        self.n_members = config.n_agents if team == "agents" else config.n_obstacles
        self.agent_policy = as_state_policy(agent_policy, baseline_actions)
        self.opponent_policy = as_state_policy(opponent_policy, pursuit_actions)
        super().__init__(config, n_worlds, self.n_members, observation_space(config, team), render_mode)
        self._live = np.zeros((self.n_worlds, self.n_members), dtype=bool)
        self._last_obs: np.ndarray | None = None
        self._ep_return = np.zeros((self.n_worlds, self.n_members))
        self._ep_length = np.zeros((self.n_worlds, self.n_members), dtype=np.int64)
        self._t0 = time.perf_counter()

    # -- seeding and problems: per world -----------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        """Seed the worlds: world ``b`` gets ``seed + b`` (its slots share it)."""
        if seed is None:
            seed = int(np.random.randint(0, 2**31 - 1, dtype=np.int64))
        self._seeds = [seed + i // self.n_members for i in range(self.num_envs)]
        return self._seeds

    # -- the two teams' actions and observations ---------------------------------------------
    def _joint(self, state: WorldState, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(agent actions (B, A, 2), opponent actions (B, O, 2) or None) for the team's ``actions``."""
        if self.team == "agents":
            return actions, (self.opponent_policy.act(state) if self.external else None)
        return self.agent_policy.act(state), actions

    def _observe(self) -> np.ndarray:
        return observe_team(self.world, self.team).reshape(self.num_envs, -1)

    # -- VecEnv API ---------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        self._load_problems()
        self._live[:] = ~member_done(self.world.state, self.team)
        self._ep_return[:] = 0
        self._ep_length[:] = 0
        self._last_obs = self._observe()
        return self._last_obs

    def step_wait(self) -> VecEnvStepReturn:
        state = self.world.state
        if state is None or self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        B, n = self.n_worlds, self.n_members
        actions = np.asarray(self._actions, dtype=np.float64).reshape(B, n, 2)
        agent_actions, opponent_actions = self._joint(state, actions)
        observed = slice(None) if self.team == "agents" else slice(0, 0)
        events = self.world.step(agent_actions, observed=observed, obstacle_actions=opponent_actions)
        after = self.world.state
        live = self._live
        rewards = np.where(live, team_rewards(self.config, state, after, events, self.team), 0.0)
        terminated = member_done(after, self.team) & live
        world_over = after.done.all(axis=1) | (after.t >= self.config.horizon)
        truncated = live & ~terminated & (after.t >= self.config.horizon)[:, None]
        ended = terminated | truncated
        self._ep_return += rewards
        self._ep_length += live
        obs = self._observe()
        flat_live = live.reshape(-1)
        # Inert slots show the observation they ended on.
        obs = np.where(flat_live[:, None], obs, self._last_obs)
        dones = (ended | ~live).reshape(-1)
        infos = self._infos(events, after, live, truncated)
        now = time.perf_counter() - self._t0
        for b, m in zip(*np.nonzero(ended), strict=True):
            infos[b * n + m]["episode"] = {
                "r": float(self._ep_return[b, m]),
                "l": int(self._ep_length[b, m]),
                "t": round(now, 6),
            }
        self._ep_return[ended] = 0
        self._ep_length[ended] = 0
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i]
        self._live = live & ~ended
        if world_over.any():
            index = np.flatnonzero(world_over)
            self._load_problems(index)
            fresh = ~member_done(self.world.state, self.team)
            self._live[index] = fresh[index]
            new_obs = self._observe()
            rows = np.repeat(world_over, n)
            obs = np.where(rows[:, None], new_obs, obs)
        self._last_obs = obs
        return obs, rewards.reshape(-1).astype(np.float32), dones, infos

    def _infos(
        self, events: StepEvents, state: WorldState, live: np.ndarray, truncated: np.ndarray
    ) -> list[dict[str, Any]]:
        """One info per slot: the step's ``targets_reached`` and ``collisions`` (agents) or
        ``contact`` (opponents), and ``TimeLimit.truncated``; inert slots get ``{"inert":
        True}`` (module docstring). The episode's seed and problem are in ``reset_infos``.

        Every slot gets a copy of the quiet info (nothing happened), then the few slots
        where something did are patched: the info list is otherwise the largest cost of a
        step after the world's kernel, at thousands of slots."""
        if self.team == "agents":
            quiet: dict[str, Any] = {"targets_reached": 0, "collisions": 0, "TimeLimit.truncated": False}
            events_of = {"targets_reached": events.reached, "collisions": events.collided}
        else:
            rows = np.arange(state.n_worlds)[:, None]
            chased = state.obstacle_chases
            reach = state.obstacle_radius + state.agent_radius[rows, chased]
            gap = np.linalg.norm(state.obstacle_pos - state.agent_pos[rows, chased], axis=-1)
            quiet = {"contact": 0, "TimeLimit.truncated": False}
            events_of = {"contact": events.in_play[rows, chased] & (gap < reach)}
        infos = list(map(dict.copy, [quiet] * self.num_envs))
        for key, happened in events_of.items():
            for i in np.flatnonzero(happened & live).tolist():
                infos[i][key] = 1
        for i in np.flatnonzero(truncated).tolist():
            infos[i]["TimeLimit.truncated"] = True
        for i in np.flatnonzero(~live).tolist():
            infos[i] = {"inert": True, "TimeLimit.truncated": False}
        return infos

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
            self._live[worlds] = ~member_done(self.world.state, self.team)[worlds]
            self._last_obs = self._observe()
            return [None] * len(idx)
        raise AttributeError(
            f"RoboSoccerTeamVecEnv supports env_method 'get_state', 'set_state'; not {method_name!r} "
            "(score_actions is batched: call it on the VecEnv)"
        )

    # -- candidate scoring ----------------------------------------------------------------------
    def score_actions(self, actions: np.ndarray, chosen: np.ndarray | None = None) -> np.ndarray:
        """Rewards of K candidate actions per slot from the current states (module docstring).

        :param actions: (num_envs, K, 2) every slot's candidates
        :param chosen: (num_envs,) the candidate each slot will play: teammates' actions
            are fixed to those; ``None``: candidate ``k`` of every teammate together
        :return: (num_envs, K); 0 for inert slots; nothing is committed
        """
        state = self.world.state
        actions = candidate_actions(state, actions, self.num_envs)
        assert state is not None
        B, n, K = self.n_worlds, self.n_members, actions.shape[1]
        cand = actions.reshape(B, n, K, 2).transpose(0, 2, 1, 3)  # (B, K, n, 2)
        repeated = state.repeat(K)
        if self.team == "opponents":
            other = self.agent_policy.act(state)
        else:
            other = self.opponent_policy.act(state) if self.external else None
        other_k = None if other is None else np.repeat(other, K, axis=0)  # (B*K, ., 2)
        if chosen is None:
            out = self._score_joint(repeated, cand.reshape(B * K, n, 2), other_k, slice(None))
            rewards = out.reshape(B, K, n)
        else:
            chosen = np.asarray(chosen).reshape(B, n)
            played = np.take_along_axis(actions.reshape(B, n, K, 2), chosen[..., None, None], axis=2)[:, :, 0]
            rewards = np.empty((B, K, n))
            for m in range(n):
                team_k = np.repeat(played[:, None], K, axis=1)  # (B, K, n, 2)
                team_k[:, :, m] = cand[:, :, m]
                out = self._score_joint(repeated, team_k.reshape(B * K, n, 2), other_k, slice(m, m + 1))
                rewards[:, :, m] = out.reshape(B, K, n)[:, :, m]
        rewards = np.where(self._live[:, None, :], rewards, 0.0)
        return rewards.transpose(0, 2, 1).reshape(self.num_envs, K)

    def _score_joint(
        self, state: WorldState, team: np.ndarray, other: np.ndarray | None, observed: slice
    ) -> np.ndarray:
        """(B*K, n) rewards of the team members for one transition of the repeated state."""
        if self.team == "agents":
            nxt, events, _ = transition(self.config, state, team, observed, other)
        else:
            nxt, events, _ = transition(self.config, state, other, slice(0, 0), team)
        return team_rewards(self.config, state, nxt, events, self.team)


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
