"""The tracker of partially observed entities (:mod:`sb3_robosoccer.sim.tracking`) as wrappers.

Evaluation applies a model's tracker itself (:class:`~sb3_robosoccer.agents.adapters.ModelPolicy`);
these wrappers give the same observations to anything that reads an env:

>>> from sb3_robosoccer import RoboSoccerEnv, load_domain, make_vec_env
>>> from sb3_robosoccer.envs.tracking import TrackEntities, VecTrackEntities
>>> config = load_domain("agile_partial").replace(observation={"mode": "entities"})
>>> env = TrackEntities(RoboSoccerEnv(config))
>>> venv = VecTrackEntities(make_vec_env(config, n_envs=64))

so that ``model.predict`` on a wrapped env acts as ``robosoccer eval`` does, and a model
can also be trained on tracked observations. Each wrapper keeps one row of tracks per
environment, restarted at every reset (the VecEnv's automatic ones included: the first
observation of the new episode restarts its row). ``terminal_observation`` in the
VecEnv's ``infos`` stays the raw last observation.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT
from sb3_robosoccer.sim.tracking import EntityTracker

__all__ = ["TrackEntities", "VecTrackEntities"]


def _check_space(space: gym.Space) -> None:
    shape = getattr(space, "shape", None)
    if not isinstance(space, gym.spaces.Box) or shape is None or len(shape) != 1:
        raise ValueError(f"the tracker needs the entities observation (a flat Box), got {space}")
    width = shape[0]
    if width <= ENTITY_OWN or (width - ENTITY_OWN) % ENTITY_SLOT:
        raise ValueError(f"the tracker needs the entities observation (13 + 13 S numbers), got {width}")


class TrackEntities(gym.ObservationWrapper):
    """A Gymnasium env's ``entities`` observations with the tracks in place of the detections.

    :param env: an env with the ``entities`` observation (13 + 13 S numbers)
    :param gain: :class:`~sb3_robosoccer.sim.tracking.EntityTracker`'s gain
    :param coast: its steps of coasting
    :raises ValueError: another observation space, or settings that are not valid
    """

    def __init__(self, env: gym.Env, gain: float = 0.2, coast: int = 3) -> None:
        super().__init__(env)
        _check_space(env.observation_space)
        self.tracker = EntityTracker(gain=gain, coast=coast)
        self._start = True

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict]:
        self._start = True
        return super().reset(seed=seed, options=options)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        start, self._start = self._start, False
        return self.tracker(observation[None], np.array([start]))[0]


class VecTrackEntities(VecEnvWrapper):
    """An SB3 VecEnv's ``entities`` observations with the tracks in place of the detections.

    :param venv: a VecEnv with the ``entities`` observation (13 + 13 S numbers)
    :param gain: :class:`~sb3_robosoccer.sim.tracking.EntityTracker`'s gain
    :param coast: its steps of coasting
    :raises ValueError: another observation space, or settings that are not valid
    """

    def __init__(self, venv: VecEnv, gain: float = 0.2, coast: int = 3) -> None:
        super().__init__(venv)
        _check_space(venv.observation_space)
        self.tracker = EntityTracker(gain=gain, coast=coast)

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        return self.tracker(obs, np.ones(self.num_envs, dtype=bool))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        return self.tracker(obs, np.asarray(dones, dtype=bool)), rewards, dones, infos
