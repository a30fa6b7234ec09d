"""Gymnasium's vector API over the batched world: ``gymnasium.make_vec(..., "vector_entry_point")``.

``gymnasium.make_vec("sb3_robosoccer:RoboSoccerLarge-v0", num_envs=64,
vectorization_mode="vector_entry_point")`` returns a :class:`RoboSoccerVectorEnv`: 64
worlds stepped as one array operation, each sub-environment the same as a
:class:`~sb3_robosoccer.RoboSoccerEnv` (agent 0 controlled, teammates on the baseline).

**Autoreset: Gymnasium's default, next step** (``metadata["autoreset_mode"] ==
AutoresetMode.NEXT_STEP``; https://farama.org/Vector-Autoreset-Mode). The step in which
a sub-environment's episode ends returns that episode's last observation, reward and
``terminated`` / ``truncated``. The *next* ``step`` resets it instead of stepping it: its
action is ignored, and it returns the first observation of a new problem (drawn from the
sub-environment's generator, as a plain ``reset()`` of the single env would), reward 0,
``terminated = truncated = False``, and the reset's info (``seed``, ``problem``).
Transitions, rewards, flags and problems equal those of
``gymnasium.make_vec(id, num_envs, vectorization_mode="sync")`` step for step.

``reset(seed=s)`` seeds sub-environment ``i`` with ``s + i`` (a list gives one seed each,
as in ``SyncVectorEnv``); ``options={"problem": i}`` goes to every sub-environment.
``infos`` is a dict of arrays with Gymnasium's ``_key`` masks: the step's
``targets_reached``, ``collisions``, the team's, ``clearance`` for the sub-environments
that stepped, ``seed`` and ``problem`` for all.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from sb3_robosoccer.envs.core import (
    METADATA,
    ProblemDraws,
    action_space,
    check_count,
    check_render_mode,
    observation_space,
    observe_controlled,
    step_controlled,
    warn_no_render_mode,
)
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.world import World

__all__ = ["RoboSoccerVectorEnv"]

_STEP_KEYS = (
    "targets_reached",
    "collisions",
    "team_targets_reached",
    "team_collisions",
    "clearance",
)


class RoboSoccerVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` :class:`~sb3_robosoccer.RoboSoccerEnv` sub-environments in one batched world.

    :param num_envs: the number of sub-environments (worlds)
    :param domain: a domain name, YAML path, registered env id or :class:`DomainConfig`
    :param render_mode: ``None`` or ``"rgb_array"`` (``render()`` returns one image per world)
    :param max_episode_steps: the horizon, as ``gymnasium.make_vec`` passes the registered
        one; another value than the domain's truncates episodes there
    """

    metadata = {**METADATA, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        domain: str | DomainConfig = "simple",
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
    ) -> None:
        self.num_envs = check_count("num_envs", num_envs)
        self.render_mode = check_render_mode(render_mode)
        self.config = domain_config(domain)
        if max_episode_steps is not None and max_episode_steps != self.config.horizon:
            # gymnasium.make_vec passes the registered horizon; another value truncates there.
            self.config = self.config.replace(horizon=int(max_episode_steps))
        self.world = World(self.config)
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._draws = ProblemDraws(self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: a list needs num_envs={self.num_envs} seeds, got {len(seeds)}")
        drawn = self._draws.draw_many(range(self.num_envs), seeds, [options] * self.num_envs)
        problem_seeds, problems = (np.array(d, dtype=np.int64) for d in drawn)
        self.world.reset(problem_seeds, problems)
        self._autoreset[:] = False
        full = np.ones(self.num_envs, dtype=bool)
        infos = {"seed": problem_seeds, "_seed": full, "problem": problems, "_problem": full.copy()}
        return observe_controlled(self.world), infos

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self.world.state is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2)
        resetting = self._autoreset.copy()
        # Every world steps (one array operation); those due for a reset are then replaced.
        actions = np.where(resetting[:, None], 0.0, actions)
        events, terminated, truncated = step_controlled(self.world, actions)
        rewards = events.reward[:, 0].astype(np.float64)
        stepped = ~resetting
        columns = {
            "targets_reached": events.reached[:, 0].astype(np.int64),
            "collisions": events.collided[:, 0].astype(np.int64),
            "team_targets_reached": events.reached.sum(axis=1),
            "team_collisions": events.collided.sum(axis=1),
            "clearance": events.clearance[:, 0].copy(),
        }
        if resetting.any():
            index = np.flatnonzero(resetting)
            seeds, problems = self._draws.draw_many(index)
            self.world.reset_worlds(index, np.array(seeds), np.array(problems))
            rewards[index] = 0.0
            terminated[index] = False
            truncated[index] = False
        obs = observe_controlled(self.world)
        state = self.world.state
        infos: dict[str, Any] = {}
        for key in _STEP_KEYS:
            infos[key] = np.where(stepped, columns[key], 0).astype(columns[key].dtype)
            infos[f"_{key}"] = stepped.copy()
        full = np.ones(self.num_envs, dtype=bool)
        infos.update(seed=state.seed.copy(), _seed=full, problem=state.problem.copy(), _problem=full.copy())
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        if warn_no_render_mode(self.render_mode):
            return None
        from sb3_robosoccer.viz.rendering import render_rgb

        return tuple(render_rgb(self.config, self.world.state, b) for b in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self.world.state = None
