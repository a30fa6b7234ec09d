"""robosoccer quality: models against the quality targets, paired with the straight line."""

from __future__ import annotations

import shutil

import pandas as pd
import pytest
from conftest import MLP_MODEL
from typer.testing import CliRunner

from sb3_robosoccer.cli import app
from sb3_robosoccer.evaluation.results import paired_differences
from sb3_robosoccer.experiments.quality import model_label

runner = CliRunner()


def test_rows_pair_every_model_with_the_baseline_and_the_first(tmp_path):
    first, second = tmp_path / "first" / "model.zip", tmp_path / "mlp" / "model.zip"
    for path in (first, second):
        path.parent.mkdir()
        shutil.copyfile(MLP_MODEL, path)
    out = tmp_path / "q" / "quality.csv"
    args = ["quality", "--model", str(first), "--model", str(second), "--seeds", "0", "--problems", "2"]
    result = runner.invoke(app, [*args, "--domains", "simple,agile", "--with-mpc", "--out", str(out)])
    assert result.exit_code == 0, result.output
    rows = pd.read_csv(out)
    episodes = pd.read_csv(out.with_name("quality_episodes.csv"))
    assert rows[["domain", "policy"]].values.tolist() == [
        ["simple", "first"], ["simple", "mlp"], ["agile", "first"], ["agile", "mlp"]
    ]  # fmt: skip
    assert sorted(set(episodes.policy)) == ["baseline", "first", "mlp", "mpc"]
    assert set(episodes[episodes.policy == "mpc"].domain) == {"simple", "agile"}  # every domain
    assert (rows.seeds == 0).all() and (rows.problems == 2).all()
    for row in rows.itertuples():
        cell = episodes[episodes.domain == row.domain]
        diff = paired_differences(cell, row.policy, "baseline").score
        assert len(diff) == 2 and row.minus_baseline == pytest.approx(diff.mean(), abs=1e-6)
    simple, agile = rows[rows.domain == "simple"], rows[rows.domain == "agile"]
    assert simple.target_a_met.notna().all() and simple.target_b_met.isna().all()
    assert agile.target_a_met.isna().all() and agile.target_b_met.notna().all()
    for cell in (simple, agile):  # the share of the MPC's gain in every domain
        domain = cell.domain.iloc[0]
        mpc = episodes[(episodes.domain == domain) & (episodes.policy == "mpc")].score.mean()
        base = cell.baseline.iloc[0]
        assert cell.mpc.tolist() == pytest.approx([mpc, mpc], abs=1e-6)
        assert cell.mpc_gain_captured.tolist() == pytest.approx(
            list(cell.minus_baseline / (mpc - base)), abs=1e-5
        )
    assert rows.minus_first.isna().tolist() == [True, False, True, False]
    assert (rows.minus_first.dropna() == 0).all()  # the same weights: every episode tied


def test_the_labels_are_the_run_folders_or_the_file_names():
    assert model_label("default") == "default_model"
    assert model_label("runs/x/model.zip") == "x" and model_label("model.zip") == "model"
    assert model_label("tests/data/heading_dagger.zip") == "heading_dagger"
    assert model_label("m.zip") == "m"


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--model", "nope/model.zip"], 1, "error: nope/model.zip: no such model file"),
        (["--model", "default", "--domains", "nowhere"], 2, "nowhere"),
        (["--model", "default", "--seeds", "x"], 2, "expected comma-separated non-negative integers"),
        (["--model", "a/m.zip", "--model", "a/m.zip"], 1, "two models have the same label"),
        ([], 2, "Missing option '--model'"),
    ],
)
def test_bad_input_is_a_one_line_error_and_writes_nothing(tmp_path, args, code, message):
    out = tmp_path / "quality.csv"
    result = runner.invoke(
        app, ["quality", "--domains", "simple", "--problems", "1", *args, "--out", str(out)]
    )
    assert result.exit_code == code, result.output
    assert result.output.startswith("error: ") and len(result.output.strip().splitlines()) == 1
    assert message in result.output
    assert not out.exists()
