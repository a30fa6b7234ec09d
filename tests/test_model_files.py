"""Model files from elsewhere: what is run (PPO, VecNormalize statistics) and what is refused."""

from __future__ import annotations

import numpy as np
import pytest
from sb3_contrib import RecurrentPPO
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize
from typer.testing import CliRunner

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.agents.models import ModelFileError, load_model, vecnormalize_beside
from sb3_robosoccer.cli.app import app
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import World

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [*args, "--no-progress"])


def test_a_recurrent_ppo_model_is_refused_in_one_line(tmp_path):
    model = RecurrentPPO("MlpLstmPolicy", make_vec_env("simple", 1, seed=0), n_steps=8, batch_size=8)
    model.save(tmp_path / "rppo.zip")
    with pytest.raises(ModelFileError, match="RecurrentPPO model"):
        load_model(tmp_path / "rppo.zip")
    out = tmp_path / "out"
    result = run("eval", "--domain", "simple", "--model", str(tmp_path / "rppo.zip"), "--out", str(out))
    assert result.exit_code == 1 and "RecurrentPPO" in result.output and "not supported" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not out.exists()


@pytest.fixture(scope="module")
def normalized_ppo(tmp_path_factory):
    """A PPO trained behind VecNormalize, saved as rl-zoo3 saves it (stats in a subfolder)."""
    folder = tmp_path_factory.mktemp("zoo") / "RoboSoccer-v0_1"
    (folder / "RoboSoccer-v0").mkdir(parents=True)
    env = VecNormalize(make_vec_env("simple", 2, seed=0), norm_reward=True)
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0)
    model.learn(64)
    model.save(folder / "RoboSoccer-v0.zip")
    env.save(str(folder / "RoboSoccer-v0" / "vecnormalize.pkl"))
    return folder / "RoboSoccer-v0.zip", env


def test_vecnormalize_statistics_saved_with_a_model_are_applied(normalized_ppo):
    path, env = normalized_ppo
    assert vecnormalize_beside(path) == path.parent / "RoboSoccer-v0" / "vecnormalize.pkl"
    policy, config, files = make_policy("model", path, "simple")
    assert files["vecnormalize"].endswith("RoboSoccer-v0/vecnormalize.pkl")
    world = World(config)
    state = world.reset(10, np.arange(4))
    obs = observe(config, state, world.entities())  # (4, 1, D)
    model = load_model(path)
    expected, _ = model.predict(env.normalize_obs(obs.reshape(4, -1).astype(np.float32)), deterministic=True)
    raw, _ = model.predict(obs.reshape(4, -1).astype(np.float32), deterministic=True)
    got = policy(obs, state).reshape(4, 2)
    np.testing.assert_allclose(got, expected, atol=1e-5)
    assert not np.allclose(got, raw, atol=1e-3)  # raw observations would act otherwise


def test_vecnormalize_through_the_cli(normalized_ppo, tmp_path):
    path, _ = normalized_ppo
    args = ["eval", "--domain", "simple", "--model", str(path), "--seeds", "10", "--problems", "1"]
    result = run(*args, "--out", str(tmp_path / "a"))
    assert result.exit_code == 0, result.output
    assert "observations normalized with" in result.output and "vecnormalize.pkl" in result.output
    bad = tmp_path / "bad.pkl"
    bad.write_bytes(b"not a pickle")
    result = run(*args, "--vecnormalize", str(bad), "--out", str(tmp_path / "b"))
    assert result.exit_code == 1 and "not VecNormalize statistics" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not (tmp_path / "b").exists()
    result = run("eval", "--policy", "baseline", "--vecnormalize", str(bad), "--out", str(tmp_path / "c"))
    assert result.exit_code == 1 and "--vecnormalize goes with --model" in result.output
