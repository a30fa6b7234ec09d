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

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_robosoccer.envs.core import (
    WorldVecEnv,
    candidate_actions,
    check_count,
    observation_space,
    observe_controlled,
    score_controlled,
    step_controlled,
    step_infos,
)
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.world import WorldState

__all__ = ["RoboSoccerVecEnv", "make_vec_env"]


class RoboSoccerVecEnv(WorldVecEnv):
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

    def __init__(
        self, domain: str | DomainConfig = "simple", n_envs: int = 8, render_mode: str | None = None
    ) -> None:
        n_envs = check_count("n_envs", n_envs)
        config = domain_config(domain)
        super().__init__(config, n_envs, 1, observation_space(config), render_mode)

    # -- VecEnv API -------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        self._load_problems()
        return observe_controlled(self.world)

    def step_wait(self) -> VecEnvStepReturn:
        events, terminated, truncated = step_controlled(self.world, self._actions)
        state = self.world.state
        obs = observe_controlled(self.world)
        rewards = events.reward[:, 0].astype(np.float32)
        dones = terminated | truncated
        infos = step_infos(events, state)
        for info, flag in zip(infos, truncated.tolist(), strict=True):  # as DummyVecEnv: every step
            info["TimeLimit.truncated"] = flag
        if dones.any():
            index = np.flatnonzero(dones)
            for b in index:
                infos[b]["terminal_observation"] = obs[b]
            self._load_problems(index)
            obs = observe_controlled(self.world)
        return obs, rewards, dones, infos

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        idx = list(self._get_indices(indices))
        if method_name == "score_actions":
            (actions,) = method_args or (method_kwargs["actions"],)
            actions = candidate_actions(self.world.state, actions)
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
            (:func:`~sb3_robosoccer.envs.core.score_controlled`)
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
