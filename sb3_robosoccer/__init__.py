"""sb3_robosoccer: a batched robosoccer motion-planning benchmark for Stable-Baselines3.

Importing the package registers its Gymnasium environments (``RoboSoccer-v0``,
``RoboSoccerDynamic-v0``, ``RoboSoccerLarge-v0``), so
``gymnasium.make("sb3_robosoccer:RoboSoccer-v0")`` works.

The package is in layers, lowest first; each imports only itself and the layers below
(``tests/test_layers.py``):

- ``common``: typed configs, atomic files, the actor-only SB3 algorithm base;
- ``sim``: the batched world, its kernels, problems, domains, observations, the
  straight-line baseline, episodes, the tracker of partial observations;
- ``viz``: frames, plots and animations;
- ``planners``: ORCA, RRT*, the MPC reference, the greedy planner;
- ``envs``: the Gymnasium, VecEnv, team VecEnv, vector and PettingZoo adapters;
- ``policies``, then ``reinforce`` and ``dagger``: networks and learners;
- ``agents``: what acts at run time (team-policy adapters, model files, fast inference,
  opponent models);
- ``training``: run folders from train configs;
- ``evaluation``: the policy factory, the decentralized runner, results as CSV;
- ``experiments``: the paper's protocol, sweeps, scaling, headroom, benchmarks;
- ``cli``: the ``robosoccer`` command.
"""

import importlib
import sys
from typing import Any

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
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy, baseline_actions
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, load_domain
from sb3_robosoccer.sim.world import StepEvents, World, WorldState
from sb3_robosoccer.version import __version__

register_envs()

#: The only earlier module paths kept importable: the README of earlier versions imported
#: from them. Saved files need no alias: the classes they pickle stay where they were
#: (``policies``, ``dagger``, ``reinforce``), and ``training.LinearDecay`` is re-exported.
ALIASES = {
    f"{__name__}.domains": f"{__name__}.sim.domains",
    f"{__name__}.observation": f"{__name__}.sim.observation",
}
for _old, _new in ALIASES.items():
    sys.modules[_old] = importlib.import_module(_new)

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
