"""robosoccer model act: a copy of a heading model that acts with a shield or tracker."""

from __future__ import annotations

import pytest
import torch as th
from conftest import MLP_MODEL
from typer.testing import CliRunner

from sb3_robosoccer.agents.acting import act_with, parse_tracking_option
from sb3_robosoccer.agents.models import load_default_model, load_model
from sb3_robosoccer.cli import app

runner = CliRunner()


def act(*args: str):
    return runner.invoke(app, ["model", "act", *args])


def test_the_copy_loads_with_the_shield_and_the_weights_unchanged(tmp_path):
    out = tmp_path / "shielded" / "model.zip"
    result = act("default", "--shield", "0.05", "--out", str(out))
    assert result.exit_code == 0, result.output
    shielded, original = load_model(out), load_default_model()
    assert shielded.policy.shield == 0.05 and shielded.policy.shield_penalty is None
    assert shielded.policy_kwargs["shield"] == 0.05 and shielded.policy_kwargs["shield_penalty"] is None
    assert shielded.robosoccer_observation == original.robosoccer_observation
    assert shielded.robosoccer_tracking == original.robosoccer_tracking  # kept without --tracking
    for a, b in zip(shielded.policy.parameters(), original.policy.parameters(), strict=True):
        assert th.equal(a, b)
    assert f"wrote {out}: default, shield 0.05, penalty None" in result.output


def test_the_tracker_is_set_kept_or_removed(tmp_path):
    tracked, kept, plain = tmp_path / "tracked.zip", tmp_path / "kept.zip", tmp_path / "plain.zip"
    soft = ["--shield", "0", "--shield-penalty", "30"]
    assert act("default", *soft, "--tracking", "gain=0.5", "--out", str(tracked)).exit_code == 0
    model = load_model(tracked)
    assert model.robosoccer_tracking == {"gain": 0.5, "coast": 3}
    assert model.policy.shield == 0.0 and model.policy.shield_penalty == 30.0
    assert act(str(tracked), "--tracking", "", "--out", str(kept)).exit_code == 0
    model = load_model(kept)
    assert model.robosoccer_tracking == {"gain": 0.2, "coast": 3}  # the defaults
    assert model.policy.shield == 0.0 and model.policy.shield_penalty == 30.0  # kept without --shield
    assert act(str(kept), "--tracking", "off", "--out", str(plain)).exit_code == 0
    assert load_model(plain).robosoccer_tracking is None


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--tracking", "gain=2"], 2, "tracking gain must be a number in (0, 1], got 2.0"),
        (["--tracking", "gain"], 2, "tracking setting 'gain': expected key=number"),
        (["--shield-penalty", "3"], 1, "error: --shield-penalty goes with --shield"),
        ([], 1, "error: nothing to change: give --shield, --tracking or both"),
    ],
)
def test_bad_options_are_one_line_errors_and_write_nothing(tmp_path, args, code, message):
    out = tmp_path / "bad.zip"
    result = act("default", *args, "--out", str(out))
    assert result.exit_code == code, result.output
    assert message in result.output and len(result.output.strip().splitlines()) == 1
    assert result.output.startswith("error: ")
    assert not out.exists()


def test_a_missing_or_non_heading_model_is_a_one_line_error(tmp_path):
    out = tmp_path / "out.zip"
    missing = act(str(tmp_path / "nope.zip"), "--shield", "0", "--out", str(out))
    assert missing.exit_code == 1
    assert missing.output.strip() == f"error: {tmp_path / 'nope.zip'}: no such model file"
    mlp = act(str(MLP_MODEL), "--shield", "0", "--out", str(out))
    assert mlp.exit_code == 1 and len(mlp.output.strip().splitlines()) == 1
    assert "is not a HeadingChoicePolicy model" in mlp.output
    assert not out.exists()


def test_act_with_keeps_what_it_is_not_given():
    model = load_default_model()
    before = (model.policy.shield, model.policy.shield_penalty, model.robosoccer_tracking)
    act_with(model)
    assert (model.policy.shield, model.policy.shield_penalty, model.robosoccer_tracking) == before
    act_with(model, shield=0.1, tracking=None)
    assert (model.policy.shield, model.policy.shield_penalty, model.robosoccer_tracking) == (0.1, None, None)
    assert parse_tracking_option("off") is None and parse_tracking_option("coast=1")["coast"] == 1
