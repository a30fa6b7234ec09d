"""Policies and features extractors over this package's observations.

The features extractors of :mod:`sb3_robosoccer.policies.extractors` read the
``entities`` observation mode and plug into any SB3 policy through ``policy_kwargs``::

    from stable_baselines3 import PPO
    from sb3_robosoccer.policies import EntityAttentionExtractor

    model = PPO("MlpPolicy", env, policy_kwargs={"features_extractor_class": EntityAttentionExtractor})

A train config names them (``policy_kwargs: {features_extractor_class: attention}``;
:data:`EXTRACTORS`). :class:`StraightLineResidualPolicy` starts as the straight line
and learns a residual on it (experimental); a train config names it ``policy: ResidualMlpPolicy``
(:data:`POLICIES`), with any algorithm. The MLP policies of the learner stay in
:mod:`sb3_robosoccer.reinforce.policies`. :class:`HeadingChoicePolicy` picks one of the
straight line and H headings by scores over every entity; DAgger trains it
(``algorithm: dagger``, ``policy: HeadingChoicePolicy``).
"""

from __future__ import annotations

from sb3_robosoccer.policies.choice import HeadingChoicePolicy
from sb3_robosoccer.policies.extractors import (
    DeepSetsExtractor,
    EntityAttentionExtractor,
    EntityGraphExtractor,
    split_entities,
)
from sb3_robosoccer.policies.residual import TARGET_INDICES, StraightLineResidualPolicy

__all__ = [
    "EXTRACTORS",
    "POLICIES",
    "TARGET_INDICES",
    "HeadingChoicePolicy",
    "StraightLineResidualPolicy",
    "DeepSetsExtractor",
    "EntityAttentionExtractor",
    "EntityGraphExtractor",
    "split_entities",
]

#: Features extractors by the names a train config uses.
EXTRACTORS = {
    "deepsets": DeepSetsExtractor,
    "attention": EntityAttentionExtractor,
    "graph": EntityGraphExtractor,
}

#: Policy classes a train config can name beside the algorithm's own aliases.
POLICIES = {"ResidualMlpPolicy": StraightLineResidualPolicy}
