"""Adapters of the batched world: a Gymnasium env (a batch of one) and an SB3 VecEnv."""

from sb3_robosoccer.envs.robosoccer_env import RoboSoccerEnv, register_envs
from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv, make_vec_env

__all__ = ["RoboSoccerEnv", "RoboSoccerVecEnv", "make_vec_env", "register_envs"]
