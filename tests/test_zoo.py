"""rl-zoo3: the shipped hyperparameters, a tiny training through rl-zoo3, and its model evaluated."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pandas as pd
import yaml
from typer.testing import CliRunner

import sb3_robosoccer  # noqa: F401  (registers the ids)
from sb3_robosoccer.cli.app import app
from sb3_robosoccer.envs.robosoccer_env import ENV_IDS

ROOT = Path(__file__).resolve().parents[1]
PPO_YML = ROOT / "configs" / "zoo" / "ppo.yml"


def test_zoo_hyperparameters_are_keyed_by_our_ids_and_normalize():
    table = yaml.safe_load(PPO_YML.read_text())
    assert set(table) == set(ENV_IDS)
    for env_id, params in table.items():
        assert gym.spec(env_id).max_episode_steps == 200
        assert params["normalize"] is True and params["policy"] == "MlpPolicy"
        assert params["n_timesteps"] > 0


def test_a_tiny_rl_zoo3_training_and_its_evaluation(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "RoboSoccer-v0",
        "--gym-packages", "sb3_robosoccer", "--conf-file", str(PPO_YML), "-n", "64", "-f", str(tmp_path),
        "--seed", "0", "--eval-freq", "-1", "--vec-env", "dummy",
        "--hyperparams", "n_envs:2", "n_steps:16", "batch_size:16", "n_epochs:1",
    ]  # fmt: skip
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    run = tmp_path / "ppo" / "RoboSoccer-v0_1"
    model = run / "RoboSoccer-v0.zip"
    assert model.is_file() and (run / "RoboSoccer-v0" / "vecnormalize.pkl").is_file()
    out = tmp_path / "eval"
    result = CliRunner().invoke(
        app,
        ["eval", "--domain", "simple", "--model", str(model), "--seeds", "10", "--problems", "2",
         "--out", str(out), "--no-progress"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "observations normalized with" in result.output
    episodes = pd.read_csv(out / "episodes.csv")
    assert len(episodes) == 2 and (episodes.policy == "PPO").all()
