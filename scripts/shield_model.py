"""A copy of a heading-policy model that acts with the one-step shield on.

    python scripts/shield_model.py --model default --margin 0.05 --out runs/shield_005/model.zip
    python scripts/shield_model.py --margin 0 --penalty 10 --out runs/soft_shield/model.zip
    python scripts/shield_model.py --margin 0 --penalty 30 --tracking "" --out runs/tracked/model.zip
    python scripts/shield_model.py --margin 0 --penalty 30 --tracking off --out runs/untracked/model.zip

Loads the model (``default``: the embedded one), sets its ``HeadingChoicePolicy``'s
``shield`` margin and ``shield_penalty``
(:meth:`~sb3_robosoccer.policies.HeadingChoicePolicy.shielded`) and saves
it, with the observation settings it was trained with, so that every command that takes
``--model`` (and ``scripts/quality_targets.py``) evaluates it. The weights are unchanged.
``--tracking`` sets the tracker it acts with in partially observed domains
(:mod:`sb3_robosoccer.sim.tracking`: ``""`` the defaults, ``"gain=0.2,coast=3"``, or ``off``);
without it, the model's own is kept.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default", help="a model file, or 'default'")
    parser.add_argument("--margin", type=float, required=True, help="the margin, field-scaled units")
    parser.add_argument("--penalty", type=float, default=None, help="lower unsafe moves' scores by this")
    parser.add_argument("--tracking", default=None, help='"", "gain=G,coast=C" or off')
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    from sb3_robosoccer.agents.models import default_model_path, load_model
    from sb3_robosoccer.common.fileio import atomic_path
    from sb3_robosoccer.policies import HeadingChoicePolicy
    from sb3_robosoccer.sim.tracking import parse_tracking

    path = default_model_path() if args.model == "default" else Path(args.model)
    model = load_model(path)
    if not isinstance(model.policy, HeadingChoicePolicy):
        print(f"error: {path} is not a HeadingChoicePolicy model ({type(model.policy).__name__})")
        return 1
    model.policy.shield, model.policy.shield_penalty = args.margin, args.penalty
    shield = {"shield": args.margin, "shield_penalty": args.penalty}
    model.policy_kwargs = {**model.policy_kwargs, **shield}  # what load rebuilds the policy from
    if args.tracking is not None:
        try:
            model.robosoccer_tracking = None if args.tracking == "off" else parse_tracking(args.tracking)
        except ValueError as error:
            print(f"error: --tracking: {error}")
            return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out) as tmp:
        model.save(tmp)
    tracking = getattr(model, "robosoccer_tracking", None)
    print(f"wrote {args.out}: {path.name}, shield {args.margin}, penalty {args.penalty}, tracking {tracking}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
