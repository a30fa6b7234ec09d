"""What acts on a world at run time: the adapters of the baseline, SB3 models and planners
to one team-policy protocol, model files, fast inference, and opponent models."""

from sb3_robosoccer.agents.adapters import (
    ENTITY_SLOTS,
    BaselinePolicy,
    ModelPolicy,
    StatePolicy,
    TeamPolicy,
    any_entity_slots,
    domain_for_model,
    model_observation,
    model_tracker,
)

__all__ = [
    "ENTITY_SLOTS",
    "BaselinePolicy",
    "ModelPolicy",
    "StatePolicy",
    "TeamPolicy",
    "any_entity_slots",
    "domain_for_model",
    "model_observation",
    "model_tracker",
]
