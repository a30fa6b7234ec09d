"""A domain is resolved once, where it enters, and passed down as a DomainConfig."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from sb3_robosoccer.sim.domains import DomainConfig, domain_config, load_domain

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "count_load_domain.py"


def counter():
    spec = importlib.util.spec_from_file_location("count_load_domain", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.count


@pytest.mark.parametrize(
    "args",
    [
        ["--domain", "large", "--policy", "model", "--seeds", "10", "--problems", "2"],
        ["--domain", "dynamic", "--policy", "baseline", "--seeds", "10", "--problems", "2"],
        ["--domain", "simple", "--policy", "greedy", "--seeds", "10", "--problems", "1"],
    ],
)
def test_one_eval_run_resolves_its_domain_once(args):
    calls = counter()(args)
    # one call, at the CLI's edge, on the name; none on a config already resolved
    assert calls["str"] == 1 and calls["DomainConfig"] == 0, dict(calls)
    assert calls["from sb3_robosoccer.cli.options.domain_option"] == 1


def test_domain_config_passes_a_config_through_and_resolves_the_rest():
    config = load_domain("dynamic")
    assert domain_config(config) is config
    assert isinstance(domain_config("dynamic"), DomainConfig) and domain_config("dynamic") == config
