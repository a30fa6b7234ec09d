"""Batch-mean advantage REINFORCE, the paper's learner, in sb3-contrib's layout.

``BatchMeanREINFORCE("MlpPolicy", env)`` trains like any SB3 algorithm (``learn``,
callbacks, the logger, ``save``, ``load``, ``predict``); the env must be able to score
candidate actions (branch mode) or copy and restore its state (episode mode), as
:class:`~sb3_robosoccer.RoboSoccerEnv` can.
"""

from sb3_robosoccer.reinforce.batch_mean_reinforce import BatchMeanREINFORCE, batch_mean_loss, radial_clip
from sb3_robosoccer.reinforce.buffers import batch_mean_advantages, episode_advantages
from sb3_robosoccer.reinforce.policies import BatchMeanPolicy, MlpPolicy

__all__ = [
    "BatchMeanPolicy",
    "BatchMeanREINFORCE",
    "MlpPolicy",
    "batch_mean_advantages",
    "batch_mean_loss",
    "episode_advantages",
    "radial_clip",
]
