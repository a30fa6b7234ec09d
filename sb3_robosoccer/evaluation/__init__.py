"""Decentralized team evaluation: the policy factory, the batched runner, and results as CSV."""

from sb3_robosoccer.evaluation.factory import POLICY_KINDS, make_policy
from sb3_robosoccer.evaluation.runner import (
    CHUNK_WORLDS,
    SEED_MAX,
    check_fits,
    check_seeds,
    evaluate,
    evaluate_state,
    run_policies,
)

__all__ = [
    "CHUNK_WORLDS",
    "POLICY_KINDS",
    "SEED_MAX",
    "check_fits",
    "check_seeds",
    "evaluate",
    "evaluate_state",
    "make_policy",
    "run_policies",
]
