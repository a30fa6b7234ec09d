"""The single-agent Gymnasium environment: a batch of one world."""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from sb3_robosoccer.envs.core import (
    METADATA,
    ProblemDraws,
    Trails,
    action_space,
    candidate_actions,
    check_render_mode,
    choose_problem,
    joint_action,
    observation_space,
    observe_controlled,
    opponent_actions,
    render_with_trails,
    score_controlled,
    step_controlled,
    step_infos,
)
from sb3_robosoccer.sim.domains import ENV_IDS, DomainConfig, domain_config, load_domain
from sb3_robosoccer.sim.world import World, WorldState

# choose_problem, joint_action, opponent_actions, score_controlled and step_infos live in
# envs.core, ENV_IDS in sim.domains; they stay importable from here.
__all__ = [
    "ENV_IDS",
    "RoboSoccerEnv",
    "choose_problem",
    "joint_action",
    "opponent_actions",
    "register_envs",
    "score_controlled",
    "step_infos",
]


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

    metadata = dict(METADATA)

    def __init__(self, domain: str | DomainConfig = "simple", render_mode: str | None = None) -> None:
        self.render_mode = check_render_mode(render_mode)
        self.config = domain_config(domain)
        self.world = World(self.config)
        self.observation_space = observation_space(self.config)
        self.action_space = action_space()
        self._draws = ProblemDraws(1)
        self.trails = Trails()

    # -- Gymnasium API ----------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        problem_seed, problem = self._draws.draw(0, seed, options, rng=self.np_random)
        self.trails.restart(self.world.reset(problem_seed, [problem]))
        return observe_controlled(self.world)[0], {"seed": problem_seed, "problem": problem}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        events, terminated, truncated = step_controlled(self.world, action)
        self.trails.record(self.world.state)
        (info,) = step_infos(events, self.world.state)
        return (
            observe_controlled(self.world)[0],
            float(events.reward[0, 0]),
            bool(terminated[0]),
            bool(truncated[0]),
            info,
        )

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
        self.trails.restart(state)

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
        :param horizon: score over this many steps (:func:`~sb3_robosoccer.envs.core.score_controlled`)
        :param gamma: their discount
        :param continuation: ``"hold"`` or ``"baseline"`` after the candidate's steps
        :param hold: steps the candidate is played before the continuation
        :return: (K,) rewards, each the reward :meth:`step` would return for that action
            (the discounted h-step sum with ``horizon`` h > 1)
        """
        actions = candidate_actions(self.world.state, actions)
        return score_controlled(self.world, actions[None], horizon, gamma, continuation, hold)[0]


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
