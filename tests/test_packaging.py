"""Packaging: the console script, version, and every subpackage listed for the wheel."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import sb3_robosoccer
from sb3_robosoccer.cli import app

ROOT = Path(__file__).resolve().parents[1]


def test_version_and_help():
    runner = CliRunner()
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"robosoccer {sb3_robosoccer.__version__}"
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0 and "render" in result.output


def test_unknown_option_is_a_short_usage_error():
    result = CliRunner().invoke(app, ["--frobnicate"])
    assert result.exit_code == 2
    assert "No such option" in result.output
    assert "Traceback" not in result.output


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
