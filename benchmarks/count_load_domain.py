"""How often one ``robosoccer eval`` run resolves a domain: calls of ``load_domain``.

A profiler hook (``sys.setprofile``) counts every call of the function, whatever name a
module imported it under, and whether its argument was already a ``DomainConfig``.

    python benchmarks/count_load_domain.py [EVAL ARGS ...]   # default: --domain large --policy model
"""

from __future__ import annotations

import sys
import tempfile
from collections import Counter

from typer.testing import CliRunner


def count(args: list[str]) -> Counter:
    import sb3_robosoccer.domains as domains  # an alias of sb3_robosoccer.sim.domains

    from sb3_robosoccer.cli import app

    code = domains.load_domain.__code__
    calls: Counter = Counter()

    def hook(frame, event, arg):  # noqa: ANN001
        if event == "call" and frame.f_code is code:
            value = frame.f_locals.get("domain", frame.f_locals.get("source"))
            calls["DomainConfig" if isinstance(value, domains.DomainConfig) else type(value).__name__] += 1
            caller = frame.f_back
            calls[f"from {caller.f_globals.get('__name__')}.{caller.f_code.co_name}"] += 1

    with tempfile.TemporaryDirectory() as out:
        sys.setprofile(hook)
        try:
            result = CliRunner().invoke(app, ["eval", *args, "--out", out, "--no-progress"])
        finally:
            sys.setprofile(None)
    if result.exit_code != 0:
        raise SystemExit(f"eval failed: {result.output}")
    return calls


if __name__ == "__main__":
    args = sys.argv[1:] or ["--domain", "large", "--policy", "model", "--seeds", "10", "--problems", "2"]
    calls = count(args)
    total = sum(v for k, v in calls.items() if not k.startswith("from "))
    print(f"load_domain calls: {total}")
    for key, value in sorted(calls.items()):
        print(f"  {key}: {value}")
