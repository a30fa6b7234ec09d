"""The simulator: the batched world and its compiled kernels, problems, domains,
observations, the straight-line baseline, episodes, and the tracker of partial observations.
It knows nothing of Gymnasium, SB3 or the CLI."""

from sb3_robosoccer.sim.baselines import TargetToTargetPolicy, baseline_actions
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, ObservationConfig, load_domain
from sb3_robosoccer.sim.episode import Episode, record_episode
from sb3_robosoccer.sim.policy import ObservingPolicy, TeamPolicy
from sb3_robosoccer.sim.world import StepEvents, World, WorldState

__all__ = [
    "DomainConfig",
    "DomainError",
    "Episode",
    "ObservationConfig",
    "ObservingPolicy",
    "StepEvents",
    "TargetToTargetPolicy",
    "TeamPolicy",
    "World",
    "WorldState",
    "baseline_actions",
    "load_domain",
    "record_episode",
]
