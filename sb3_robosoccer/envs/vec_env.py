"""A native SB3 ``VecEnv`` over the batched world: n_envs worlds stepped as one array op.

Each of the ``n_envs`` sub-environments behaves exactly like a
:class:`~sb3_robosoccer.envs.RoboSoccerEnv` (same problems for the same seeds, same
rewards, observations, ``info`` keys), and the vector follows SB3's conventions: done
sub-environments are reset automatically, ``infos[i]["terminal_observation"]`` holds the
last observation and ``infos[i]["TimeLimit.truncated"]`` tells a truncation from a
termination. Its transitions equal those of a ``DummyVecEnv`` of ``RoboSoccerEnv`` for
the same seeds, step for step, at a fraction of the cost.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_robosoccer.envs.robosoccer_env import (
    RoboSoccerEnv,
    choose_problem,
    joint_action,
    opponent_actions,
    resolve_domain,
    score_controlled,
    step_infos,
)
from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.observation import observation_bounds, observe
from sb3_robosoccer.sim.world import World, WorldState

__all__ = ["RoboSoccerVecEnv", "make_vec_env"]


def candidate_actions(state: WorldState | None, actions: np.ndarray, num_envs: int) -> np.ndarray:
    """``score_actions``' input checked: (num_envs, K, 2) finite float64 candidates.

    :raises RuntimeError: no reset yet
    :raises ValueError: the shape is wrong, or a value is NaN or infinite
    """
    if state is None:
        raise RuntimeError("call reset() before score_actions()")
    actions = np.asarray(actions, dtype=np.float64)
    if actions.ndim != 3 or actions.shape[0] != num_envs or actions.shape[2] != 2:
        raise ValueError(f"actions must have shape ({num_envs}, K, 2), got {actions.shape}")
    if not np.isfinite(actions).all():
        raise ValueError("actions must be finite: got NaN or infinite values")
    return actions


class WorldProblems:
    """The problem draws of a batched VecEnv, per world, as each world's ``RoboSoccerEnv``
    would draw them. World ``b`` reads the seed and options set (``seed()``,
    ``set_options()``) for its first slot, ``b * _SLOTS_PER_WORLD``."""

    _SLOTS_PER_WORLD = 1

    def _init_problems(self, n_worlds: int) -> None:
        self._rngs: list[np.random.Generator | None] = [None] * n_worlds
        self._problem_seeds = [0] * n_worlds

    def _next_problems(self, worlds: Iterable[int], explicit: bool) -> tuple[list[int], list[int]]:
        """Draw the next problem of each world.

        Seeds and options set with ``seed()`` / ``set_options()`` apply to the next
        explicit :meth:`reset` only; an automatic reset after an episode ends uses
        neither, as in ``DummyVecEnv``.
        """
        seeds, problems = [], []
        for b in worlds:
            slot = b * self._SLOTS_PER_WORLD
            seed, options = (self._seeds[slot], self._options[slot]) if explicit else (None, None)  # type: ignore[attr-defined]
            if seed is not None or self._rngs[b] is None:
                self._rngs[b], _ = seeding.np_random(seed)
            if seed is not None:
                self._problem_seeds[b] = int(seed)
            s, p = choose_problem(self._rngs[b], options, self._problem_seeds[b])
            seeds.append(s)
            problems.append(p)
        if explicit:
            self._reset_seeds()  # type: ignore[attr-defined]
            self._reset_options()  # type: ignore[attr-defined]
        return seeds, problems


class SharedAttrs:
    """``get_attr`` and ``set_attr`` of a batched VecEnv whose members are one world's
    agents or worlds of one domain: they share the attributes :data:`SHARED_ATTRS`
    (the VecEnv's own), and none can be set one by one."""

    SHARED_ATTRS = ("config", "render_mode", "observation_space", "action_space", "metadata", "spec")
    _MEMBERS = "members"

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name not in self.SHARED_ATTRS:
            raise AttributeError(
                f"{type(self).__name__} {self._MEMBERS} share only {', '.join(self.SHARED_ATTRS)}; "
                f"no attribute {attr_name!r}"
            )
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]  # type: ignore[attr-defined]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(
            f"{type(self).__name__} {self._MEMBERS} have no settable attribute {attr_name!r}"
        )


class RoboSoccerVecEnv(WorldProblems, SharedAttrs, VecEnv):
    """``n_envs`` robosoccer envs in one batched world.

    :param domain: a domain name, YAML path or :class:`DomainConfig`, or a registered env
        id (``"RoboSoccerLarge-v0"``: its domain)
    :param n_envs: the number of sub-environments (worlds)
    :param render_mode: ``None`` or ``"rgb_array"`` (``get_images`` draws every world)

    Beyond the ``VecEnv`` API it offers :meth:`score_actions` (rewards of K candidate
    actions per sub-environment, not committed), :meth:`get_state` and :meth:`set_state`;
    ``env_method`` accepts ``"score_actions"``, ``"get_state"``, ``"set_state"`` with the
    per-env signatures of :class:`RoboSoccerEnv`, and ``get_attr`` the attributes all
    sub-environments share (``config``, ``render_mode``, spaces).
    """

    _MEMBERS = "sub-environments"
    spec = None  # no Gymnasium registry entry: the vector is built directly

    def __init__(
        self, domain: str | DomainConfig = "simple", n_envs: int = 8, render_mode: str | None = None
    ) -> None:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.config = resolve_domain(domain)
        self.world = World(self.config)
        self.render_mode = render_mode
        low, high = observation_bounds(self.config)
        super().__init__(
            n_envs,
            spaces.Box(low, high, dtype=np.float32),
            spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
        )
        self.metadata = dict(RoboSoccerEnv.metadata)
        self._init_problems(n_envs)
        self._actions: np.ndarray | None = None

    def _observe(self) -> np.ndarray:
        return observe(self.config, self.world.state, self.world.entities(), agents=slice(0, 1))[:, 0]

    # -- VecEnv API -------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        seeds, problems = self._next_problems(range(self.num_envs), explicit=True)
        self.world.reset(seeds, problems)
        self.reset_infos = [{"seed": s, "problem": p} for s, p in zip(seeds, problems, strict=True)]
        return self._observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self.world.state is None:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(self._actions, dtype=np.float64).reshape(self.num_envs, 2)
        state = self.world.state
        events = self.world.step(
            joint_action(state, actions),
            observed=slice(0, 1),
            obstacle_actions=opponent_actions(self.config, state),
        )
        state = self.world.state
        obs = self._observe()
        rewards = events.reward[:, 0].astype(np.float32)
        terminated = state.done[:, 0]
        truncated = (state.t >= self.config.horizon) & ~terminated
        dones = terminated | truncated
        infos = step_infos(events, state)
        for info, flag in zip(infos, truncated.tolist(), strict=True):  # as DummyVecEnv: every step
            info["TimeLimit.truncated"] = flag
        if dones.any():
            index = np.flatnonzero(dones)
            for b in index:
                infos[b]["terminal_observation"] = obs[b]
            seeds, problems = self._next_problems(index, explicit=False)
            self.world.reset_worlds(index, np.array(seeds), np.array(problems))
            for j, b in enumerate(index):
                self.reset_infos[b] = {"seed": seeds[j], "problem": problems[j]}
            obs = self._observe()
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.world.state = None

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        from sb3_robosoccer.viz.rendering import render_rgb

        return [render_rgb(self.config, self.world.state, b) for b in range(self.num_envs)]

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "score_actions":
            (actions,) = method_args or (method_kwargs["actions"],)
            actions = np.asarray(actions, dtype=np.float64)
            if actions.ndim != 2 or actions.shape[1] != 2:
                raise ValueError(f"actions must have shape (K, 2), got {actions.shape}")
            batch = np.broadcast_to(actions, (self.num_envs, *actions.shape))
            return list(self.score_actions(batch)[idx])
        if method_name == "get_state":
            return [self.get_state([i]) for i in idx]
        if method_name == "set_state":
            (state,) = method_args or (method_kwargs["state"],)
            for i in idx:
                self.set_state(state, [i])
            return [None] * len(idx)
        raise AttributeError(
            f"RoboSoccerVecEnv supports env_method 'score_actions', 'get_state', 'set_state'; "
            f"not {method_name!r}"
        )

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    # -- beyond the VecEnv API ------------------------------------------------------------------
    def score_actions(
        self,
        actions: np.ndarray,
        horizon: int = 1,
        gamma: float = 1.0,
        continuation: str = "hold",
        hold: int = 1,
    ) -> np.ndarray:
        """Rewards of K candidate actions per sub-environment from the current states.

        :param actions: (n_envs, K, 2) candidate actions of every sub-environment
        :param horizon: score over this many steps, ``gamma`` discounting: the candidate
            for ``hold`` steps, then ``continuation``
            (:func:`~sb3_robosoccer.envs.robosoccer_env.score_controlled`)
        :return: (n_envs, K) the reward each would get; nothing is committed
        """
        actions = candidate_actions(self.world.state, actions, self.num_envs)
        return score_controlled(self.world, actions, horizon, gamma, continuation, hold)

    def get_state(self, indices: VecEnvIndices = None) -> WorldState:
        """A copy of the states of the given sub-environments (all by default), batched."""
        if self.world.state is None:
            raise RuntimeError("call reset() before get_state()")
        return self.world.state.take(list(self._get_indices(indices)))

    def set_state(self, state: WorldState, indices: VecEnvIndices = None) -> None:
        """Restore sub-environment states taken with :meth:`get_state`."""
        idx = list(self._get_indices(indices))
        if state.n_worlds not in (1, len(idx)) or state.agent_pos.shape[1] != self.config.n_agents:
            raise ValueError("the state does not fit these sub-environments")
        if state.n_worlds == 1 and len(idx) > 1:
            state = state.repeat(len(idx))
        self.world.put(np.array(idx), state)


def make_vec_env(
    domain: str | DomainConfig = "simple",
    n_envs: int = 8,
    seed: int | None = 0,
    monitor: bool = True,
    render_mode: str | None = None,
) -> VecEnv:
    """The native batched VecEnv, seeded (sub-env ``i`` gets ``seed + i``, as SB3 does).

    Unlike SB3's ``make_vec_env(env_id, ...)`` it steps the worlds as one batch; it takes
    a domain (``"large"``, a YAML path, a config) or one of this package's registered env
    ids (``"RoboSoccerLarge-v0"``), not an arbitrary Gymnasium id.

    :param monitor: wrap it in SB3's ``VecMonitor`` so episode returns and lengths reach
        the logger (``rollout/ep_rew_mean``); the wrapper forwards ``score_actions``,
        ``get_state`` and ``set_state``
    """
    venv: VecEnv = RoboSoccerVecEnv(domain, n_envs, render_mode=render_mode)
    if seed is not None:
        venv.seed(seed)
    if monitor:
        venv = VecMonitor(venv)
    return venv
