"""sb3_robosoccer: a batched robosoccer motion-planning benchmark for Stable-Baselines3.

Importing the package registers its Gymnasium environments (``RoboSoccer-v0``,
``RoboSoccerDynamic-v0``, ``RoboSoccerLarge-v0``), so
``gymnasium.make("sb3_robosoccer:RoboSoccer-v0")`` works.
"""

from sb3_robosoccer.baselines import TargetToTargetPolicy, baseline_actions
from sb3_robosoccer.domains import DomainConfig, DomainError, load_domain
from sb3_robosoccer.envs import RoboSoccerEnv, RoboSoccerVecEnv, make_vec_env, register_envs
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.version import __version__
from sb3_robosoccer.world import StepEvents, World, WorldState

register_envs()

__all__ = [
    "BatchMeanREINFORCE",
    "DomainConfig",
    "DomainError",
    "RoboSoccerEnv",
    "RoboSoccerVecEnv",
    "StepEvents",
    "TargetToTargetPolicy",
    "World",
    "WorldState",
    "__version__",
    "baseline_actions",
    "load_domain",
    "make_vec_env",
]
