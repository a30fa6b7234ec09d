"""The planners through the CLI: eval, compare-baseline and render, the flags that go with
them (--planning-ms, --planner-seed, --planner-option), and the error without the
classical extra."""

from __future__ import annotations

import sys

import pandas as pd
import pytest
from test_cli_eval import EPISODE_COLUMNS, run, runner

from sb3_robosoccer.cli.app import app
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.planners import MissingExtraError, make_planner


def test_eval_orca_writes_the_episodes_schema(tmp_path):
    out = tmp_path / "orca"
    result = run(
        "eval", "--domain", "simple", "--policy", "orca", "--seeds", "10", "--problems", "2", "-o", str(out)
    )
    assert result.exit_code == 0, result.output
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes.columns) == EPISODE_COLUMNS
    assert (episodes.policy == "orca").all()
    assert (pd.read_csv(out / "timing.csv").decision_ms_per_agent_step > 0).all()


def test_compare_baseline_takes_a_planner(tmp_path):
    out = tmp_path / "cmp"
    args = ["compare-baseline", "--domain", "simple", "--policy", "orca", "--seeds", "10", "--problems", "2"]
    result = run(*args, "-o", str(out))
    assert result.exit_code == 0, result.output
    paired = pd.read_csv(out / "paired.csv")
    assert len(paired) == 2
    assert set(pd.read_csv(out / "episodes.csv").policy) == {"orca", "baseline"}


@pytest.mark.parametrize(
    "args, message",
    [
        (["eval", "--policy", "orca", "--planning-ms", "5"], "--planning-ms goes with --policy rrtstar"),
        (["eval", "--policy", "baseline", "--planner-seed", "3"], "--planner-seed goes with"),
        (["eval", "--policy", "orca", "--model", "m.zip"], "--model goes with --policy model"),
        (["compare-baseline", "--policy", "baseline"], "the baseline is what the policy is compared with"),
        (["eval", "--policy", "orca", "--stochastic"], "--stochastic goes with"),
    ],
)
def test_flags_for_another_policy_are_one_line_errors(tmp_path, args, message):
    result = run(*args, "-o", str(tmp_path / "x"))
    assert result.exit_code == 1
    assert result.output.strip().splitlines() == [f"error: {result.output.strip()[7:]}"]
    assert message in result.output
    assert not (tmp_path / "x").exists()


@pytest.fixture
def without_ompl(monkeypatch):
    """As if the classical extra were not installed: importing ompl fails."""
    monkeypatch.setitem(sys.modules, "ompl", None)
    for name in [m for m in sys.modules if m == "sb3_robosoccer.planners.rrtstar"]:
        monkeypatch.delitem(sys.modules, name)


@pytest.mark.parametrize("planner", ["rrtstar", "rrtconnect"])
def test_rrt_without_the_extra_names_it(tmp_path, without_ompl, planner):
    with pytest.raises(MissingExtraError, match=r'pip install "sb3-robosoccer\[classical\]"'):
        make_planner(planner, "simple")
    out = tmp_path / "ev"
    result = run("eval", "--domain", "simple", "--policy", planner, "--problems", "1", "-o", str(out))
    assert result.exit_code == 1
    need = f"error: --policy {planner} needs OMPL, which is not installed: "
    assert result.output.strip() == need + 'pip install "sb3-robosoccer[classical]"'
    assert not out.exists()
    render = runner.invoke(app, ["render", "--policy", planner, "-o", str(tmp_path / "r.png")])
    assert render.exit_code == 1 and "classical" in render.output


@pytest.mark.parametrize("planner", ["orca", "mpc", "greedy"])
def test_orca_mpc_and_greedy_need_no_extra(without_ompl, planner):
    policy, _, files = make_policy(planner, None, "simple")
    assert policy.name == planner and files["model_file"] == ""


@pytest.mark.parametrize("policy", ["orca", "mpc", "rrtconnect"])
def test_render_drives_the_episode_with_a_planner(tmp_path, policy):
    if policy == "rrtconnect":
        pytest.importorskip("ompl")
    out = tmp_path / f"{policy}.png"
    result = runner.invoke(app, ["render", "--domain", "simple", "--policy", policy, "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.stat().st_size > 0 and policy in result.output


def test_rrtstar_eval_with_a_budget_and_seed(tmp_path):
    pytest.importorskip("ompl")
    out = tmp_path / "rrt"
    args = ["eval", "--domain", "simple", "--policy", "rrtstar", "--planning-ms", "2", "--planner-seed", "4"]
    result = run(*args, "--seeds", "10", "--problems", "1", "-o", str(out))
    assert result.exit_code == 0, result.output
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes.columns) == EPISODE_COLUMNS and episodes.policy.tolist() == ["rrtstar_2ms"]


def test_cli_eval_mpc_with_options(tmp_path):
    out = tmp_path / "mpc"
    args = ["eval", "--domain", "dynamic", "--policy", "mpc", "--seeds", "5", "--problems", "2"]
    opts = ["--planner-option", "candidates=6", "--planner-option", "horizon=6", "--planner-seed", "1"]
    result = run(*args, *opts, "-o", str(out))
    assert result.exit_code == 0, result.output
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes.columns) == EPISODE_COLUMNS and len(episodes) == 2
    assert (episodes.policy == "mpc").all()
    assert (pd.read_csv(out / "timing.csv").decision_ms_per_agent_step > 0).all()


BAD_OPTION = "error: Invalid value for '--planner-option': "


@pytest.mark.parametrize(
    "args, message, code",
    [
        (["--policy", "mpc", "--planner-option", "horizon=0"], BAD_OPTION + "horizon must be >= 1, got 0", 2),
        (["--policy", "mpc", "--planner-option", "depth=3"], BAD_OPTION + "unknown planner option", 2),
        (["--policy", "mpc", "--planner-option", "horizon=x"], BAD_OPTION + "planner option horizon='x'", 2),
        (["--policy", "mpc", "--planning-ms", "5"], "error: --planning-ms goes with --policy rrtstar", 1),
        (["--policy", "baseline", "--planner-option", "horizon=3"], "error: --planner-option goes with", 1),
    ],
)
def test_cli_bad_mpc_options_are_one_line_errors(tmp_path, args, message, code):
    result = run("eval", "--domain", "dynamic", *args, "--problems", "1", "-o", str(tmp_path / "x"))
    assert result.exit_code == code
    assert len(result.output.strip().splitlines()) == 1 and result.output.startswith(message)
    assert (code == 2) == result.output.rstrip().endswith("(try 'robosoccer eval --help')")
    assert not (tmp_path / "x").exists()


def test_greedy_eval_takes_its_headings_option(tmp_path):
    out = tmp_path / "greedy"
    args = ["eval", "--domain", "agile", "--policy", "greedy", "--planner-option", "headings=8"]
    result = run(*args, "--seeds", "5", "--problems", "2", "-o", str(out))
    assert result.exit_code == 0, result.output
    assert (pd.read_csv(out / "episodes.csv").policy == "greedy").all()
    bad = run("eval", "--policy", "greedy", "--planner-option", "headings=0", "-o", str(tmp_path / "bad"))
    assert bad.exit_code == 2 and "headings must be >= 1, got 0" in bad.output
