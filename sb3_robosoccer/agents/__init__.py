"""What acts on a world at run time: SB3 models as team policies (the protocol of
:mod:`sb3_robosoccer.sim.policy`), model files, fast inference, and opponent models."""

from sb3_robosoccer.agents.adapters import (
    ENTITY_SLOTS,
    ModelPolicy,
    TeamPolicy,
    any_entity_slots,
    domain_for_model,
    model_observation,
    model_tracker,
)

__all__ = [
    "ENTITY_SLOTS",
    "ModelPolicy",
    "TeamPolicy",
    "any_entity_slots",
    "domain_for_model",
    "model_observation",
    "model_tracker",
]
