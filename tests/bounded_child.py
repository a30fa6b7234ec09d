"""Run drawn domains and planner options under a memory limit; one JSON result per case.

Used by ``tests/test_bounds.py``: ``python bounded_child.py CASES.json LIMIT_BYTES``.
A case is ``{"domain": {...}, "policy": "baseline" | "mpc" | "greedy", "options": {...}}``;
its result is ``"ok"``, ``"error: <message>"`` (an expected one-line error) or
``"crash: <traceback>"``.
"""

from __future__ import annotations

import json
import resource
import sys
import traceback


def run(case: dict) -> str:
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import evaluate
    from sb3_robosoccer.sim.domains import DomainError, parse_domain

    try:
        config = parse_domain(case["domain"], source="drawn.yaml")
        policy, config, _ = make_policy(case["policy"], None, config, planner_options=case.get("options"))
        evaluate(policy, config, seeds=[10], problems=1)
    except (DomainError, ValueError) as exc:
        message = str(exc)
        return f"error: {message}" if message and "\n" not in message else f"crash: multi-line {message!r}"
    except BaseException:  # noqa: BLE001 - anything else is what the test looks for
        return "crash: " + traceback.format_exc()
    return "ok"


if __name__ == "__main__":
    limit = int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    with open(sys.argv[1], encoding="utf-8") as f:
        cases = json.load(f)
    print(json.dumps([run(case) for case in cases]))
