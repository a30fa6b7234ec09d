"""Team training (``team: true``): the team VecEnv behind ``robosoccer train``, and resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from sb3_robosoccer.cli.app import app
from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.envs.team_vec_env import RoboSoccerTeamVecEnv
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.training.build import build_env
from sb3_robosoccer.training.config import load_train_config, parse_train_config
from sb3_robosoccer.training.run import train

TINY_TEAM = {
    "algorithm": "batch_mean_reinforce",
    "domain": "dynamic",
    "domain_overrides": {"observation": {"mode": "relative"}},
    "team": True,
    "n_envs": 2,
    "training_steps": 4,
    "seed": 3,
    "checkpoint_every": 2,
    "log_interval": 1,
    "hyperparams": {"n_steps": 3, "learning_rate": 1e-3, "action_clipping": "radial"},
    "policy_kwargs": {"net_arch": {"pi": [16], "vf": []}},
}


# The file in this checkout (an editable install elsewhere may resolve the package's
# configs to another checkout).
TEAM_YAML = Path(__file__).resolve().parents[1] / "configs" / "train" / "team.yaml"


def test_the_shipped_team_config_trains_every_agent_through_the_team_vec_env():
    config = load_train_config(TEAM_YAML)
    assert config.team and config.n_slots == 48
    assert config.total_timesteps == config.training_steps * config.n_steps * 48
    env = build_env(config.__class__(**{**vars(config), "n_envs": 2}))
    assert isinstance(env, RoboSoccerTeamVecEnv) and env.num_envs == 6


def test_team_run_trains_resumes_and_counts_slots(tmp_path):
    config = parse_train_config(TINY_TEAM, "tiny")
    result = train(config, tmp_path / "run")
    assert result.training_steps == 4 and result.num_timesteps == 4 * 3 * 6
    model = BatchMeanREINFORCE.load(result.model_path, device="cpu")
    assert model.robosoccer_observation == {"mode": "relative", "n_closest": 10}
    saved = yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())
    assert saved["team"] is True
    # interrupted after 2 steps (a checkpoint), resumed: the same weights
    half = parse_train_config({**TINY_TEAM, "training_steps": 2}, "half")
    train(half, tmp_path / "resumed")
    data = yaml.safe_load((tmp_path / "resumed" / "config.yaml").read_text())
    data["training_steps"] = 4
    (tmp_path / "resumed" / "config.yaml").write_text(yaml.safe_dump(data))
    (tmp_path / "resumed" / "model.zip").unlink()
    resumed = train(None, tmp_path / "resumed", resume=True)
    a = BatchMeanREINFORCE.load(resumed.model_path, device="cpu").policy.parameters()
    b = model.policy.parameters()
    assert all(np.array_equal(x.detach(), y.detach()) for x, y in zip(a, b, strict=True))


def test_cli_trains_a_team_config_and_rejects_a_bad_team_value(tmp_path):
    runner = CliRunner()
    path = tmp_path / "team.yaml"
    path.write_text(yaml.safe_dump(TINY_TEAM))
    result = runner.invoke(
        app, ["train", "--config", str(path), "--out", str(tmp_path / "r"), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "r" / "model.zip").is_file()
    bad = runner.invoke(
        app, ["train", "--config", str(path), "--set", "team=maybe", "--out", str(tmp_path / "b")]
    )
    assert bad.exit_code != 0 and "team" in bad.output and len(bad.output.strip().splitlines()) == 1


TINY_PURSUERS = {
    "algorithm": "ppo",
    "domain": "dynamic",
    "domain_overrides": {"obstacle_control": "external"},
    "team": "opponents",
    "partner_model": "default",
    "n_envs": 1,
    "training_steps": 2,
    "seed": 3,
    "hyperparams": {"n_steps": 8, "batch_size": 40, "n_epochs": 1},
    "policy_kwargs": {"net_arch": [16]},
}


def test_opponents_learn_against_the_default_model_and_are_evaluated_as_pursuers(tmp_path):
    from sb3_robosoccer.agents.opponents import state_policy
    from sb3_robosoccer.evaluation.runner import evaluate
    from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
    from sb3_robosoccer.sim.domains import load_domain

    config = parse_train_config(TINY_PURSUERS, "pursuers")
    assert config.n_slots == 10
    result = train(config, tmp_path / "pursuers")
    assert result.num_timesteps == 2 * 8 * 10
    domain = load_domain("dynamic").replace(obstacle_control="external")
    learned = state_policy(result.model_path, domain, "opponents")
    episodes = evaluate(TargetToTargetPolicy(), domain, seeds=(10,), problems=5, opponents=learned)
    assert len(episodes) == 5 and (episodes.targets_reached >= 0).all()
    with pytest.raises(ValueError, match="not an opponents' model"):
        state_policy("default", domain, "opponents")


def test_straight_line_pursuers_evaluate_like_the_builtin_chase():
    from sb3_robosoccer.evaluation.runner import evaluate
    from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
    from sb3_robosoccer.sim.domains import load_domain

    builtin = evaluate(TargetToTargetPolicy(), "dynamic", seeds=(10,), problems=30)
    external = evaluate(
        TargetToTargetPolicy(), load_domain("dynamic").replace(obstacle_control="external"), (10,), 30
    )
    for metric in ("targets_reached", "collisions", "steps"):
        np.testing.assert_array_equal(builtin[metric], external[metric])


def test_team_settings_are_checked():
    with pytest.raises(ConfigError, match="team: opponents learn only"):
        parse_train_config({**TINY_PURSUERS, "domain_overrides": {}}, "bad")
    with pytest.raises(ConfigError, match="partner_model"):
        parse_train_config({**TINY_TEAM, "partner_model": "x.zip"}, "bad")


def test_a_team_config_trains_every_agent_across_several_domains(tmp_path):
    from sb3_robosoccer.envs.multi_vec_env import MultiDomainVecEnv

    data = {
        **TINY_TEAM,
        "domains": {"simple": 1, "dynamic": 2},
        "n_envs": 3,
        "training_steps": 2,
        "domain_overrides": {"observation": {"mode": "entities"}},
        "policy": "HeadingChoicePolicy",
        "policy_kwargs": {"headings": 4, "net_arch": [8]},
        "hyperparams": {"n_steps": 2, "branch_horizon": 2, "branch_continuation": "baseline"},
    }
    config = parse_train_config(data, "teams")
    assert config.n_slots == 1 * 1 + 2 * 3  # one world of simple's one agent, two of dynamic's three
    env = build_env(config)
    assert isinstance(env, MultiDomainVecEnv) and env.team and env.num_envs == 7
    result = train(config, tmp_path / "run")
    assert result.num_timesteps == 2 * 2 * 7
    with pytest.raises(ConfigError, match="opponents learn in one domain"):
        parse_train_config({**data, "team": "opponents"}, "bad")
    with pytest.raises(ConfigError, match="partner_model: goes with one domain"):
        parse_train_config({**data, "partner_model": "x.zip"}, "bad")
