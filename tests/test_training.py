"""Training runs: configs, run folders, checkpoints, Ctrl-C and bit-exact resume, the CLI."""

from __future__ import annotations

import os
import re
import signal
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch as th
import yaml
from typer.testing import CliRunner

from sb3_robosoccer.cli.app import app
from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.training.build import build_env, build_model
from sb3_robosoccer.training.checkpoints import list_checkpoints
from sb3_robosoccer.training.config import (
    LinearDecay,
    builtin_train_config,
    load_train_config,
    parse_train_config,
)
from sb3_robosoccer.training.run import TrainingInterrupted, train

TINY = {
    "algorithm": "batch_mean_reinforce",
    "domain": "simple",
    "n_envs": 2,
    "training_steps": 12,
    "seed": 3,
    "checkpoint_every": 4,
    "log_interval": 2,
    "hyperparams": {"n_steps": 2, "learning_rate": 1e-3, "action_clipping": "radial"},
    "policy_kwargs": {"net_arch": {"pi": [16], "vf": []}},
}


def weights(path: Path) -> list[np.ndarray]:
    model = BatchMeanREINFORCE.load(path, device="cpu")
    return [p.detach().numpy().copy() for p in model.policy.parameters()]


def same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("name", ["paper", "default", "ppo", "dagger", "heading"])
def test_shipped_configs_load(name):
    config = load_train_config(builtin_train_config(name))
    assert config.total_timesteps == config.training_steps * config.n_steps * config.n_envs


def test_paper_config_is_the_paper_protocol():
    c = load_train_config(builtin_train_config("paper"))
    assert (c.algorithm, c.n_envs, c.training_steps, c.n_steps, c.total_timesteps) == (
        "batch_mean_reinforce",
        1,
        4000,
        1,
        4000,
    )
    h = c.hyperparams
    assert (h["n_action_samples"], h["gamma"], h["learning_rate"], h["advantage"]) == (
        8,
        0.99,
        0.008,
        "branch",
    )
    assert c.policy_kwargs["optimizer_kwargs"] == {"weight_decay": 0.0001}
    assert c.domain_config().name == "simple" and c.domain_config().observation.n_closest == 10


LIN, BADS = "lin_<number > 0>, got", ("lin_x", "lin_-1", "fast", "lin_inf")
BAD = [
    ({"algorithm": "dqn"}, "algorithm: unknown algorithm 'dqn'"),
    ({"lerning_rate": 1.0}, "lerning_rate: unknown key"),
    ({"hyperparams": {"learning_rate": 0}}, "hyperparams.learning_rate: must be a number > 0"),
    ({"hyperparams": {"learning_rate": -1e-3}}, "hyperparams.learning_rate: must be a number > 0"),
    ({"hyperparams": {"clip_range": 0.2}}, "hyperparams.clip_range: unknown for batch_mean_reinforce"),
    *[({"hyperparams": {"learning_rate": b}}, f"learning_rate: must be a number or {LIN}") for b in BADS],
    (
        {"hyperparams": {"learning_rate": "lin_1e-3", "advantage": "episode"}},
        "hyperparams.learning_rate: lin_ needs a known run length",
    ),
    ({"n_envs": 0}, "n_envs: must be >= 1"),
    ({"training_steps": "many"}, "training_steps: must be an integer"),
    ({"domain": "nowhere"}, "domain: unknown domain 'nowhere'"),
    ({"domain_overrides": {"n_agents": -2}}, "n_agents: must be >= 1"),
    ({"policy_kwargs": {"activation_fn": "gelu"}}, "policy_kwargs.activation_fn: must be one of"),
]


@pytest.mark.parametrize(("change", "message"), BAD, ids=[m for _, m in BAD])
def test_bad_configs_are_one_line_errors(change, message):
    with pytest.raises(ConfigError) as info:
        parse_train_config({**TINY, **change}, "run.yaml")
    assert message in str(info.value) and "\n" not in str(info.value)
    assert str(info.value).startswith("run.yaml")


def test_lin_learning_rate_decays_to_zero_over_the_run_and_is_saved(tmp_path):
    config = parse_train_config(
        {**TINY, "hyperparams": {**TINY["hyperparams"], "learning_rate": "lin_2e-3"}}, "t"
    )
    assert config.hyperparams["learning_rate"] == "lin_2e-3"  # the config keeps rl-zoo3's notation
    result = train(config, tmp_path / "run")
    progress = pd.read_csv(tmp_path / "run" / "progress.csv")["train/learning_rate"].dropna().to_numpy()
    steps = config.training_steps
    # the u-th update (1-based) runs at 2e-3 * (1 - u / steps): SB3 moves its progress after each rollout
    assert progress[0] == pytest.approx(2e-3 * (1 - 1 / steps)) and np.all(np.diff(progress) < 0)
    model = BatchMeanREINFORCE.load(result.model_path, device="cpu")
    assert model.lr_schedule(0.25) == pytest.approx(5e-4)
    assert LinearDecay(2e-3)(1.0) == 2e-3 and LinearDecay(2e-3)(0.0) == 0.0
    ppo = parse_train_config(
        {"algorithm": "ppo", "domain": "simple", "n_envs": 2, "hyperparams": {"clip_range": "lin_0.2"}}, "p"
    )
    assert build_model(ppo, build_env(ppo)).clip_range(0.5) == pytest.approx(0.1)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_train_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("algorithm: [ppo\n")
    with pytest.raises(ConfigError, match="invalid YAML"):
        load_train_config(bad)


def test_overrides(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    config = load_train_config(path, ["hyperparams.learning_rate=5e-4", "n_envs=3", "domain=large"])
    assert config.hyperparams["learning_rate"] == 5e-4 and config.n_envs == 3
    assert config.domain_config().name == "large"
    with pytest.raises(ConfigError, match="key=value"):
        load_train_config(path, ["n_envs"])


def test_run_folder_and_bit_exact_resume(tmp_path):
    config = parse_train_config(TINY, "tiny")
    full = train(config, tmp_path / "full")
    assert full.training_steps == 12 and full.num_timesteps == 12 * 2 * 2
    run = tmp_path / "full"
    assert {p.name for p in run.iterdir()} >= {"model.zip", "config.yaml", "progress.csv", "checkpoints"}
    assert any(p.name.startswith("events.out.tfevents") for p in run.iterdir())
    assert [s for s, _ in list_checkpoints(run)] == [0, 4, 8, 12]
    resolved = yaml.safe_load((run / "config.yaml").read_text())
    assert resolved["domain"]["n_obstacles"] == 10  # the domain is written out in full
    # A run stopped after step 4 and resumed ends at the same weights.
    part = tmp_path / "part"
    train(config, part)
    for p in [
        part / "model.zip",
        *part.glob("checkpoints/step_000008*"),
        *part.glob("checkpoints/step_000012*"),
    ]:
        p.unlink()
    resumed = train(None, part, resume=True)
    assert resumed.training_steps == 12
    assert same(weights(part / "model.zip"), weights(run / "model.zip"))
    assert not same(weights(part / "checkpoints/step_000004.zip"), weights(run / "model.zip"))


def test_ctrl_c_saves_a_checkpoint_and_resume_matches(tmp_path):
    config = parse_train_config({**TINY, "checkpoint_every": 100}, "tiny")
    reference = train(config, tmp_path / "ref")

    def interrupt(step, target, stats):
        if step == 5:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(TrainingInterrupted) as info:
        train(config, tmp_path / "run", progress=interrupt)
    assert info.value.checkpoint.name == "step_000005.zip"  # stopped at the next step boundary
    assert not (tmp_path / "run" / "model.zip").exists()
    train(None, tmp_path / "run", resume=True)
    assert same(weights(tmp_path / "run" / "model.zip"), weights(reference.model_path))


def test_finished_run_needs_force(tmp_path):
    config = parse_train_config({**TINY, "training_steps": 2}, "tiny")
    train(config, tmp_path)
    with pytest.raises(ConfigError, match="finished run.*--force"):
        train(config, tmp_path)
    before = (tmp_path / "model.zip").read_bytes()
    train(config, tmp_path, force=True)
    assert (tmp_path / "model.zip").read_bytes() != b"" and before != b""
    with pytest.raises(ConfigError, match="nothing to resume"):
        train(None, tmp_path / "empty", resume=True)


def test_ppo_config_trains(tmp_path):
    config = parse_train_config(
        {
            "algorithm": "ppo",
            "n_envs": 2,
            "training_steps": 2,
            "hyperparams": {"n_steps": 16, "batch_size": 32},
        },
        "ppo",
    )
    result = train(config, tmp_path)
    assert result.num_timesteps == 64 and result.model_path.exists()


def test_same_seed_same_weights(tmp_path):
    config = parse_train_config({**TINY, "training_steps": 5}, "tiny")
    a, b = train(config, tmp_path / "a"), train(config, tmp_path / "b")
    assert same(weights(a.model_path), weights(b.model_path))
    th.manual_seed(0)  # a different global state before the run changes nothing
    c = train(config, tmp_path / "c")
    assert same(weights(c.model_path), weights(a.model_path))


runner = CliRunner()


def test_cli_train_and_resume(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({**TINY, "training_steps": 4}))
    out = tmp_path / "run"
    result = runner.invoke(
        app, ["train", "--config", str(cfg), "--out", str(out), "--no-progress", "--seed", "4"]
    )
    assert result.exit_code == 0, result.output
    assert "trained 4 steps" in result.output
    assert yaml.safe_load((out / "config.yaml").read_text())["seed"] == 4
    again = runner.invoke(app, ["train", "--config", str(cfg), "--out", str(out), "--no-progress"])
    assert again.exit_code == 1 and again.output.startswith("error:") and "--force" in again.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--config", "nope.yaml"], "no such file"),
        (
            ["--config", "paper", "--set", "hyperparams.learning_rate=-1"],
            "learning_rate: must be a number > 0",
        ),
        (["--config", "paper", "--set", "algorithm=a3c"], "unknown algorithm 'a3c'"),
        (["--config", "paper", "--set", "optimiser=adam"], "optimiser: unknown key"),
        (["--resume", "/nonexistent/run"], "nothing to resume"),
    ],
)
def test_cli_train_errors(tmp_path, args, message):
    result = runner.invoke(app, ["train", *args, "--out", str(tmp_path / "x"), "--no-progress"])
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0]
    assert not (tmp_path / "x" / "model.zip").exists()


def test_cli_unknown_flag_is_a_usage_error():
    result = runner.invoke(app, ["train", "--learning-rate", "1"])
    assert result.exit_code == 2 and "No such option" in result.output


def test_wall_time_limit_ends_the_run_at_a_step_boundary(tmp_path):
    config = parse_train_config({**TINY, "training_steps": 10**6, "max_wall_time_s": 0.5}, "tiny")
    result = train(config, tmp_path)
    assert 1 <= result.training_steps < 10**6
    assert result.num_timesteps == result.training_steps * 2 * 2
    assert list_checkpoints(tmp_path)[-1][0] == result.training_steps


def test_the_model_records_its_observation_settings(tmp_path):
    config = parse_train_config(
        {
            **TINY,
            "training_steps": 1,
            "domain_overrides": {"observation": {"mode": "relative", "n_closest": 4}},
        },
        "tiny",
    )
    result = train(config, tmp_path)
    model = BatchMeanREINFORCE.load(result.model_path, device="cpu")
    assert model.robosoccer_observation == {"mode": "relative", "n_closest": 4}


def test_episode_mode_resume_is_bit_exact(tmp_path):
    episode = {
        **TINY, "training_steps": 3, "checkpoint_every": 1, "domain_overrides": {"horizon": 20},
        "hyperparams": {"advantage": "episode", "n_action_samples": 2, "action_clipping": "radial"},
    }  # fmt: skip
    config = parse_train_config(episode, "episode")
    full = train(config, tmp_path / "full")
    assert full.training_steps == 3
    part = tmp_path / "part"
    train(config, part)
    for p in [
        part / "model.zip",
        *part.glob("checkpoints/step_000002*"),
        *part.glob("checkpoints/step_000003*"),
    ]:
        p.unlink()
    train(None, part, resume=True)
    assert same(weights(part / "model.zip"), weights(full.model_path))


def test_same_weights_whatever_the_callers_thread_count(tmp_path):
    # The default 64x64 network: its orthogonal init depends on torch's thread count.
    config = parse_train_config({**TINY, "training_steps": 1, "policy_kwargs": {}}, "tiny")
    before = th.get_num_threads()
    try:
        th.set_num_threads(2)
        a = train(config, tmp_path / "a")
        th.set_num_threads(1)
        b = train(config, tmp_path / "b")
    finally:
        th.set_num_threads(before)
    assert same(weights(a.model_path), weights(b.model_path))


def test_an_unfinished_run_is_not_overwritten(tmp_path):
    config = parse_train_config({**TINY, "training_steps": 4}, "tiny")
    train(config, tmp_path)
    (tmp_path / "model.zip").unlink()
    with pytest.raises(ConfigError, match="unfinished run.*--resume"):
        train(config, tmp_path)


def test_seed_out_of_range_names_the_option_and_writes_nothing(tmp_path):
    out = tmp_path / "x"
    result = runner.invoke(app, ["train", "--seed", str(2**32), "--out", str(out), "--no-progress"])
    assert result.exit_code == 2 and "'--seed'" in result.output and "4294967295" in result.output
    assert len(result.output.strip().splitlines()) == 1 and not out.exists()
    result = runner.invoke(app, ["reproduce", "--training-seeds", f"10,{2**32}", "--out", str(out)])
    assert result.exit_code == 2 and "'--training-seeds': 4294967296 is out of range" in result.output
    assert not out.exists()
    with pytest.raises(ConfigError, match=r"run.yaml: seed: must be <= 4294967295"):
        parse_train_config({**TINY, "seed": 2**32}, "run.yaml")
    assert parse_train_config({**TINY, "seed": 2**32 - 1}, "run.yaml").seed == 2**32 - 1


def test_a_config_the_algorithm_rejects_leaves_no_config_behind(tmp_path):
    config = parse_train_config({**TINY, "hyperparams": {"n_steps": 0}}, "tiny")
    with pytest.raises(ConfigError, match="cannot build the batch_mean_reinforce model: n_steps"):
        train(config, tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_config_the_algorithm_rejects_is_one_line_with_the_progress_bar_on(tmp_path):
    """The bar starts with the first training step: a model that fails to build shows none."""
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({**TINY, "hyperparams": {"n_steps": 0}}))
    result = runner.invoke(app, ["train", "--config", str(cfg), "--out", str(tmp_path / "run")])
    assert result.exit_code == 1
    assert result.output.splitlines() == [result.output.strip()]
    assert result.output.startswith("error: cannot build the batch_mean_reinforce model: n_steps")
    assert not (tmp_path / "run").exists()


def test_a_bad_override_is_named_not_the_file(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump(TINY))
    for item, message in [
        ("bogus=1", "bogus: unknown key"),
        ("hyperparams.learning_rate=-1", "hyperparams.learning_rate: must be a number > 0"),
        ("domain_overrides.n_agents=-2", "n_agents: must be >= 1"),
        ("seed=4294967296", "seed: must be <= 4294967295"),
    ]:
        with pytest.raises(ConfigError) as info:
            load_train_config(cfg, [item])
        assert str(info.value).startswith(f"--set {item}: ") and message in str(info.value)
        assert str(cfg) not in str(info.value)
    # a bad key of the file itself still names the file, whatever else is overridden
    cfg.write_text(yaml.safe_dump({**TINY, "lerning_rate": 1}))
    with pytest.raises(ConfigError, match=rf"^{re.escape(str(cfg))}: lerning_rate: unknown key"):
        load_train_config(cfg, ["seed=4"])
    result = runner.invoke(app, ["train", "--config", "paper", "--set", "bogus=1", "--no-progress"])
    assert result.exit_code == 1 and result.output.startswith("error: --set bogus=1: bogus: unknown key")


@pytest.mark.parametrize("where", ["some_file", "some_file/sub"])
def test_train_out_on_a_file_is_one_line(tmp_path, where):
    (tmp_path / "some_file").write_text("keep")
    out = tmp_path / where
    result = runner.invoke(
        app, ["train", "--config", "paper", "--steps", "1", "--out", str(out), "--no-progress"]
    )
    assert result.exit_code == 1, result.output
    assert "is a file, not a folder" in result.output and len(result.output.strip().splitlines()) == 1
    assert (tmp_path / "some_file").read_text() == "keep"


def test_train_does_not_write_into_a_results_folder_without_force(tmp_path):
    (tmp_path / "episodes.csv").write_text("domain\nsimple\n")
    config = parse_train_config({**TINY, "training_steps": 1}, "tiny")
    with pytest.raises(ConfigError, match=r"not a training run's \(episodes.csv\).*--force"):
        train(config, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv"]
    result = runner.invoke(app, ["train", "--config", "paper", "--steps", "1", "--out", str(tmp_path)])
    assert result.exit_code == 1 and "episodes.csv" in result.output and "--force" in result.output
    train(config, tmp_path, force=True)  # beside them, and they are kept
    assert (tmp_path / "model.zip").exists() and (tmp_path / "episodes.csv").read_text() == "domain\nsimple\n"


def test_a_device_this_torch_lacks_is_an_error(monkeypatch, tmp_path):
    monkeypatch.setattr(th.cuda, "is_available", lambda: False)
    with pytest.raises(ConfigError, match=r"run.yaml: device: 'cuda', but this torch .* sees no CUDA device"):
        parse_train_config({**TINY, "device": "cuda"}, "run.yaml")
    with pytest.raises(ConfigError, match="device: not a torch device: 'gpu'"):
        parse_train_config({**TINY, "device": "gpu"}, "run.yaml")
    out = tmp_path / "run"
    result = runner.invoke(app, ["train", "--set", "device=cuda", "--out", str(out), "--no-progress"])
    assert result.exit_code == 1 and result.output.startswith("error: --set device=cuda: device: 'cuda'")
    assert not out.exists()
    # auto is recorded as the device it chose
    train(parse_train_config({**TINY, "training_steps": 1, "device": "auto"}, "tiny"), out)
    assert yaml.safe_load((out / "config.yaml").read_text())["device"] == "cpu"


def test_verbose_prints_sb3_log_tables(tmp_path):
    cfg = tmp_path / "tiny.yaml"
    cfg.write_text(yaml.safe_dump({**TINY, "training_steps": 2}))
    args = ["train", "--config", str(cfg), "--no-progress"]
    quiet = runner.invoke(app, [*args, "--out", str(tmp_path / "a")])
    loud = runner.invoke(app, [*args, "--out", str(tmp_path / "b"), "--verbose"])
    assert quiet.exit_code == loud.exit_code == 0, loud.output
    assert "train/" not in quiet.output and "total_timesteps" not in quiet.output
    assert "loss" in loud.output and "total_timesteps" in loud.output


def test_a_run_shorter_than_the_log_interval_still_logs_its_last_step(tmp_path):
    import pandas as pd
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    config = parse_train_config({**TINY, "training_steps": 2, "log_interval": 10}, "tiny")
    train(config, tmp_path)
    progress = pd.read_csv(tmp_path / "progress.csv")
    assert len(progress) == 1 and progress["time/total_timesteps"].iloc[-1] == 2 * 2 * 2
    assert np.isfinite(progress["train/loss"].iloc[-1])
    (events,) = tmp_path.glob("events.out.tfevents.*")
    accumulator = EventAccumulator(str(events))
    accumulator.Reload()
    assert "train/loss" in accumulator.Tags()["scalars"]
    # a longer run logs every log_interval steps and its last one, with the last update's loss
    config = parse_train_config({**TINY, "training_steps": 5, "log_interval": 2}, "tiny")
    train(config, tmp_path / "long")
    progress = pd.read_csv(tmp_path / "long" / "progress.csv")
    assert progress["time/total_timesteps"].tolist() == [8, 16, 20]


def test_a_config_can_train_one_policy_across_several_domains(tmp_path):
    from stable_baselines3 import PPO

    from sb3_robosoccer.envs.multi_vec_env import MultiDomainVecEnv
    from sb3_robosoccer.sim.domains import load_domain

    data = {
        "algorithm": "ppo",
        "domains": {"simple": 1, "agile": 2},
        "domain_overrides": {"observation": {"mode": "entities"}, "reward": {"mode": "score"}},
        "n_envs": 6,
        "training_steps": 2,
        "checkpoint_every": 1,
        "log_interval": 1,
        "hyperparams": {"n_steps": 8, "batch_size": 24, "n_epochs": 1},
        "policy_kwargs": {"features_extractor_class": "deepsets"},
    }
    config = parse_train_config(data, "multi.yaml")
    env = build_env(config)
    assert isinstance(env.venv, MultiDomainVecEnv)
    assert [p.num_envs for p in env.venv.parts] == [2, 4]  # 6 worlds by weight 1 : 2
    assert {c.entity_slots for c in env.venv.configs} == {load_domain("agile").n_entities}
    result = train(config, tmp_path / "run")
    model = PPO.load(result.model_path, device="cpu")
    assert model.robosoccer_observation == {
        "mode": "entities",
        "max_entities": load_domain("agile").n_entities,
    }
    with pytest.raises(ConfigError, match="domains.agile: must be a weight > 0"):
        parse_train_config({**data, "domains": {"simple": 1, "agile": 0}}, "multi.yaml")


def test_a_domain_of_several_takes_changes_of_its_own_after_the_shared_ones(tmp_path):
    from sb3_robosoccer.common.config import read_yaml
    from sb3_robosoccer.sim.domains import load_domain

    data = {
        "algorithm": "batch_mean_reinforce",
        "domains": {"agile": {"weight": 2, "overrides": {"reward": {"collision_penalty": 3}}}, "dynamic": 1},
        "domain_overrides": {
            "observation": {"mode": "entities"},
            "reward": {"mode": "score", "progress": "route"},
        },
        "n_envs": 6,
        "training_steps": 1,
        "checkpoint_every": 1,
        "log_interval": 1,
        "policy": "HeadingChoicePolicy",
        "hyperparams": {"move_candidates": "all", "n_steps": 2},
    }
    config = parse_train_config(data, "multi.yaml")
    (agile, w_agile), (dynamic, w_dynamic) = config.domain_configs()
    assert (w_agile, w_dynamic) == (2, 1)
    # the shared changes, then the domain's own, key by key within a section
    assert (agile.reward.mode, agile.reward.progress, agile.reward.collision_penalty) == (
        "score",
        "route",
        3.0,
    )
    assert (dynamic.reward.mode, dynamic.reward.progress, dynamic.reward.collision_penalty) == (
        "score",
        "route",
        1.0,
    )
    assert agile.reward.target_bonus == load_domain("agile").reward.target_bonus
    env = build_env(config)
    assert [p.num_envs for p in env.venv.parts] == [4, 2]
    assert env.venv.parts[0].config.reward.collision_penalty == 3.0
    train(config, tmp_path / "run")
    saved = read_yaml(tmp_path / "run" / "config.yaml")
    assert parse_train_config(saved, "config.yaml").domain_configs() == config.domain_configs()
    for domains, match in [
        ({"agile": {"weight": 0}}, r"domains\.agile\.weight: must be a weight > 0"),
        ({"agile": {"weigth": 2}}, r"domains\.agile\.weigth: unknown key \(expected weight, overrides\)"),
        ({"agile": {"overrides": 3}}, r"domains\.agile\.overrides: must be a mapping"),
        ({"agile": {"overrides": {"rewad": {}}}}, r"domains: .*rewad"),
    ]:
        with pytest.raises(ConfigError, match=match):
            parse_train_config({**data, "domains": domains}, "multi.yaml")
