"""A domain is resolved once, where it enters, and passed down as a DomainConfig."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from sb3_robosoccer.cli.app import app
from sb3_robosoccer.sim.domains import ENV_IDS, DomainConfig, DomainError, domain_config, load_domain
from sb3_robosoccer.sim.world import World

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
        ["--domain", "RoboSoccerDynamic-v0", "--policy", "baseline", "--seeds", "10", "--problems", "1"],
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


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_every_registered_env_id_is_a_domain_everywhere(env_id):
    builtin = load_domain(ENV_IDS[env_id])
    for form in (env_id, f"sb3_robosoccer:{env_id}"):
        assert domain_config(form) == builtin and load_domain(form) == builtin
    assert World(env_id).config == builtin


def test_an_unknown_env_id_is_one_line_naming_the_known_ones():
    for bad in ("RoboSoccerNav-Dynamic-v0", "sb3_robosoccer:RoboSoccerHuge-v0"):
        with pytest.raises(DomainError) as info:
            domain_config(bad)
        text = str(info.value)
        assert "\n" not in text and text.startswith(f"unknown domain {bad!r}")
        assert all(env_id in text for env_id in ENV_IDS) and "agile_partial" in text


def test_eval_takes_an_env_id_as_the_domain_it_loads(tmp_path):
    runner = CliRunner()
    episodes = []
    for domain in ("RoboSoccerDynamic-v0", "dynamic"):
        out = tmp_path / domain
        args = ["eval", "--domain", domain, "--policy", "baseline", "--seeds", "10", "--problems", "2"]
        result = runner.invoke(app, [*args, "--out", str(out), "--no-progress"])
        assert result.exit_code == 0, result.output
        episodes.append(pd.read_csv(out / "episodes.csv"))
    pd.testing.assert_frame_equal(*episodes)
    assert (episodes[0].domain == "dynamic").all()
    bad = runner.invoke(app, ["eval", "--domain", "RoboSoccerNav-Dynamic-v0", "--out", str(tmp_path / "x")])
    assert bad.exit_code == 2 and "Traceback" not in bad.output
    assert "unknown domain 'RoboSoccerNav-Dynamic-v0'" in bad.output and "RoboSoccerDynamic-v0" in bad.output
    assert not (tmp_path / "x").exists()
