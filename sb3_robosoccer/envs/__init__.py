"""Adapters of the batched world: a Gymnasium env (a batch of one), an SB3 VecEnv, the team
VecEnv (every agent a slot), Gymnasium's vector env, the PettingZoo env
(:mod:`~sb3_robosoccer.envs.robosoccer_v0`, needs the ``team`` extra), and the tracker of
partially observed entities as a Gymnasium wrapper and a VecEnv wrapper. Each adapter is a
thin layer over :mod:`~sb3_robosoccer.envs.core`, which holds what they share (spaces,
problem drawing, the controlled agent's step and observation, the teams' step)."""

from typing import Any

from sb3_robosoccer.envs import robosoccer_v0
from sb3_robosoccer.envs.gym_vector_env import RoboSoccerVectorEnv
from sb3_robosoccer.envs.robosoccer_env import RoboSoccerEnv, register_envs
from sb3_robosoccer.envs.team_vec_env import RoboSoccerTeamVecEnv, make_team_vec_env
from sb3_robosoccer.envs.tracking import TrackEntities, VecTrackEntities
from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv, make_vec_env

__all__ = [
    "RoboSoccerEnv",
    "RoboSoccerParallelEnv",
    "RoboSoccerTeamVecEnv",
    "RoboSoccerVecEnv",
    "RoboSoccerVectorEnv",
    "TrackEntities",
    "VecTrackEntities",
    "make_team_vec_env",
    "make_vec_env",
    "register_envs",
    "robosoccer_v0",
]


def __getattr__(name: str) -> Any:
    # The PettingZoo class needs the optional extra: imported on first use only.
    if name == "RoboSoccerParallelEnv":
        return robosoccer_v0._parallel_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
