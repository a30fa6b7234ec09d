"""Packaging: the console script, version, and every subpackage listed for the wheel."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import sb3_robosoccer
from sb3_robosoccer.cli.app import app

ROOT = Path(__file__).resolve().parents[1]


def test_version_and_help():
    runner = CliRunner()
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"robosoccer {sb3_robosoccer.__version__}"
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "render" in result.output


@pytest.mark.parametrize(
    ("args", "message", "hint"),
    [
        (["--frobnicate"], "No such option: --frobnicate", "robosoccer --help"),
        (["eval", "--frobnicate"], "No such option: --frobnicate", "robosoccer eval --help"),
        (["eval", "--problems", "x"], "'--problems'", "robosoccer eval --help"),
        (["eval", "--domain", "nope"], "unknown domain 'nope'", "robosoccer eval --help"),
        (["render"], "Missing option '--out'", "robosoccer render --help"),
        (["nope"], "No such command 'nope'", "robosoccer --help"),
    ],
)
def test_usage_errors_are_one_line_with_the_help_hint(args, message, hint):
    result = CliRunner().invoke(app, args, prog_name="robosoccer")
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ") and message in lines[0] and f"(try '{hint}')" in lines[0]
    assert "Traceback" not in result.output


def test_bare_command_prints_the_help():
    result = CliRunner().invoke(app, [], prog_name="robosoccer")
    assert result.exit_code == 2 and "Commands:" in result.output


def test_top_level_help_shows_every_description_whole():
    result = CliRunner().invoke(app, ["--help"], prog_name="robosoccer")
    assert result.exit_code == 0
    commands = result.output.split("Commands:")[1].strip().splitlines()
    assert len(commands) == len(app.registered_commands) + len(app.registered_groups)  # one line each
    for line in commands:
        assert not line.rstrip().endswith("..."), line
        assert line.rstrip().endswith("."), line


@pytest.mark.skipif(sys.version_info < (3, 11), reason="tomllib is Python 3.11+")
def test_every_subpackage_is_in_the_wheel():
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "sb3_robosoccer").rglob("__init__.py")
    }
    assert found <= listed
    assert (ROOT / "sb3_robosoccer" / "py.typed").exists()
    assert config["package-dir"]["sb3_robosoccer.configs"] == "configs"


def _defaults(command: str) -> dict:
    import typer.main

    group = typer.main.get_command(app)
    return {p.name: p.default for p in group.commands[command].params}


def test_commands_share_defaults_and_names():
    shared = ("domain", "policy", "model", "vecnormalize", "planning_ms", "planner_seed")
    eval_, compare, render = (_defaults(c) for c in ("eval", "compare-baseline", "render"))
    for name in shared:
        assert eval_[name] == compare[name] == render[name], name
    assert str(render["domain"]) == "large" and str(render["policy"].value) == "model"
    # problem seeds: --seeds (alias --problem-seeds) in eval, --problem-seed in render
    result = CliRunner().invoke(app, ["eval", "--help"])
    assert "--problem-seeds" in result.output
    result = CliRunner().invoke(app, ["render", "--help"])
    assert "--problem-seed" in result.output and "--seed " not in result.output  # the old name is hidden


def test_an_unknown_config_name_lists_the_built_in_ones(tmp_path):
    result = CliRunner().invoke(app, ["train", "--config", "sac", "--out", str(tmp_path / "r")])
    assert result.exit_code == 1
    from sb3_robosoccer.training.config import builtin_train_configs

    names = builtin_train_configs()
    assert {"default", "paper", "ppo", "ppo_scale", "reinforce_scale", "multi", "team"} <= set(names)
    assert f"'sac' is no built-in config ({', '.join(names)})" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
