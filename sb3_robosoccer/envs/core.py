"""The env core: what every adapter of the batched world shares, written once.

The adapters of :mod:`sb3_robosoccer.envs` (the Gymnasium env, the SB3 VecEnv, Gymnasium's
vector env, the multi-domain VecEnv, the team VecEnv and the PettingZoo env) are thin
layers over one :class:`~sb3_robosoccer.sim.world.World`; this module holds the parts
they have in common:

- **Resolving a domain**: each adapter passes its ``domain`` (a name, a YAML path, a
  registered env id or a :class:`~sb3_robosoccer.sim.domains.DomainConfig`) to
  :func:`~sb3_robosoccer.sim.domains.domain_config` once, where it enters.
- **Arguments and spaces**: :func:`check_render_mode`, :func:`check_count`,
  :func:`action_space`, :func:`observation_space`, :data:`METADATA`.
- **Problems** (:class:`ProblemDraws`): every world's generator and last seed, and the
  (seed, problem) a reset loads (:func:`choose_problem`).
- **The controlled agent** (agent 0, teammates on the baseline, external opponents in
  pursuit): :func:`step_controlled` (the step with its ``terminated`` / ``truncated``),
  :func:`observe_controlled`, :func:`step_infos`, :func:`score_controlled` and the
  checks of candidate actions (:func:`candidate_actions`).
- **Teams** (every agent, and every external opponent, acting): :class:`Teams` holds
  which members are in play, steps the controlled teams on their actions and the other
  on its policy (a :class:`~sb3_robosoccer.sim.policy.TeamPolicy`, :func:`as_state_policy`),
  and scores candidate actions; with :func:`check_team`, :func:`member_names`,
  :func:`observe_team`, :func:`member_done`, :func:`team_results` and the infos of a
  step (:func:`member_infos`).
- **Rendering** one world with its paths (:class:`Trails`, :func:`render_with_trails`).
- **The SB3 VecEnvs' base** (:class:`WorldVecEnv`): one world of ``n_worlds`` worlds,
  ``slots_per_world`` slots each, seeding and options per slot, shared attributes.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices

from sb3_robosoccer.sim.baselines import baseline_actions, pursuit_actions
from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.observation import (
    observation_bounds,
    observe,
    observe_opponents,
    opponent_observation_bounds,
)
from sb3_robosoccer.sim.policy import TeamPolicy
from sb3_robosoccer.sim.world import (
    StepEvents,
    World,
    WorldState,
    check_branches,
    pursuit_rewards,
    score_branches,
    score_first_agent,
    transition,
)

__all__ = [
    "METADATA",
    "TEAMS",
    "MemberStep",
    "ProblemDraws",
    "TeamStep",
    "Teams",
    "Trails",
    "WorldVecEnv",
    "action_space",
    "as_state_policy",
    "candidate_actions",
    "check_count",
    "check_render_mode",
    "check_team",
    "choose_problem",
    "joint_action",
    "member_done",
    "member_infos",
    "member_names",
    "observation_space",
    "observe_controlled",
    "observe_team",
    "opponent_actions",
    "render_with_trails",
    "score_controlled",
    "score_copies",
    "step_controlled",
    "step_infos",
    "team_results",
    "team_size",
    "warn_no_render_mode",
]

# -- arguments and spaces ---------------------------------------------------------------------

#: The render modes and frame rate of every adapter (each adds its own keys).
METADATA: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}

#: The two teams an adapter can hand to its learner.
TEAMS = ("agents", "opponents")


def check_render_mode(render_mode: str | None) -> str | None:
    """``render_mode`` itself if it is ``None`` or one of :data:`METADATA`'s render modes.

    :raises ValueError: another value
    """
    if render_mode is not None and render_mode not in METADATA["render_modes"]:
        raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
    return render_mode


def check_count(name: str, value: int) -> int:
    """``value`` as an int when it is a whole number of at least 1 (of envs or worlds).

    :raises ValueError: not a whole number (``1.5``, ``True``, ``"8"``), or below 1
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
    return int(value)


def action_space() -> spaces.Box:
    """``Box(-1, 1, (2,), float32)``: every agent's and opponent's action."""
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


def observation_space(config: DomainConfig, team: str = "agents") -> spaces.Box:
    """The tight float32 Box of one agent's observation (``team="opponents"``: one opponent's)."""
    bounds = observation_bounds if team == "agents" else opponent_observation_bounds
    low, high = bounds(config)
    return spaces.Box(low, high, dtype=np.float32)


# -- problems ---------------------------------------------------------------------------------

#: Problems drawn by a plain ``reset()`` take seeds and indices below this bound.
_DRAW_BOUND = 2**31


def choose_problem(
    np_random: np.random.Generator, options: dict[str, Any] | None, last_seed: int
) -> tuple[int, int]:
    """The (seed, problem) a reset loads (see :class:`~sb3_robosoccer.envs.RoboSoccerEnv`,
    Starting State).

    :param np_random: the env's generator, drawn from when no problem is given
    :param options: reset options; ``{"problem": i}`` picks problem ``i`` of ``last_seed``
    :param last_seed: the seed of the last seeded reset (0 if none)
    """
    options = options or {}
    unknown = set(options) - {"problem"}
    if unknown:
        raise ValueError(f"unknown reset options {sorted(unknown)}: only 'problem' is accepted")
    if "problem" in options:
        return last_seed, int(options["problem"])
    seed, problem = np_random.integers(0, _DRAW_BOUND, size=2)
    return int(seed), int(problem)


class ProblemDraws:
    """The problems of ``n_worlds`` worlds, each drawn as a single env's reset draws it.

    World ``i`` has its own generator, made on its first draw or on a seeded one (from
    that seed, as ``gym.Env.reset(seed=...)`` does), and remembers its last seed, which
    ``options={"problem": p}`` reads.

    :param n_worlds: the number of worlds
    """

    def __init__(self, n_worlds: int) -> None:
        self.rngs: list[np.random.Generator | None] = [None] * n_worlds
        self.seeds = [0] * n_worlds

    def draw(
        self,
        i: int,
        seed: int | None = None,
        options: dict[str, Any] | None = None,
        rng: np.random.Generator | None = None,
    ) -> tuple[int, int]:
        """The (seed, problem) of world ``i``'s next episode.

        :param seed: a seed to restart the world's generator from (``None``: go on)
        :param options: reset options (``{"problem": p}``)
        :param rng: the generator to draw from instead of the world's own (the Gymnasium
            env's ``np_random``, already seeded by ``super().reset``)
        """
        if rng is not None:
            self.rngs[i] = rng
        elif seed is not None or self.rngs[i] is None:
            self.rngs[i], _ = seeding.np_random(seed)
        if seed is not None:
            self.seeds[i] = int(seed)
        generator = self.rngs[i]
        assert generator is not None
        return choose_problem(generator, options, self.seeds[i])

    def draw_many(
        self,
        worlds: Iterable[int],
        seeds: Sequence[int | None] | None = None,
        options: Sequence[dict[str, Any] | None] | None = None,
    ) -> tuple[list[int], list[int]]:
        """The (seeds, problems) of the given worlds, the ``j``-th world with ``seeds[j]`` and
        ``options[j]`` (``None``: an automatic reset, neither)."""
        drawn = [
            self.draw(int(b), None if seeds is None else seeds[j], None if options is None else options[j])
            for j, b in enumerate(worlds)
        ]
        return [d[0] for d in drawn], [d[1] for d in drawn]


# -- the controlled agent -------------------------------------------------------------------------


def joint_action(state: WorldState, actions: np.ndarray) -> np.ndarray:
    """(B, A, 2): agent 0 of every world takes ``actions`` (B, 2), teammates the baseline."""
    if state.agent_pos.shape[1] == 1:
        return actions.reshape(-1, 1, 2)
    joint = baseline_actions(state)
    joint[:, 0] = actions
    return joint


def opponent_actions(config: DomainConfig, state: WorldState) -> np.ndarray | None:
    """External opponents' actions in the single-agent envs: straight at their agents
    (:func:`~sb3_robosoccer.sim.baselines.pursuit_actions`); ``None`` for built-in motions."""
    return pursuit_actions(state) if config.obstacle_control == "external" else None


def step_controlled(world: World, actions: np.ndarray) -> tuple[StepEvents, np.ndarray, np.ndarray]:
    """Step every world with agent 0 on ``actions`` (B, 2), teammates on the baseline and
    external opponents in pursuit.

    :return: the step's events, and per world ``terminated`` (agent 0 reached all its
        targets) and ``truncated`` (the horizon, and not terminated)
    :raises RuntimeError: no reset yet
    """
    state = world.state
    if state is None:
        raise RuntimeError("call reset() before step()")
    actions = np.asarray(actions, dtype=np.float64).reshape(state.n_worlds, 2)
    events = world.step(
        joint_action(state, actions),
        observed=slice(0, 1),
        obstacle_actions=opponent_actions(world.config, state),
    )
    state = world.state
    terminated = state.done[:, 0]
    truncated = (state.t >= world.config.horizon) & ~terminated
    return events, terminated, truncated


def observe_controlled(world: World) -> np.ndarray:
    """(B, D) agent 0's observation in every world."""
    return observe(world.config, world.state, world.entities(), agents=slice(0, 1))[:, 0]


def step_infos(events: StepEvents, state: WorldState) -> list[dict[str, Any]]:
    """The ``info`` of every world after a step: agent 0's and the team's events.

    Built from whole columns (``tolist`` once per key), not per world: for a VecEnv of
    thousands of worlds this is the difference between one and a dozen milliseconds.
    """
    columns = (
        events.reached[:, 0].astype(np.int64).tolist(),
        events.collided[:, 0].astype(np.int64).tolist(),
        events.reached.sum(axis=1).tolist(),
        events.collided.sum(axis=1).tolist(),
        events.clearance[:, 0].tolist(),
        state.seed.tolist(),
        state.problem.tolist(),
    )
    # A dict display per world: about twice as fast as dict(zip(keys, values)).
    return [
        {
            "targets_reached": reached,
            "collisions": collided,
            "team_targets_reached": team_reached,
            "team_collisions": team_collided,
            "clearance": clearance,
            "seed": seed,
            "problem": problem,
        }
        for reached, collided, team_reached, team_collided, clearance, seed, problem in zip(
            *columns, strict=True
        )
    ]


def candidate_actions(
    state: WorldState | None, actions: np.ndarray, num_envs: int | None = None
) -> np.ndarray:
    """``score_actions``' input checked: finite float64 candidates of shape (K, 2), or
    (num_envs, K, 2) when ``num_envs`` is given.

    :raises RuntimeError: no reset yet
    :raises ValueError: the shape is wrong, or a value is NaN or infinite
    """
    if state is None:
        raise RuntimeError("call reset() before score_actions()")
    actions = np.asarray(actions, dtype=np.float64)
    if num_envs is None:
        if actions.ndim != 2 or actions.shape[1] != 2:
            raise ValueError(f"actions must have shape (K, 2), got {actions.shape}")
    elif actions.ndim != 3 or actions.shape[0] != num_envs or actions.shape[2] != 2:
        raise ValueError(f"actions must have shape ({num_envs}, K, 2), got {actions.shape}")
    if not np.isfinite(actions).all():
        raise ValueError("actions must be finite: got NaN or infinite values")
    return actions


def score_controlled(
    world: World,
    actions: np.ndarray,
    horizon: int = 1,
    gamma: float = 1.0,
    continuation: str | Callable[[np.ndarray], np.ndarray] = "hold",
    hold: int = 1,
) -> np.ndarray:
    """(B, K) scores of agent 0 for K candidate actions (B, K, 2), teammates on the baseline.

    With ``horizon`` 1 the score is the step's reward. With h > 1 it is the discounted sum
    ``sum_i gamma^i r_i`` of agent 0's rewards over h steps of a copy of every world per
    candidate: the candidate action for the first ``hold`` steps, then ``continuation``
    (``"hold"``: the same action again, ``"baseline"``: straight at its current target,
    as the MPC reference's held headings, :class:`~sb3_robosoccer.planners.MPCPolicy`; or
    a policy, a callable from agent 0's observations (B K, D) in the copies to its
    actions (B K, 2)); a copy stops counting once its episode ends. Nothing is committed.

    The held and baseline continuations share one roll of the world among the copies
    (:func:`~sb3_robosoccer.sim.world.score_branches`, unless the opponents are external);
    a policy continuation steps the copies (:func:`score_copies`). Both give the same
    numbers as stepping the copies.
    """
    policy = continuation if callable(continuation) else None
    check_branches(horizon, continuation, hold, policies=True)
    if horizon == 1:  # one move of the world, K evaluations of agent 0: score_first_agent
        return score_first_agent(
            world.config,
            world.state,
            actions,
            baseline_actions(world.state),
            opponent_actions(world.config, world.state),
        )
    if policy is None and world.config.obstacle_control != "external":  # one shared roll
        roll = world.branch_roll(horizon)  # the last decision's roll, where it still holds
        return score_branches(world.config, world.state, actions, horizon, gamma, continuation, hold, roll)
    return score_copies(world, actions, horizon, gamma, continuation, hold)


def score_copies(
    world: World,
    actions: np.ndarray,
    horizon: int,
    gamma: float = 1.0,
    continuation: str | Callable[[np.ndarray], np.ndarray] = "hold",
    hold: int = 1,
) -> np.ndarray:
    """:func:`score_controlled` by brute force: h steps
    (:func:`~sb3_robosoccer.sim.world.transition`) of a copy of every world per candidate
    (B K worlds). The route for a policy
    continuation and for external opponents, and the reference that
    :func:`~sb3_robosoccer.sim.world.score_branches` matches bit for bit."""
    policy = continuation if callable(continuation) else None
    B, K = actions.shape[:2]
    state = world.state.repeat(K)
    held = np.asarray(actions, dtype=np.float64).reshape(B * K, 2)
    total, live, discount = np.zeros(B * K), np.ones(B * K, dtype=bool), 1.0
    entities = None
    for i in range(horizon):
        joint = baseline_actions(state)
        if i < hold or continuation == "hold":
            joint[:, 0] = held
        elif policy is not None:
            observed = observe(world.config, state, entities, agents=slice(0, 1))[:, 0]
            joint[:, 0] = np.asarray(policy(observed), dtype=np.float64).reshape(B * K, 2)
        state, events, entities = transition(
            world.config,
            state,
            joint,
            observed=slice(0, 1),
            obstacle_actions=opponent_actions(world.config, state),
        )
        total += np.where(live, discount * events.reward[:, 0], 0.0)
        live &= ~(events.terminated | events.truncated)
        discount *= gamma
    return total.reshape(B, K)


# -- teams ------------------------------------------------------------------------------------------


def check_team(team: str) -> str:
    """``team`` itself if it is one of :data:`TEAMS`.

    :raises ValueError: another value
    """
    if team not in TEAMS:
        raise ValueError(f"team must be 'agents' or 'opponents', got {team!r}")
    return team


def team_size(config: DomainConfig, team: str = "agents") -> int:
    """The number of members of the team: agents, or opponents."""
    return config.n_agents if team == "agents" else config.n_obstacles


def member_names(config: DomainConfig) -> dict[str, list[str]]:
    """The names of every team that can act, in world index order: ``agent_0 ..``, and
    ``opponent_0 ..`` when the domain's opponents are external (and there are any)."""
    names = {"agents": [f"agent_{a}" for a in range(config.n_agents)]}
    if config.obstacle_control == "external" and config.n_obstacles > 0:
        names["opponents"] = [f"opponent_{o}" for o in range(config.n_obstacles)]
    return names


def observe_team(world: World, team: str = "agents") -> np.ndarray:
    """(B, n, D) every agent's observation, or every opponent's with ``team="opponents"``."""
    if team == "agents":
        return observe(world.config, world.state, world.entities())
    return observe_opponents(world.config, world.state)


def member_done(state: WorldState, team: str = "agents") -> np.ndarray:
    """(B, n) the team's members that are done: an agent that reached all its targets, an
    opponent whose agent did."""
    if team == "agents":
        return state.done
    rows = np.arange(state.n_worlds)[:, None]
    return state.done[rows, state.obstacle_chases]


def team_results(
    config: DomainConfig, before: WorldState, after: WorldState, events: StepEvents, team: str = "agents"
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The team's part of the step from ``before`` to ``after``, (B, n) arrays each: its
    rewards (the agents' own, 0 out of play; the opponents' pursuit rewards,
    :func:`~sb3_robosoccer.sim.world.pursuit_rewards`), the events its infos count
    (``targets_reached``, ``collisions``; ``contact``) and the measures they report as
    they are (the agents' ``clearance``; none)."""
    if team == "agents":
        counted = {"targets_reached": events.reached, "collisions": events.collided}
        return np.where(events.in_play, events.reward, 0.0), counted, {"clearance": events.clearance}
    rewards, contact = pursuit_rewards(config, before, after, events.in_play)
    return rewards, {"contact": contact}, {}


class _StateFunction:
    """A callable ``state -> actions`` as the ``act`` of a team policy."""

    def __init__(self, function: Callable[[WorldState], np.ndarray]) -> None:
        self.act = function


def as_state_policy(policy: Any, default: Callable[[WorldState], np.ndarray]) -> TeamPolicy:
    """``policy`` as what acts on the state (``act(state)`` of
    :class:`~sb3_robosoccer.sim.policy.TeamPolicy`): an object with ``act(state)`` as it
    is, a callable ``state -> actions`` as its ``act``, ``None`` as ``default``.

    :raises TypeError: anything else
    """
    if policy is None:
        return _StateFunction(default)
    if callable(getattr(policy, "act", None)):
        return policy
    if callable(policy):
        return _StateFunction(policy)
    raise TypeError(f"a team policy must be callable(state) or have act(state), got {type(policy).__name__}")


class MemberStep(NamedTuple):
    """One team's part of a :meth:`Teams.step`, (B, n) arrays.

    :param live: the members in play during the step
    :param rewards: their rewards (0 for the members out of play)
    :param terminated: in play and now done (:func:`member_done`)
    :param truncated: in play, not done, and their world reached the horizon
    :param events: what an info counts (:func:`team_results`), of the members in play
    :param measures: what an info reports as it is (the agents' ``clearance``)
    """

    live: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    events: dict[str, np.ndarray]
    measures: dict[str, np.ndarray]


class TeamStep(NamedTuple):
    """A :meth:`Teams.step`: the world's events and every controlled team's part."""

    events: StepEvents
    members: dict[str, MemberStep]

    @property
    def over(self) -> np.ndarray:
        """(B,) the worlds whose episode ended (every agent done, or the horizon)."""
        return self.events.terminated | self.events.truncated


class Teams:
    """The members of a domain's teams over a batch of worlds, each in play or not, all
    stepped as one array operation: the multi-agent part of the team VecEnv and the
    PettingZoo env.

    The ``controlled`` teams act on the actions each step is given; the other team plays
    its policy (the agents ``agent_policy``, default the straight-line baseline; external
    opponents ``opponent_policy``, default
    :func:`~sb3_robosoccer.sim.baselines.pursuit_actions`; built-in opponents their
    motions). A member is in play from its world's (re)start (:meth:`restart`) until it is
    done (:func:`member_done`) or its world reaches the horizon; ``live[team]`` (B, n)
    tells which members are.

    :param config: the resolved domain
    :param controlled: the teams whose actions the caller gives
    :param agent_policy: a :class:`~sb3_robosoccer.sim.policy.TeamPolicy` or a callable
        ``state -> actions`` (:func:`as_state_policy`)
    :param opponent_policy: the same, for external opponents
    :raises ValueError: ``"opponents"`` controlled in a domain without external opponents
    :raises TypeError: a policy is neither
    """

    def __init__(
        self,
        config: DomainConfig,
        controlled: Sequence[str] = ("agents",),
        agent_policy: Any = None,
        opponent_policy: Any = None,
    ) -> None:
        self.external = config.obstacle_control == "external"
        if "opponents" in controlled and not self.external:
            raise ValueError(
                f"team='opponents' needs a domain with obstacle_control: external ({config.name!r} has none)"
            )
        if "opponents" in controlled and config.n_obstacles == 0:
            raise ValueError(f"team='opponents': domain {config.name!r} has no opponents")
        self.config = config
        self.controlled = tuple(controlled)
        self.policies = {
            "agents": as_state_policy(agent_policy, baseline_actions),
            "opponents": as_state_policy(opponent_policy, pursuit_actions),
        }
        self.live: dict[str, np.ndarray] = {}

    def restart(self, state: WorldState, worlds: np.ndarray | None = None) -> None:
        """Bring every member of ``worlds`` (``None``: of all) into play, unless done."""
        for team in self.controlled:
            fresh = ~member_done(state, team)
            if worlds is None:
                self.live[team] = fresh
            else:
                self.live[team][worlds] = fresh[worlds]

    def actions(self, state: WorldState, given: Mapping[str, np.ndarray | None]) -> dict[str, Any]:
        """Both teams' actions: ``given``'s for the teams it names, the others' policies'
        (``None`` for built-in opponents)."""
        return {
            team: given[team]
            if team in given
            else (self.policies[team].act(state) if team == "agents" or self.external else None)
            for team in TEAMS
        }

    def step(self, world: World, given: Mapping[str, np.ndarray]) -> TeamStep:
        """Step every world of ``world``, the controlled teams on ``given`` ((B, n, 2) each),
        and take the members that ended out of play."""
        before = world.state
        actions = self.actions(before, given)
        observed = slice(None) if "agents" in self.controlled else slice(0, 0)
        events = world.step(actions["agents"], observed=observed, obstacle_actions=actions["opponents"])
        after = world.state
        horizon = (after.t >= self.config.horizon)[:, None]
        members = {}
        for team in self.controlled:
            live = self.live[team]
            rewards, counted, measures = team_results(self.config, before, after, events, team)
            terminated = member_done(after, team) & live
            truncated = live & ~terminated & horizon
            counted = {key: happened & live for key, happened in counted.items()}
            rewards = np.where(live, rewards, 0.0)
            members[team] = MemberStep(live, rewards, terminated, truncated, counted, measures)
            self.live[team] = live & ~(terminated | truncated)
        return TeamStep(events, members)

    def score(
        self,
        state: WorldState,
        team: str,
        candidates: np.ndarray,
        chosen: np.ndarray | None = None,
        horizon: int = 1,
        gamma: float = 1.0,
        continuation: str = "hold",
        hold: int = 1,
    ) -> np.ndarray:
        """(B, n, K) the rewards of K candidate actions (B, n, K, 2) of every member of the
        team from ``state``, nothing committed; 0 for the members out of play.

        With ``chosen`` ((B, n), the candidate each member will play) a member's candidates
        are scored with its teammates' actions fixed as they will be played (their chosen
        candidates) and the other team's as its policy plays them, so the chosen
        candidate's score is the reward the step then returns. Without it, candidate ``k``
        of every member is played together (K joint actions per world, one transition).

        With ``horizon`` h > 1 a score is the discounted sum ``sum_i gamma^i r_i`` of the
        member's rewards over h steps of the copies, as
        :func:`score_controlled`'s: after the first step the team's members play their
        first step's actions again up to step ``hold``, then ``continuation`` (``"hold"``:
        the same again; ``"baseline"``: the team's default, straight at their targets or
        their agents), and the other team keeps playing its policy on the copies; a
        member stops counting once it is out of play.
        """
        check_branches(horizon, continuation, hold)
        B, n, K = candidates.shape[:3]
        repeated = state.repeat(K)
        others = {
            other: None if acts is None else np.repeat(acts, K, axis=0)  # (B*K, ., 2)
            for other, acts in self.actions(state, {team: None}).items()
        }
        joint = candidates.transpose(0, 2, 1, 3)  # (B, K, n, 2)
        branch = dict(horizon=horizon, gamma=gamma, continuation=continuation, hold=hold)
        if chosen is None:
            played = {**others, team: joint.reshape(B * K, n, 2)}
            rewards = self._rewards(repeated, team, played, slice(None), **branch).reshape(B, K, n)
        else:
            chosen_actions = np.take_along_axis(candidates, chosen[..., None, None], axis=2)[:, :, 0]
            rewards = np.empty((B, K, n))
            for m in range(n):
                team_k = np.repeat(chosen_actions[:, None], K, axis=1)  # (B, K, n, 2)
                team_k[:, :, m] = joint[:, :, m]
                played = {**others, team: team_k.reshape(B * K, n, 2)}
                out = self._rewards(repeated, team, played, slice(m, m + 1), **branch)
                rewards[:, :, m] = out.reshape(B, K, n)[:, :, m]
        return np.where(self.live[team][:, :, None], rewards.transpose(0, 2, 1), 0.0)

    def _rewards(
        self,
        state: WorldState,
        team: str,
        actions: dict[str, Any],
        observed: slice,
        horizon: int = 1,
        gamma: float = 1.0,
        continuation: str = "hold",
        hold: int = 1,
    ) -> np.ndarray:
        """The team's rewards for one transition of ``state`` on both teams' ``actions``;
        over ``horizon`` transitions, their discounted sums (:meth:`score`)."""
        observed = observed if team == "agents" else slice(0, 0)
        total, live, discount = None, None, 1.0
        for i in range(horizon):
            if i > 0:  # the team's first actions held, or its default; the other team's policy
                default = baseline_actions if team == "agents" else pursuit_actions
                again = actions[team] if i < hold or continuation == "hold" else default(state)
                actions = self.actions(state, {team: again})
            after, events, _ = transition(
                self.config, state, actions["agents"], observed, actions["opponents"]
            )
            rewards = team_results(self.config, state, after, events, team)[0]
            if horizon == 1:
                return rewards
            if total is None:
                total, live = np.zeros_like(rewards), np.ones(rewards.shape, dtype=bool)
            total += np.where(live, discount * rewards, 0.0)
            live &= ~member_done(after, team) & (after.t < self.config.horizon)[:, None]
            state, discount = after, discount * gamma
        return total


def member_infos(step: MemberStep, **fields: Any) -> list[dict[str, Any]]:
    """One info per member of a team's step (member ``m`` of world ``b`` at ``b * n + m``):
    the step's events (1 where one happened, else 0), then ``fields``, each a constant or
    a (B, n) array (a boolean one is ``False`` but where it is set).

    Every member gets a copy of the quiet info (nothing happened), then the few members
    where something did are patched: at thousands of members the info list is otherwise
    the largest cost of a step after the world's kernel.
    """
    columns = {key: value for key, value in fields.items() if isinstance(value, np.ndarray)}
    quiet = {**dict.fromkeys(step.events, 0), **{k: False if k in columns else v for k, v in fields.items()}}
    infos = list(map(dict.copy, [quiet] * step.live.size))
    for key, happened in step.events.items():
        for i in np.flatnonzero(happened).tolist():
            infos[i][key] = 1
    for key, column in columns.items():
        if column.dtype == bool:
            for i in np.flatnonzero(column).tolist():
                infos[i][key] = True
        else:
            for info, value in zip(infos, column.reshape(-1).tolist(), strict=True):
                info[key] = value
    return infos


# -- rendering ------------------------------------------------------------------------------------


class Trails:
    """The positions of world 0 since the last reset (agents and obstacles), for rendering."""

    def __init__(self) -> None:
        self.agents: list[np.ndarray] = []
        self.obstacles: list[np.ndarray] = []

    def restart(self, state: WorldState) -> None:
        self.agents = [state.agent_pos[0].copy()]
        self.obstacles = [state.obstacle_pos[0].copy()]

    def record(self, state: WorldState) -> None:
        self.agents.append(state.agent_pos[0].copy())
        self.obstacles.append(state.obstacle_pos[0].copy())


def warn_no_render_mode(render_mode: str | None) -> bool:
    """Whether ``render()`` has nothing to draw (no render mode), with Gymnasium's warning."""
    if render_mode is None:
        gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
        return True
    return False


def render_with_trails(env: Any) -> np.ndarray | None:
    """``render()`` of a one-world env (the Gymnasium env, the PettingZoo env): world 0 as
    an RGB array with the positions the env recorded since its reset (``env.trails``) as
    trails; ``None``, with Gymnasium's warning, without ``render_mode="rgb_array"``."""
    if warn_no_render_mode(env.render_mode):
        return None
    if env.world.state is None:
        raise RuntimeError("call reset() before render()")
    from sb3_robosoccer.viz.rendering import render_rgb

    return render_rgb(
        env.config,
        env.world.state,
        0,
        agent_trail=np.stack(env.trails.agents),
        obstacle_trail=np.stack(env.trails.obstacles),
    )


# -- the SB3 VecEnvs' base ----------------------------------------------------------------------------


class WorldVecEnv(VecEnv):
    """Base of the SB3 VecEnvs over one batched world of ``n_worlds`` worlds, each
    ``slots_per_world`` sub-environments (slot ``b * slots_per_world + m`` is member ``m``
    of world ``b``).

    It holds the world, loads the worlds' problems (:meth:`_load_problems`: world ``b``
    reads the seed and options set with ``seed()`` / ``set_options()`` for its first
    slot), and gives the members' shared attributes (:data:`SHARED_ATTRS`, the VecEnv's
    own; none can be set one by one) and the images of their worlds.

    :param config: the resolved domain
    :param n_worlds: the number of worlds
    :param slots_per_world: sub-environments per world
    :param observation_space: one sub-environment's observation space
    :param render_mode: ``None`` or ``"rgb_array"`` (checked)
    """

    SHARED_ATTRS = ("config", "render_mode", "observation_space", "action_space", "metadata", "spec")
    _MEMBERS = "members"
    spec = None  # no Gymnasium registry entry: the vector is built directly

    def __init__(
        self,
        config: DomainConfig,
        n_worlds: int,
        slots_per_world: int,
        observation_space: spaces.Box,
        render_mode: str | None = None,
    ) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.config = config
        self.world = World(config)
        self.n_worlds = n_worlds
        self._slots_per_world = slots_per_world
        super().__init__(n_worlds * slots_per_world, observation_space, action_space())
        self.metadata = dict(METADATA)
        self._draws = ProblemDraws(n_worlds)
        self._actions: np.ndarray | None = None

    def _load_problems(self, worlds: np.ndarray | None = None) -> None:
        """Load the next problem of every world (``None``: an explicit reset of all, which
        reads the seeds and options set with ``seed()`` / ``set_options()`` for each
        world's first slot, then forgets them), or of ``worlds`` (an automatic reset after
        their episodes ended, which uses neither, as in ``DummyVecEnv``); each problem's
        seed and index go to its slots' ``reset_infos``."""
        if worlds is None:
            index = range(self.n_worlds)
            slots = [b * self._slots_per_world for b in index]
            seeds, options = [self._seeds[s] for s in slots], [self._options[s] for s in slots]
            problem_seeds, problems = self._draws.draw_many(index, seeds, options)
            self._reset_seeds()
            self._reset_options()
            self.world.reset(problem_seeds, problems)
        else:
            index = worlds
            problem_seeds, problems = self._draws.draw_many(index)
            self.world.reset_worlds(index, np.array(problem_seeds), np.array(problems))
        n = self._slots_per_world
        for b, seed, problem in zip(index, problem_seeds, problems, strict=True):
            for i in range(b * n, (b + 1) * n):
                self.reset_infos[i] = {"seed": seed, "problem": problem}

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def close(self) -> None:
        self.world.state = None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        from sb3_robosoccer.viz.rendering import render_rgb

        images = [render_rgb(self.config, self.world.state, b) for b in range(self.n_worlds)]
        return [images[i // self._slots_per_world] for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name not in self.SHARED_ATTRS:
            raise AttributeError(
                f"{type(self).__name__} {self._MEMBERS} share only {', '.join(self.SHARED_ATTRS)}; "
                f"no attribute {attr_name!r}"
            )
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"{type(self).__name__} {self._MEMBERS} have no settable attribute {attr_name!r}"
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
