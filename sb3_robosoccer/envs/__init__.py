"""Adapters of the batched world to Gymnasium (and, later, SB3's VecEnv)."""

from sb3_robosoccer.envs.robosoccer_env import RoboSoccerEnv, register_envs

__all__ = ["RoboSoccerEnv", "register_envs"]
