"""DAgger from a state planner (the MPC reference), in sb3-contrib's layout.

``DAgger("MlpPolicy", make_vec_env("agile", 256))`` distils the expert's actions into an
SB3 policy: the policy acts (mixed with the expert early on), the expert labels every
visited state from the world's true state, and the policy is fitted to the aggregated
labels. ``learn``, callbacks, the logger, ``save``, ``load`` and ``predict`` work as
with any SB3 algorithm, and the saved policy is an ``ActorCriticPolicy`` that PPO or
BatchMeanREINFORCE can fine-tune.
"""

from sb3_robosoccer.dagger.dagger import EXPERTS, DAgger, expert_labels
from sb3_robosoccer.dagger.policies import MlpPolicy

__all__ = ["EXPERTS", "DAgger", "MlpPolicy", "expert_labels"]
