"""The tracker of partially observed entities (sb3_robosoccer.sim.tracking)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_robosoccer.agents.adapters import model_tracker
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.observation import observation_bounds, observe
from sb3_robosoccer.sim.tracking import EntityTracker, parse_tracking, tracking_settings
from sb3_robosoccer.sim.world import World

OWN, SLOT = 13, 13
S = 2.0 / 9.0


def configs(**observation):
    """agile_partial in the entities mode, and the same world seen exactly."""
    partial = load_domain("agile_partial").replace(observation={"mode": "entities", **observation})
    exact = partial.replace(observation={"sensing_radius": None, "noise_std": 0.0, "dropout": 0.0})
    return partial, exact


def episode(steps=40, problems=4, seed=3, **observation):
    """(raw, exact) (steps, B * A, D) observations along one baseline rollout."""
    partial, exact = configs(**observation)
    world = World(partial)
    world.reset(seed, np.arange(problems))
    raw, truth = [], []
    for _ in range(steps):
        B, A = world.state.agent_radius.shape
        raw.append(observe(partial, world.state, world.entities()).reshape(B * A, -1))
        truth.append(observe(exact, world.state, world.entities()).reshape(B * A, -1))
        world.step(baseline_actions(world.state))
    return np.stack(raw), np.stack(truth)


def movers(row, columns=slice(0, 2)):
    """{radius: (dx, dy)} (or other ``columns``) of the opponents and teammates in a row."""
    slots = row[OWN:].reshape(-1, SLOT)
    keep = (slots[:, 12] > 0.5) & ((slots[:, 7] > 0.5) | (slots[:, 8] > 0.5))
    return {round(float(r), 5): xy for r, xy in zip(slots[keep, 4], slots[keep, columns], strict=True)}


def _targets(slots):
    """The filled target slots (current, next, other) of (S, 13) slots."""
    return slots[(slots[:, 12] > 0.5) & (slots[:, 9:12].max(1) > 0.5)]


def canonical(row):
    slots = row[OWN:].reshape(-1, SLOT)
    return slots[np.lexsort(slots.T[::-1])]


def test_gain_one_and_no_coasting_change_nothing_but_the_order():
    raw, _ = episode(steps=15)
    tracker = EntityTracker(gain=1.0, coast=0)
    for t, obs in enumerate(raw):
        out = tracker(obs, np.full(len(obs), t == 0))
        np.testing.assert_array_equal(out[:, :OWN], obs[:, :OWN])
        for a, b in zip(out, obs, strict=True):
            np.testing.assert_allclose(canonical(a), canonical(b), atol=1e-6)
            d = a[OWN:].reshape(-1, SLOT)[:, 2]
            assert np.all(np.diff(d[a[OWN:].reshape(-1, SLOT)[:, 12] > 0.5]) >= 0)  # closest first


def test_tracks_are_closer_to_the_truth_than_the_detections():
    raw, truth = episode(noise_std=0.05, dropout=0.0, sensing_radius=None)
    tracker = EntityTracker()
    err_raw, err_tracked = [], []
    for t, (obs, exact) in enumerate(zip(raw, truth, strict=True)):
        out = tracker(obs, np.full(len(obs), t == 0))
        if t < 10:
            continue
        for row_raw, row_out, row_exact in zip(obs, out, exact, strict=True):
            true, seen, tracked = movers(row_exact), movers(row_raw), movers(row_out)
            assert tracked.keys() == seen.keys()  # no dropout: one track per detection
            for r, xy in true.items():
                err_raw.append(np.hypot(*(seen[r] - xy)))
                err_tracked.append(np.hypot(*(tracked[r] - xy)))
    rms_raw, rms_tracked = np.sqrt(np.mean(np.square(err_raw))), np.sqrt(np.mean(np.square(err_tracked)))
    assert rms_raw == pytest.approx(0.05 * S * np.sqrt(2), rel=0.1)  # the configured noise
    assert rms_tracked < 0.5 * rms_raw


def test_an_entity_dropped_for_a_step_is_kept_near_where_it_is():
    raw, truth = episode(noise_std=0.0, dropout=0.3, sensing_radius=None)
    tracker = EntityTracker(gain=1.0, coast=3)  # no filtering: a detection is the truth
    coasted = 0
    for t, (obs, exact) in enumerate(zip(raw, truth, strict=True)):
        out = tracker(obs, np.full(len(obs), t == 0))
        for i, (row_raw, row_out, row_exact) in enumerate(zip(obs, out, exact, strict=True)):
            true, seen, tracked = movers(row_exact), movers(row_raw), movers(row_out)
            for r, xy in true.items():
                if r in seen:
                    np.testing.assert_allclose(tracked[r], xy, atol=1e-5)
                elif t > 0 and r in movers(raw[t - 1][i]):
                    # detected last step (exactly), not now: it moved on its last velocity,
                    # off the truth by the change of velocity over one step (0.1 s)
                    coasted += 1
                    last, now = movers(truth[t - 1][i], slice(5, 7))[r], movers(row_exact, slice(5, 7))[r]
                    np.testing.assert_allclose(tracked[r] - xy, (last - now) / 10.0, atol=1e-5)
    assert coasted > 50


def test_tracks_end_after_coast_steps_and_at_an_episode_start():
    raw, _ = episode(steps=2)
    tracker = EntityTracker(coast=1)
    first = tracker(raw[0])
    assert len(movers(first[0])) > 0
    no_movers = raw[1].copy()
    slots = no_movers[:, OWN:].reshape(len(no_movers), -1, SLOT)
    slots[(slots[..., 7] > 0.5) | (slots[..., 8] > 0.5)] = 0.0  # every opponent and teammate unseen
    assert len(movers(tracker(no_movers)[0])) > 0  # coasting, one step
    assert len(movers(tracker(no_movers)[0])) == 0  # the second: dropped
    tracker(raw[0])
    restarted = tracker(no_movers, np.ones(len(no_movers), dtype=bool))
    assert len(movers(restarted[0])) == 0


def test_settings_are_checked():
    assert parse_tracking("") == {"gain": 0.2, "coast": 3}
    assert parse_tracking("gain=0.5, coast=1") == {"gain": 0.5, "coast": 1}
    assert tracking_settings(None) is None
    for bad, message in [
        ("gain=0", "gain"),
        ("coast=1.5", "coast"),
        ("coast=-1", "coast"),
        ("speed=1", "unknown"),
        ("gain", "key=number"),
        ("gain=fast", "key=number"),
    ]:
        with pytest.raises(ValueError, match=message):
            parse_tracking(bad)
    with pytest.raises(ValueError, match="entities"):
        EntityTracker()(np.zeros((2, 44), dtype=np.float32))


def test_a_model_acts_with_its_tracker_only_where_observation_is_partial(tmp_path):
    from sb3_robosoccer.agents.models import load_default_model

    model = load_default_model()
    model.robosoccer_tracking = {"gain": 0.2, "coast": 3}
    model.save(tmp_path / "tracked.zip")
    model.robosoccer_tracking = None
    model.save(tmp_path / "plain.zip")
    tracked, config, _ = make_policy("model", tmp_path / "tracked.zip", "agile_partial")
    plain, _, _ = make_policy("model", tmp_path / "plain.zip", "agile_partial")
    assert tracked.tracker is not None and plain.tracker is None
    a = evaluate(tracked, config, seeds=[4], problems=3)
    b = evaluate(plain, config, seeds=[4], problems=3)
    assert not a["score"].equals(b["score"])
    again = evaluate(tracked, config, seeds=[4], problems=3)  # tracks restart with every episode
    assert a["score"].equals(again["score"])
    assert make_policy("model", tmp_path / "tracked.zip", "agile")[0].tracker is None
    paper = load_domain("agile_partial")
    with pytest.raises(ValueError, match="entities"):
        model_tracker(SimpleNamespace(robosoccer_tracking={}), paper)


def test_eval_names_a_model_file_with_broken_tracker_settings(tmp_path):
    from typer.testing import CliRunner

    from sb3_robosoccer.agents.models import load_default_model
    from sb3_robosoccer.cli.app import app

    model = load_default_model()
    model.robosoccer_tracking = {"gain": 5}
    model.save(tmp_path / "broken.zip")
    out = tmp_path / "eval"
    args = ["eval", "--model", str(tmp_path / "broken.zip"), "--domain", "agile_partial", "--problems", "2"]
    result = CliRunner().invoke(app, [*args, "--out", str(out), "--no-progress"])
    assert result.exit_code != 0
    assert "broken.zip: robosoccer_tracking: tracking gain must be a number in (0, 1], got 5" in result.output
    assert "Traceback" not in result.output and not out.exists()


def test_eval_says_when_the_model_sees_through_its_tracker(tmp_path):
    from typer.testing import CliRunner

    from sb3_robosoccer.cli.app import app

    def run(domain):
        args = ["eval", "--domain", domain, "--problems", "1", "--seeds", "4", "--no-progress"]
        return CliRunner().invoke(app, [*args, "--out", str(tmp_path / domain)])

    partial, full = run("agile_partial"), run("agile")
    assert partial.exit_code == 0 and full.exit_code == 0
    assert "default_model sees through its tracker" in partial.output
    assert "gain 0.2, coast 3" in partial.output
    assert "tracker" not in full.output


@settings(max_examples=12, deadline=None, derandomize=True, database=None)
@given(
    domain=st.sampled_from(["agile_partial", "crowd", "dynamic"]),
    seed=st.integers(0, 2**20),
    noise=st.sampled_from([0.0, 0.05, 0.2]),
    dropout=st.sampled_from([0.0, 0.1, 0.5]),
    radius=st.sampled_from([None, 1.5]),
    gain=st.sampled_from([0.1, 0.5, 1.0]),
    coast=st.integers(0, 4),
)
def test_tracked_observations_keep_the_layout(domain, seed, noise, dropout, radius, gain, coast):
    config = load_domain(domain).replace(
        observation={"mode": "entities", "noise_std": noise, "dropout": dropout, "sensing_radius": radius},
        horizon=12,
    )
    world = World(config)
    world.reset(seed, np.arange(2))
    tracker = EntityTracker(gain=gain, coast=coast)
    low, high = observation_bounds(config)
    for t in range(12):
        B, A = world.state.agent_radius.shape
        obs = observe(config, world.state, world.entities()).reshape(B * A, -1)
        out = tracker(obs, np.full(len(obs), t == 0))
        np.testing.assert_array_equal(out[:, :OWN], obs[:, :OWN])  # the agent's own: as observed
        for row_in, row_out in zip(obs, out, strict=True):
            s_in, s_out = row_in[OWN:].reshape(-1, SLOT), row_out[OWN:].reshape(-1, SLOT)
            np.testing.assert_array_equal(np.sort(_targets(s_in), 0), np.sort(_targets(s_out), 0))
            filled = s_out[:, 12] > 0.5
            assert filled.sum() >= s_in[:, 12].sum() or filled.all()  # coasted tracks add, never drop
            assert not filled[np.argmax(~filled) :].any() or filled.all()  # filled slots first
            assert np.all(np.diff(s_out[filled, 2]) >= -1e-6)  # closest first
            moving = filled & (s_out[:, 7:9].max(1) > 0.5)
            d = np.hypot(s_out[moving, 0], s_out[moving, 1])
            np.testing.assert_allclose(s_out[moving, 2], d, atol=1e-5)
            np.testing.assert_allclose(s_out[moving, 3], d - s_out[moving, 4] - row_out[3], atol=1e-5)
            if (~filled).any():  # padding as the sensor pads
                np.testing.assert_array_equal(
                    s_out[~filled], np.broadcast_to(s_in[~(s_in[:, 12] > 0.5)][0], s_out[~filled].shape)
                )
        assert np.isfinite(out).all() and (out >= low - 0.05).all() and (out <= high + 0.05).all()
        world.step(baseline_actions(world.state))
