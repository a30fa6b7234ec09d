"""The single-agent Gymnasium environment: a batch of one world."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_robosoccer.sim.baselines import baseline_actions, pursuit_actions
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, load_domain
from sb3_robosoccer.sim.observation import observation_bounds, observe
from sb3_robosoccer.sim.world import StepEvents, World, WorldState, score_first_agent, transition

__all__ = [
    "ENV_IDS",
    "RoboSoccerEnv",
    "choose_problem",
    "joint_action",
    "opponent_actions",
    "register_envs",
    "resolve_domain",
    "score_controlled",
    "step_infos",
]

#: Registered ids and the domain each one loads.
ENV_IDS: dict[str, str] = {
    "RoboSoccer-v0": "simple",
    "RoboSoccerNav-v0": "simple",  # the same env under the name the project's overview uses
    "RoboSoccerDynamic-v0": "dynamic",
    "RoboSoccerLarge-v0": "large",
    "RoboSoccerAgile-v0": "agile",
    "RoboSoccerCrowd-v0": "crowd",
    "RoboSoccerAgilePartial-v0": "agile_partial",
}


def resolve_domain(domain: str | DomainConfig) -> DomainConfig:
    """A domain given by name, YAML path, config, or registered env id (``RoboSoccerLarge-v0``,
    also as ``sb3_robosoccer:RoboSoccerLarge-v0``).

    :raises DomainError: none of those; the message lists the ids too
    """
    if isinstance(domain, str):
        env_id = domain.removeprefix("sb3_robosoccer:")
        if env_id in ENV_IDS:
            return load_domain(ENV_IDS[env_id])
    try:
        return load_domain(domain)
    except DomainError as exc:
        if not str(exc).startswith("unknown domain"):
            raise
        raise DomainError(f"{exc}, or a registered env id ({', '.join(ENV_IDS)})") from None


#: Problems drawn by a plain ``reset()`` take seeds and indices below this bound.
_DRAW_BOUND = 2**31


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


def score_controlled(
    world: World,
    actions: np.ndarray,
    horizon: int = 1,
    gamma: float = 1.0,
    continuation: str = "hold",
    hold: int = 1,
) -> np.ndarray:
    """(B, K) scores of agent 0 for K candidate actions (B, K, 2), teammates on the baseline.

    With ``horizon`` 1 the score is the step's reward. With h > 1 it is the discounted sum
    ``sum_i gamma^i r_i`` of agent 0's rewards over h steps of a copy of every world per
    candidate: the candidate action for the first ``hold`` steps, then ``continuation``
    (``"hold"``: the same action again, ``"baseline"``: straight at its current target),
    as the MPC reference's held headings (:class:`~sb3_robosoccer.planners.MPCPolicy`);
    a copy stops counting once its episode ends. Nothing is committed.
    """
    if horizon < 1 or continuation not in ("hold", "baseline") or not 1 <= hold <= horizon:
        raise ValueError(
            "horizon must be >= 1, continuation hold or baseline and hold in [1, horizon], "
            f"got {horizon}, {continuation!r}, {hold}"
        )
    B, K = actions.shape[:2]
    if horizon == 1:  # one move of the world, K evaluations of agent 0: score_first_agent
        return score_first_agent(
            world.config,
            world.state,
            actions,
            baseline_actions(world.state),
            opponent_actions(world.config, world.state),
        )
    state = world.state.repeat(K)
    held = np.asarray(actions, dtype=np.float64).reshape(B * K, 2)
    total, live, discount = np.zeros(B * K), np.ones(B * K, dtype=bool), 1.0
    for i in range(horizon):
        joint = baseline_actions(state)
        if i < hold or continuation == "hold":
            joint[:, 0] = held
        state, events, _ = transition(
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


def render_with_trails(env: Any) -> np.ndarray | None:
    """``render()`` of a one-world env (the Gymnasium env, the PettingZoo env): world 0 as
    an RGB array with the positions the env recorded since its reset as trails
    (``env._agent_trail``, ``env._obstacle_trail``); ``None``, with Gymnasium's warning,
    without ``render_mode="rgb_array"``."""
    if env.render_mode is None:
        gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
        return None
    if env.world.state is None:
        raise RuntimeError("call reset() before render()")
    from sb3_robosoccer.viz.rendering import render_rgb

    return render_rgb(
        env.config,
        env.world.state,
        0,
        agent_trail=np.stack(env._agent_trail),
        obstacle_trail=np.stack(env._obstacle_trail),
    )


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


def choose_problem(
    np_random: np.random.Generator, options: dict[str, Any] | None, last_seed: int
) -> tuple[int, int]:
    """The (seed, problem) a reset loads (see :class:`RoboSoccerEnv`, Starting State).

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


class RoboSoccerEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    Robosoccer navigation on a RoboCup SSL field (9 m x 6 m). The controlled agent,
    a disc of its own radius and top speed, must visit its sequence of targets in
    order while it keeps clear of circular obstacles (opponents) that stand still or
    chase an agent. The world is the batched simulator of
    :mod:`sb3_robosoccer.sim.world` with a batch of one; ``../shared/SPEC.md`` of the
    project defines every rule.

    A target is reached when the agent's centre is within ``r_t + r_a`` of it; then the
    next one of its sequence becomes current. An agent reaches at most one target per
    step: when it is already within reach of its next target too, that one counts on a
    later step (the reward of that step uses the target current when the action was
    chosen).

    In a domain with several agents (``dynamic``, ``large``) the env controls agent 0
    and its teammates follow the straight-line baseline; the teammates in play, the
    opponents and the targets other than the current one are obstacle entities. External
    opponents (``obstacle_control: external``) go straight at their agents here
    (:func:`~sb3_robosoccer.sim.baselines.pursuit_actions`); the PettingZoo env and the team
    VecEnv let them be controlled.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the desired displacement as a fraction of the agent's
    step length. Any finite 2-vector is accepted and clipped radially (its direction is
    kept, its length capped at 1), so the agent moves ``v_a * a / max(1, |a|)`` metres.
    NaN or infinite actions raise ``ValueError`` and never reach the state.

    ## Observation Space

    ``Box(low, high, (4 + 4N,), float32)`` in the paper mode (44 numbers for N = 10):
    ``[x_a, y_a, x_t, y_t] + N x [x_o, y_o, r_o, d_o]``, scaled to O(1); or the
    egocentric relative mode. :mod:`sb3_robosoccer.sim.observation` documents the layout,
    the scaling and the padding; the bounds are tight.

    ## Rewards

    Paper eq. 1 per step: ``-alpha D(u, v) + sum_i g(D(u, o_i), r_i)`` over the N closest
    obstacle entities, with ``v`` the target that was current when the action was
    chosen; or the score-aligned reward (``reward.mode: score``). See
    :class:`sb3_robosoccer.sim.domains.RewardConfig`.

    ## Starting State

    Problem ``i`` of seed ``s`` of the domain (``SPEC.md``, "Spawning").
    ``reset(seed=s, options={"problem": i})`` loads exactly that problem, the same one
    every command of the project uses; ``options={"problem": i}`` without a seed uses
    the seed of the last seeded reset (0 if none). A reset without ``"problem"`` draws
    a problem ``(s', i')`` from the env's ``np_random`` (both below 2**31), so
    ``reset(seed=s)`` starts a reproducible stream of problems that in practice never
    coincides with the test problems 0-99 of the evaluation seeds.

    ## Episode End

    Terminated when the controlled agent has reached all its targets; truncated at the
    domain's horizon (200 steps). The registered ids carry that horizon as
    ``max_episode_steps``, so ``gym.make`` adds a ``TimeLimit`` that wrappers and rl-zoo3
    see; it ends the episode on the same step as the env's own truncation, with one
    ``truncated=True``. For a domain file with another horizon, pass
    ``max_episode_steps=`` that horizon to ``gym.make`` too. ``info`` carries the step's
    ``targets_reached`` and ``collisions`` of the controlled agent, the same for the whole team
    (``team_targets_reached``, ``team_collisions``), its ``clearance`` (metres, negative
    in collision) and the ``seed`` and ``problem`` of the episode.

    ## Arguments

    - ``domain``: ``"simple"`` (default), ``"dynamic"``, ``"large"``, the path to a domain
      YAML file, a :class:`~sb3_robosoccer.sim.domains.DomainConfig`, or a registered id.
    - ``render_mode``: ``None`` or ``"rgb_array"`` (the field, obstacles with keep-out
      rings, numbered targets, agents and their paths).

    ## Version History

    - v0: initial release; the registered horizon (``max_episode_steps``) added later
      changes no transition.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, domain: str | DomainConfig = "simple", render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.config = resolve_domain(domain)
        self.world = World(self.config)
        self.render_mode = render_mode
        low, high = observation_bounds(self.config)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._problem_seed = 0
        self._agent_trail: list[np.ndarray] = []
        self._obstacle_trail: list[np.ndarray] = []

    # -- Gymnasium API ----------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._problem_seed = int(seed)
        problem_seed, problem = choose_problem(self.np_random, options, self._problem_seed)
        self.world.reset(problem_seed, [problem])
        state = self.world.state
        assert state is not None
        self._agent_trail = [state.agent_pos[0].copy()]
        self._obstacle_trail = [state.obstacle_pos[0].copy()]
        return self._observation(), {"seed": problem_seed, "problem": problem}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        state = self.world.state
        if state is None:
            raise RuntimeError("call reset() before step()")
        actions = joint_action(state, np.asarray(action, dtype=np.float64).reshape(1, 2))
        events = self.world.step(
            actions, observed=slice(0, 1), obstacle_actions=opponent_actions(self.config, state)
        )
        state = self.world.state
        self._agent_trail.append(state.agent_pos[0].copy())
        self._obstacle_trail.append(state.obstacle_pos[0].copy())
        terminated = bool(state.done[0, 0])
        truncated = bool(state.t[0] >= self.config.horizon) and not terminated
        (info,) = step_infos(events, state)
        return self._observation(), float(events.reward[0, 0]), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        return render_with_trails(self)

    # -- state copy and restore, candidate actions (for BatchMeanREINFORCE) -----------
    def get_state(self) -> WorldState:
        """A copy of the world's state (B = 1), to restore with :meth:`set_state`."""
        if self.world.state is None:
            raise RuntimeError("call reset() before get_state()")
        return self.world.get_state()

    def set_state(self, state: WorldState) -> None:
        """Restore a state taken with :meth:`get_state`; the rendered paths restart there."""
        if state.n_worlds != 1 or state.agent_pos.shape[1] != self.config.n_agents:
            raise ValueError("the state does not fit this env (one world of this domain)")
        self.world.set_state(state)
        self._agent_trail = [state.agent_pos[0].copy()]
        self._obstacle_trail = [state.obstacle_pos[0].copy()]

    def score_actions(
        self,
        actions: np.ndarray,
        horizon: int = 1,
        gamma: float = 1.0,
        continuation: str = "hold",
        hold: int = 1,
    ) -> np.ndarray:
        """Rewards of K candidate actions of the controlled agent from the current state.

        Nothing is committed: the state stays as it is. Teammates take their baseline
        actions, as they would in :meth:`step`.

        :param actions: (K, 2) candidate actions
        :param horizon: score over this many steps (:func:`score_controlled`)
        :param gamma: their discount
        :param continuation: ``"hold"`` or ``"baseline"`` after the candidate's steps
        :param hold: steps the candidate is played before the continuation
        :return: (K,) rewards, each the reward :meth:`step` would return for that action
            (the discounted h-step sum with ``horizon`` h > 1)
        """
        if self.world.state is None:
            raise RuntimeError("call reset() before score_actions()")
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim != 2 or actions.shape[1] != 2:
            raise ValueError(f"actions must have shape (K, 2), got {actions.shape}")
        if not np.isfinite(actions).all():
            raise ValueError("actions must be finite: got NaN or infinite values")
        return score_controlled(self.world, actions[None], horizon, gamma, continuation, hold)[0]

    # -- helpers ------------------------------------------------------------------------
    def _observation(self) -> np.ndarray:
        state = self.world.state
        assert state is not None
        return observe(self.config, state, self.world.entities(), agents=slice(0, 1))[0, 0]


def register_envs() -> None:
    """Register the env ids with Gymnasium (called when the package is imported), with
    the domain's horizon as ``max_episode_steps``."""
    for env_id, domain in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="sb3_robosoccer.envs.robosoccer_env:RoboSoccerEnv",
                max_episode_steps=load_domain(domain).horizon,
                # gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point"): batched
                vector_entry_point="sb3_robosoccer.envs.gym_vector_env:RoboSoccerVectorEnv",
                kwargs={"domain": domain},
            )
