"""sb3_robosoccer: a batched robosoccer motion-planning benchmark for Stable-Baselines3.

Importing the package registers its Gymnasium environments (``RoboSoccer-v0``,
``RoboSoccerDynamic-v0``, ``RoboSoccerLarge-v0``), so
``gymnasium.make("sb3_robosoccer:RoboSoccer-v0")`` works.
"""

from typing import Any

from sb3_robosoccer.baselines import TargetToTargetPolicy, baseline_actions
from sb3_robosoccer.domains import DomainConfig, DomainError, load_domain
from sb3_robosoccer.envs import (
    RoboSoccerEnv,
    RoboSoccerTeamVecEnv,
    RoboSoccerVecEnv,
    RoboSoccerVectorEnv,
    make_team_vec_env,
    make_vec_env,
    register_envs,
    robosoccer_v0,
)
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.version import __version__
from sb3_robosoccer.world import StepEvents, World, WorldState

register_envs()

__all__ = [
    "BatchMeanREINFORCE",
    "DomainConfig",
    "DomainError",
    "RoboSoccerEnv",
    "RoboSoccerParallelEnv",
    "RoboSoccerTeamVecEnv",
    "RoboSoccerVecEnv",
    "RoboSoccerVectorEnv",
    "StepEvents",
    "TargetToTargetPolicy",
    "World",
    "WorldState",
    "__version__",
    "baseline_actions",
    "load_domain",
    "make_team_vec_env",
    "make_vec_env",
    "robosoccer_v0",
]


def __getattr__(name: str) -> Any:
    # The PettingZoo class needs the optional ``team`` extra: imported on first use only.
    if name == "RoboSoccerParallelEnv":
        return robosoccer_v0._parallel_class()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
