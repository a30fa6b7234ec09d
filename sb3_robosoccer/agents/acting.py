"""How a saved heading-policy model acts: its one-step shield and its tracker.

The weights stay as trained; what changes is how the model picks its move. The shield
(:meth:`~sb3_robosoccer.policies.HeadingChoicePolicy.shielded`) skips, or with a penalty
lowers, the moves that the observation predicts to end within a margin of an obstacle;
the tracker (:mod:`sb3_robosoccer.sim.tracking`) fills the gaps of partially observed
entities. Both are saved with the model, so every command that takes a model file acts
as it was set here (``robosoccer model act`` writes such a copy).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_robosoccer.agents.models import default_model_path, load_model
from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.policies import HeadingChoicePolicy
from sb3_robosoccer.sim.tracking import parse_tracking

__all__ = ["KEEP", "act_with", "parse_tracking_option", "write_acting_copy"]

#: The value of :func:`act_with`'s ``shield`` and ``tracking`` that keeps the model's own.
KEEP = "keep"


def parse_tracking_option(text: str) -> dict[str, Any] | None:
    """Tracker settings from a command-line value: ``"off"`` (no tracker: ``None``),
    ``""`` (the defaults) or ``"gain=G,coast=C"``.

    :raises ValueError: settings that are not valid (:func:`~sb3_robosoccer.sim.tracking.parse_tracking`)
    """
    return None if text.strip() == "off" else parse_tracking(text)


def act_with(
    model: BaseAlgorithm,
    shield: float | str = KEEP,
    shield_penalty: float | None = None,
    tracking: dict[str, Any] | str | None = KEEP,
    source: str = "the model",
) -> BaseAlgorithm:
    """Set, in place, how a :class:`~sb3_robosoccer.policies.HeadingChoicePolicy` model acts.

    :param model: a loaded model whose policy is a ``HeadingChoicePolicy``
    :param shield: the shield's margin (field-scaled units), or :data:`KEEP` for the
        model's own shield and penalty
    :param shield_penalty: with a margin: ``None`` (the shield forbids unsafe moves) or
        the amount their scores are lowered by
    :param tracking: tracker settings (``{"gain": ..., "coast": ...}``), ``None`` for no
        tracker, or :data:`KEEP` for the model's own
    :param source: what the errors name (a model file)
    :return: the model, for chaining
    :raises ValueError: the policy is not a ``HeadingChoicePolicy``
    """
    if not isinstance(model.policy, HeadingChoicePolicy):
        raise ValueError(f"{source} is not a HeadingChoicePolicy model ({type(model.policy).__name__})")
    if shield != KEEP:
        margin = float(shield)
        penalty = None if shield_penalty is None else float(shield_penalty)
        model.policy.shield, model.policy.shield_penalty = margin, penalty
        # What load rebuilds the policy from.
        model.policy_kwargs = {**model.policy_kwargs, "shield": margin, "shield_penalty": penalty}
    if not (isinstance(tracking, str) and tracking == KEEP):
        model.robosoccer_tracking = tracking
    return model


def write_acting_copy(
    model: str | Path,
    out: str | Path,
    shield: float | str = KEEP,
    shield_penalty: float | None = None,
    tracking: dict[str, Any] | str | None = KEEP,
) -> BaseAlgorithm:
    """Save a copy of a model file that acts with the given shield and tracker (:func:`act_with`).

    The copy keeps the weights and the observation settings the model was trained with.

    :param model: a model file, or ``"default"`` for the embedded model
    :param out: the file to write (its folder is made; written atomically)
    :return: the model as saved
    :raises ModelFileError: the model file is missing or corrupt
    :raises ValueError: the policy is not a ``HeadingChoicePolicy``
    """
    path = default_model_path() if str(model) == "default" else Path(model)
    loaded = act_with(load_model(path), shield, shield_penalty, tracking, source=str(path))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        loaded.save(tmp)
    return loaded
