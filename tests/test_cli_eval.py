"""robosoccer eval and compare-baseline: CSV schema, atomic writes, pairing, errors."""

from __future__ import annotations

import csv
import json
import zipfile

import numpy as np
import pandas as pd
import pytest
from conftest import MLP_MODEL, load_mlp_model
from typer.testing import CliRunner

from sb3_robosoccer.agents.adapters import domain_for_model
from sb3_robosoccer.agents.models import default_model_info, default_model_path, load_default_model
from sb3_robosoccer.cli.app import app
from sb3_robosoccer.evaluation.results import paired_differences, summarize, t_quantile, write_csv
from sb3_robosoccer.sim.observation import observation_bounds

runner = CliRunner()
EPISODE_COLUMNS = [
    "domain",
    "seed",
    "problem",
    "policy",
    "model_file",
    "model_sha256",
    "n_agents",
    "n_targets",
    "n_obstacles",
    "obstacle_motion",
    "observation_mode",
    "observation_n_closest",
    "observation_max_entities",
    "observation_sensing_radius",
    "observation_noise_std",
    "observation_dropout",
    "collisions",
    "targets_reached",
    "targets_assigned",
    "score",
    "success",
    "steps",
    "path_length",
    "min_clearance",
]


def run(*args):
    return runner.invoke(app, [*args, "--no-progress"])


def test_embedded_model_loads_and_fits_the_current_observation():
    model = load_default_model()
    info = default_model_info()
    assert info["observation"] == model.robosoccer_observation
    for name in ("simple", "dynamic", "large"):
        config = domain_for_model(name, model, entity_slots="model")
        low, high = observation_bounds(config)
        np.testing.assert_array_equal(model.observation_space.low, low)
        np.testing.assert_array_equal(model.observation_space.high, high)
    assert info["sha256"] == __import__("hashlib").sha256(default_model_path().read_bytes()).hexdigest()
    assert info["command"].startswith("robosoccer train --config ")
    assert info["algorithm"] == type(model).__name__ and info["policy"] == type(model.policy).__name__
    # Saved without the run's last rollout state, which made the file 16 times larger.
    with zipfile.ZipFile(default_model_path()) as archive:
        saved = json.loads(archive.read("data"))
    assert {"_last_obs", "_last_episode_starts"}.isdisjoint(saved)


def test_eval_writes_spreadsheet_csv(tmp_path):
    out = tmp_path / "ev"
    result = run("eval", "--domain", "dynamic", "--seeds", "10,11", "--problems", "3", "--out", str(out))
    assert result.exit_code == 0, result.output
    episodes = pd.read_csv(out / "episodes.csv")
    assert list(episodes.columns) == EPISODE_COLUMNS
    assert len(episodes) == 6 and set(episodes.seed) == {10, 11}
    assert (episodes.score == 10 * episodes.targets_reached - episodes.collisions).all()
    text = (out / "episodes.csv").read_text(encoding="utf-8")
    assert "e-0" not in text and "e+0" not in text  # plain decimals
    assert not text.startswith(",")  # no index column
    seen = domain_for_model("dynamic", load_default_model()).observation_layout()
    for key, value in seen.items():  # the embedded model's settings, its slots resolved for the domain
        assert (episodes[f"observation_{key}"] == value).all(), key
    assert seen["mode"] == default_model_info()["observation"]["mode"]
    assert (episodes.model_file == "sb3_robosoccer:data/default_model.zip").all()  # not a site-packages path
    assert (episodes.model_sha256 == default_model_info()["sha256"]).all()
    assert "decision_ms" not in episodes  # one batch-wide value: timing.csv has it, once
    summary = pd.read_csv(out / "summary.csv")
    # one type per column: seed is a number, empty in the rows over every seed together
    assert summary.seed.dtype.kind == "f" and summary.seed.isna().any()
    assert set(summary.seed.dropna()) == {10, 11} and len(summary[summary.seed == 10]) > 0
    assert (summary[summary.seed.isna()].n == 6).all()
    assert "decision_ms" not in set(summary.metric)
    with open(out / "summary.csv", newline="", encoding="utf-8") as f:
        seeds = {row["seed"] for row in csv.DictReader(f)}
    assert seeds == {"10", "11", ""}
    assert {"mean", "std", "ci95_low", "ci95_high", "n"} <= set(summary.columns)
    timing = pd.read_csv(out / "timing.csv")
    assert list(timing.columns) == [
        "domain", "policy", "problems", "policy_calls", "agent_steps", "policy_s",
        "decision_ms_per_agent_step",
    ]  # fmt: skip
    assert len(timing) == 1 and timing.problems[0] == 6 and timing.decision_ms_per_agent_step[0] > 0
    assert timing.agent_steps[0] >= timing.policy_calls[0] > 0
    assert "targets_reached" in result.output and "ms per agent-step" in result.output


def test_eval_refuses_to_overwrite_without_force(tmp_path):
    args = ["eval", "--domain", "simple", "--policy", "baseline", "--problems", "2", "--out", str(tmp_path)]
    assert run(*args).exit_code == 0
    before = (tmp_path / "episodes.csv").read_text()
    again = run(*args, "--seeds", "12")
    assert again.exit_code == 1 and "--force" in again.output
    assert (tmp_path / "episodes.csv").read_text() == before
    assert run(*args, "--seeds", "12", "--force").exit_code == 0
    assert (tmp_path / "episodes.csv").read_text() != before


def test_eval_trajectories(tmp_path):
    result = run(
        "eval", "--domain", "large", "--policy", "baseline", "--problems", "1", "--seeds", "10",
        "--trajectories", "--out", str(tmp_path),
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(tmp_path / "trajectories.csv")
    assert set(frame.entity) == {"agent", "obstacle", "target"}
    assert (frame[frame.entity == "target"].step == 0).all()
    start = frame[(frame.entity == "agent") & (frame.step == 0)]
    assert len(start) == 3 and start.radius.between(0.09, 0.15).all()


def test_compare_baseline_pairs_identical_problems(tmp_path):
    result = run(
        "compare-baseline", "--domain", "simple", "--seeds", "10", "--problems", "4", "--out", str(tmp_path)
    )
    assert result.exit_code == 0, result.output
    episodes = pd.read_csv(tmp_path / "episodes.csv")
    model = episodes[episodes.policy == "default_model"]
    base = episodes[episodes.policy == "baseline"]
    assert model[["seed", "problem"]].values.tolist() == base[["seed", "problem"]].values.tolist()
    paired = pd.read_csv(tmp_path / "paired.csv")
    assert len(paired) == 4
    np.testing.assert_allclose(paired.score.values, model.score.values - base.score.values)
    assert "better" in result.output and "baseline" in result.output


def test_summary_and_paired_statistics():
    frame = pd.DataFrame(
        {
            "domain": "d",
            "policy": "p",
            "seed": [1, 1, 2, 2],
            "problem": [0, 1, 0, 1],
            "score": [1.0, 3.0, 5.0, 7.0],
        }
    )
    s = summarize(frame, ["score"])
    assert str(s.seed.dtype) == "Int64" and s.seed.tolist()[:2] == [1, 2]
    pooled = s[s.seed.isna()].iloc[0]
    assert pooled["mean"] == 4.0 and pooled["n"] == 4
    half = t_quantile(3) * np.std([1, 3, 5, 7], ddof=1) / 2
    assert pooled["ci95_high"] == pytest.approx(4.0 + half)
    assert s[s.seed == 2].iloc[0]["mean"] == 6.0
    assert t_quantile(30) == pytest.approx(2.0423, abs=1e-3)
    other = frame.assign(policy="q", score=frame.score - 1)
    diff = paired_differences(pd.concat([frame, other]), "p", "q")
    assert (diff.score == 1.0).all()
    with pytest.raises(ValueError, match="same problems"):
        paired_differences(pd.concat([frame, other.iloc[:3]]), "p", "q")


def test_write_csv_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "x.csv"
    write_csv(pd.DataFrame({"a": [1]}), path)

    def broken(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pd.DataFrame, "to_csv", broken)
    with pytest.raises(KeyboardInterrupt):
        write_csv(pd.DataFrame({"a": [2]}), path)
    assert path.read_text() == "a\n1\n"
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["eval", "--domain", "nope"], "unknown domain"),
        (["eval", "--seeds", "10,x"], "comma-separated"),
        (["eval", "--seeds", "10,10"], "distinct"),
        (["eval", "--problems", "0"], "greater than or equal to 1"),
        (["eval", "--model", "missing.zip"], "no such model file"),
        (["eval", "--model", "CORRUPT"], "not a Stable-Baselines3 model file"),
        (["eval", "--model", "OTHER_N"], "observations have shape"),
        (["compare-baseline", "--model", "missing.zip"], "no such model file"),
        (
            ["eval", "--seeds", str(2**63)],
            "'--seeds' / '--problem-seeds': 9223372036854775808 is out of range",
        ),
        (
            ["compare-baseline", "--seeds", f"10,{2**64}"],
            "'--seeds' / '--problem-seeds': 18446744073709551616 is out",
        ),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, args, message):
    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(b"PK\x03\x04 this is not a zip")
    args = [str(corrupt) if a == "CORRUPT" else a for a in args]
    if "OTHER_N" in args:  # a model trained with another N
        from sb3_robosoccer import BatchMeanREINFORCE, make_vec_env
        from sb3_robosoccer.sim.domains import load_domain

        domain = load_domain("simple").replace(observation={"n_closest": 4})
        model = BatchMeanREINFORCE("MlpPolicy", make_vec_env(domain, 1, seed=0), device="cpu")
        model.save(tmp_path / "n4.zip")
        args = [str(tmp_path / "n4.zip") if a == "OTHER_N" else a for a in args]
    out = tmp_path / "out"
    result = run(*args, "--out", str(out))
    assert result.exit_code != 0
    assert message in result.output and "Traceback" not in result.output
    assert not out.exists() or not any(out.iterdir())


def test_model_file_info_is_json():
    info = json.loads(default_model_path().with_suffix(".json").read_text())
    assert info["algorithm"] == type(load_default_model()).__name__


def test_curves_on_tiny_runs(tmp_path):
    from sb3_robosoccer.training.config import parse_train_config
    from sb3_robosoccer.training.run import train

    tiny = {
        "n_envs": 2, "training_steps": 4, "checkpoint_every": 2,
        "hyperparams": {"n_steps": 2, "learning_rate": 1e-3, "action_clipping": "radial"},
    }  # fmt: skip
    for seed in (1, 2):
        train(parse_train_config({**tiny, "seed": seed}, "tiny"), tmp_path / f"run{seed}")
    out = tmp_path / "curves"
    args = ["curves", str(tmp_path / "run1"), str(tmp_path / "run2"), "--domains", "simple,large"]
    result = runner.invoke(app, [*args, "--seeds", "10", "--problems", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "curves.csv")
    assert sorted(table.training_step.unique()) == [0, 2, 4]
    assert set(table.policy) == {"trained", "baseline"} and set(table.domain) == {"simple", "large"}
    assert (out / "curves_simple.png").stat().st_size > 0 and (out / "curves_large.png").exists()
    bad = runner.invoke(app, ["curves", str(tmp_path), "--out", str(tmp_path / "c2")])
    assert bad.exit_code == 1 and "no checkpoints" in bad.output


def test_evaluate_rejects_seeds_beyond_int64():
    from sb3_robosoccer.evaluation.runner import evaluate
    from sb3_robosoccer.sim.baselines import TargetToTargetPolicy

    with pytest.raises(ValueError, match="out of range"):
        evaluate(TargetToTargetPolicy(), "simple", seeds=[2**63], problems=1)
    assert len(evaluate(TargetToTargetPolicy(), "simple", seeds=[2**63 - 1], problems=1)) == 1


@pytest.mark.parametrize("command", ["eval", "compare-baseline"])
def test_out_below_a_file_is_one_line(tmp_path, command):
    (tmp_path / "some_file").write_text("keep")
    out = tmp_path / "some_file" / "sub"
    result = run(command, "--domain", "simple", "--problems", "1", "--seeds", "10", "--out", str(out))
    assert result.exit_code == 1, result.output
    assert result.output.startswith("error: ") and "some_file is a file, not a folder" in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert (tmp_path / "some_file").read_text() == "keep"


def test_a_model_file_is_named_portably(tmp_path, monkeypatch):
    from sb3_robosoccer.agents.models import EMBEDDED_MODEL_NAME, portable_name

    monkeypatch.chdir(tmp_path)
    assert portable_name(None) == EMBEDDED_MODEL_NAME == portable_name(default_model_path())
    assert portable_name(tmp_path / "runs" / "a" / "model.zip") == "runs/a/model.zip"
    assert portable_name("runs/a/model.zip") == "runs/a/model.zip"
    (tmp_path / "m.zip").write_bytes(default_model_path().read_bytes())
    result = run("eval", "--domain", "simple", "--model", "m.zip", "--seeds", "10", "--problems", "1")
    assert result.exit_code == 0, result.output
    episodes = pd.read_csv(tmp_path / "results" / "eval" / "simple" / "episodes.csv")
    assert episodes.model_file.tolist() == ["m.zip"]
    assert episodes.model_sha256.tolist() == [default_model_info()["sha256"]]


def test_a_domain_asking_for_other_observations_than_the_models_is_an_error(tmp_path):
    model_args = ["--model", str(MLP_MODEL)]  # a model on the relative observation of the 10 closest
    for n in (3, 20):
        path = tmp_path / f"n{n}.yaml"
        path.write_text(f"n_obstacles: 10\nobservation: {{mode: relative, n_closest: {n}}}\n")
        out = tmp_path / f"out{n}"
        result = run(
            "eval", "--domain", str(path), *model_args, "--problems", "1", "--seeds", "10", "--out", str(out)
        )
        assert result.exit_code == 1, result.output
        assert f"n_closest {n}" in result.output and "n_closest 10" in result.output
        assert "mode relative" in result.output and not out.exists()
    model = load_mlp_model()
    path = tmp_path / "same.yaml"  # the model's own settings, or none: fine
    path.write_text("observation: {mode: relative, n_closest: 10}\n")
    assert domain_for_model(str(path), model).observation.n_closest == 10
    path.write_text("n_obstacles: 4\n")
    assert domain_for_model(str(path), model).observation.mode == "relative"
