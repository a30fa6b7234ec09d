"""Adversarial rounds (``robosoccer train`` of a rounds config) and ``init_model``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import torch as th
import yaml
from typer.testing import CliRunner

from sb3_robosoccer.agents.models import load_default_model, load_model
from sb3_robosoccer.cli import app
from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.experiments.rounds import load_rounds_config, parse_rounds_config, run_rounds

ROUNDS_YAML = Path(__file__).resolve().parents[1] / "configs" / "train" / "rounds.yaml"

#: The shipped rounds config, shrunk to seconds: 2 rounds, one update per side, 2 problems.
TINY = [
    "rounds=2",
    "eval_seeds=[0]",
    "eval_problems=2",
    "pursuers.n_envs=2",
    "pursuers.training_steps=1",
    "pursuers.hyperparams.n_steps=8",
    "pursuers.hyperparams.batch_size=64",
    "pursuers.hyperparams.n_epochs=1",
    "planner.n_envs=2",
    "planner.training_steps=1",
    "planner.hyperparams.n_steps=2",
    "planner.hyperparams.n_epochs=1",
    "planner.hyperparams.batch_size=12",
]


def _tiny(tmp_path: Path) -> Path:
    from sb3_robosoccer.common.config import apply_overrides

    data = apply_overrides(yaml.safe_load(ROUNDS_YAML.read_text()), TINY)
    path = tmp_path / "tiny_rounds.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


def _weights_equal(a, b) -> bool:
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    return sa.keys() == sb.keys() and all(th.equal(sa[k], sb[k]) for k in sa)


def test_the_shipped_rounds_config_is_valid():
    config = load_rounds_config(ROUNDS_YAML)
    assert config.rounds >= 3 and config.eval_seeds == [10, 11, 12] and config.eval_problems == 100
    planner = config.side_config("planner", "p.zip", "default")
    assert planner.team is True and planner.partner_model == "p.zip" and planner.init_model == "default"
    pursuers = config.side_config("pursuers", "default", None)
    assert pursuers.team == "opponents" and pursuers.domain_config().obstacle_control == "external"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"planner": {"partner_model": "x.zip"}}, "planner.partner_model: set by the rounds"),
        ({"pursuers": {"domain": "simple"}}, "pursuers.domain: set by the rounds"),
        ({"domain_overrides": {}}, "domain_overrides: the rounds need external opponents"),
        ({"planner": {"domain_overrides": {"n_agents": 2}}}, "planner.domain_overrides.n_agents: both teams"),
        ({"eval_seeds": []}, "eval_seeds: must name at least one seed"),
        ({"eval_seeds": [-1]}, "eval_seeds[0]: must be in"),
        ({"rounds": 0}, "rounds: must be >= 1"),
        ({"planner": {"n_envs": 0}}, "planner: n_envs: must be >= 1"),
        ({"pursuers": {}}, "pursuers: must be a training config"),
    ],
)
def test_bad_rounds_configs_are_one_line_errors(change, message):
    data = yaml.safe_load(ROUNDS_YAML.read_text())
    for key, value in change.items():
        data[key] = {**data[key], **value} if isinstance(value, dict) and value and key in data else value
    with pytest.raises(ConfigError) as info:
        parse_rounds_config(data, "r.yaml")
    assert str(info.value).startswith("r.yaml: ") and message in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_init_model_starts_from_the_models_weights(tmp_path):
    result = CliRunner().invoke(
        app, ["train", "--config", str(_tiny(tmp_path)), "--out", str(tmp_path / "x"), "--seed", "1"]
    )
    assert result.exit_code == 1 and "--seed and --steps: a rounds config has two trainings" in result.output
    planner = yaml.safe_load(ROUNDS_YAML.read_text())["planner"]
    data = planner | {"domain": "agile", "n_envs": 2, "training_steps": 1, "init_model": "default"}
    data["hyperparams"] = planner["hyperparams"] | {"n_steps": 2, "n_epochs": 1, "batch_size": 4}
    from sb3_robosoccer.training.config import parse_train_config
    from sb3_robosoccer.training.run import train

    train(parse_train_config(data, "c.yaml"), tmp_path / "run")
    start = load_model(tmp_path / "run" / "checkpoints" / "step_000000.zip")
    assert _weights_equal(start, load_default_model())
    assert not _weights_equal(load_model(tmp_path / "run" / "model.zip"), start)  # and it trained from there


def test_an_init_model_that_does_not_fit_is_a_one_line_error(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text(
        yaml.safe_dump(
            {
                "algorithm": "batch_mean_reinforce",
                "domain": "agile",
                "domain_overrides": {"observation": {"mode": "entities", "max_entities": 22}},
                "policy": "HeadingChoicePolicy",
                "training_steps": 1,
                "hyperparams": {"n_steps": 2},
                "policy_kwargs": {"headings": 8},
                "init_model": "default",
            }
        )
    )
    runner = CliRunner()
    result = runner.invoke(app, ["train", "--config", str(config), "--out", str(tmp_path / "r")])
    assert result.exit_code == 1, result.output
    line = result.output.strip()
    assert line.startswith("error: init_model: default: its ") and "\n" not in line, line
    assert not (tmp_path / "r").exists()
    result = runner.invoke(
        app, ["train", "--config", str(config), "--out", str(tmp_path / "r"), "--set", "init_model=nope.zip"]
    )
    assert result.exit_code == 1 and "init_model: nope.zip: no such model file" in result.output


def test_rounds_train_evaluate_and_resume(tmp_path):
    config = load_rounds_config(_tiny(tmp_path))
    whole = run_rounds(config, tmp_path / "whole")
    table = pd.read_csv(whole["rounds.csv"])
    # round 0: the start and the straight line against straight pursuers; then 3 policies x 2 opponents
    assert len(table) == 2 + 2 * 6
    last = table[table["round"] == 2].set_index(["policy", "opponents"])
    assert set(last.index) == {
        (p, o) for p in ("planner", "planner_before", "straight_line") for o in ("learned", "straight")
    }
    assert last.loc[("straight_line", "learned")].isna().score_minus_straight_line
    assert last.loc[("planner", "learned")].notna().loss_to_learned
    episodes = pd.read_csv(whole["episodes.csv"])
    one = episodes[
        (episodes["round"] == 2) & (episodes.policy == "planner") & (episodes.opponents == "learned")
    ]
    straight = episodes[
        (episodes["round"] == 2) & (episodes.policy == "planner") & (episodes.opponents == "straight")
    ]
    loss = straight.score.to_numpy() - one.score.to_numpy()
    assert last.loc[("planner", "learned")].loss_to_learned == pytest.approx(loss.mean(), abs=1e-5)
    assert whole["rounds.png"].stat().st_size > 0
    # who played whom: round 2's pursuers against planner 1, planner 2 from planner 1
    runs = tmp_path / "whole" / "runs"
    pursuers2 = yaml.safe_load((runs / "round2_pursuers" / "config.yaml").read_text())
    planner2 = yaml.safe_load((runs / "round2_planner" / "config.yaml").read_text())
    assert pursuers2["partner_model"] == str(runs / "round1_planner" / "model.zip")
    assert planner2["partner_model"] == str(runs / "round2_pursuers" / "model.zip")
    assert planner2["init_model"] == str(runs / "round1_planner" / "model.zip")

    # Interrupted after round 1's planner, then resumed: the same numbers, round 1 kept.
    lines: list[str] = []

    def stop(line: str) -> None:
        lines.append(line)
        if line.startswith("round 2: pursuers"):
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_rounds(config, tmp_path / "cut", progress=stop)
    assert not (tmp_path / "cut" / "rounds.csv").exists()
    other = load_rounds_config(_tiny(tmp_path), ["eval_problems=3"])
    with pytest.raises(ConfigError, match="holds rounds of another config; pass --force"):
        run_rounds(other, tmp_path / "cut")
    lines.clear()
    resumed = run_rounds(None, tmp_path / "cut", resume=True, progress=lines.append)
    assert [line.split(":")[1].strip() for line in lines[:4]] == [
        "pursuers",
        "planner",
        "pursuers",
        "planner",
    ]
    assert all("kept" in line for line in lines[:3]) and "trained" in lines[3]
    pd.testing.assert_frame_equal(pd.read_csv(resumed["rounds.csv"]), table)

    # A finished folder is refused without --force.
    result = CliRunner().invoke(
        app, ["train", "--config", str(_tiny(tmp_path)), "--out", str(tmp_path / "whole")]
    )
    assert result.exit_code == 1 and "already holds results" in result.output
    result = CliRunner().invoke(app, ["train", "--resume", str(tmp_path / "whole")])
    assert result.exit_code == 1 and "already holds results (episodes.csv" in result.output
    result = CliRunner().invoke(app, ["train", "--resume", str(tmp_path / "cut"), "--set", "rounds=4"])
    assert result.exit_code == 1 and "--resume continues a run as configured" in result.output


def test_pursuers_continue_and_a_planner_starts_fresh_when_asked(tmp_path):
    changes = ["continue_pursuers=true", "continue_planner=false", "rounds=2"]
    config = load_rounds_config(_tiny(tmp_path), changes)
    run_rounds(config, tmp_path / "r")
    runs = tmp_path / "r" / "runs"
    pursuers2 = yaml.safe_load((runs / "round2_pursuers" / "config.yaml").read_text())
    planner1 = yaml.safe_load((runs / "round1_planner" / "config.yaml").read_text())
    assert pursuers2["init_model"] == str(runs / "round1_pursuers" / "model.zip")
    assert planner1["init_model"] is None and planner1["partner_model"] == str(
        runs / "round1_pursuers" / "model.zip"
    )
    start = load_model(runs / "round2_pursuers" / "checkpoints" / "step_000000.zip")
    assert _weights_equal(start, load_model(runs / "round1_pursuers" / "model.zip"))
    with pytest.raises(ConfigError, match="planner_start: nope.zip: no such model file"):
        run_rounds(load_rounds_config(_tiny(tmp_path), ["planner_start=nope.zip"]), tmp_path / "x")
    # what would fail only after the first pursuers trained is refused before
    misfit = load_rounds_config(_tiny(tmp_path), ["planner.policy_kwargs.headings=8"])
    with pytest.raises(ConfigError, match=r"^planner: init_model: default: its weights differ in choices"):
        run_rounds(misfit, tmp_path / "x")
    pursuers = str(runs / "round1_pursuers" / "model.zip")
    with pytest.raises(ConfigError, match=r"^planner_start: the model's observations have shape \(25,\)"):
        run_rounds(load_rounds_config(_tiny(tmp_path), [f"planner_start={pursuers}"]), tmp_path / "x")
    assert not (tmp_path / "x").exists()
