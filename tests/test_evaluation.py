"""Decentralized team evaluation: metrics, the baseline, models on other domains."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.agents.adapters import ModelPolicy, domain_for_model
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.sim.domains import load_domain


def test_baseline_reaches_every_target_without_obstacles():
    domain = load_domain("large").replace(n_obstacles=0, horizon=1000)  # 10 targets each need time
    frame = evaluate(TargetToTargetPolicy(), domain, seeds=[10], problems=10)
    assert (frame.targets_reached == frame.targets_assigned).all()
    assert (frame.targets_assigned == 30).all()
    assert (frame.score == 10 * frame.targets_reached - frame.collisions).all()
    assert (frame.steps < 1000).all()


def test_columns_and_one_row_per_problem():
    frame = evaluate(TargetToTargetPolicy(), "dynamic", seeds=[10, 11], problems=3)
    assert len(frame) == 6 and frame.seed.tolist() == [10, 10, 10, 11, 11, 11]
    assert frame.problem.tolist() == [0, 1, 2, 0, 1, 2]
    assert (frame.collisions <= 3 * 200).all()


def test_a_model_runs_on_every_domain_with_its_observation_settings():
    domain = load_domain("simple").replace(observation={"mode": "relative"})
    model = BatchMeanREINFORCE("MlpPolicy", make_vec_env(domain, n_envs=1, seed=0), seed=0, device="cpu")
    model.robosoccer_observation = {"mode": "relative", "n_closest": 10}
    for name in ("simple", "large"):
        config = domain_for_model(name, model)
        assert config.observation.mode == "relative"
        frame = evaluate(ModelPolicy(model), config, seeds=[10], problems=2)
        assert np.isfinite(frame.decision_ms).all()
    del model.robosoccer_observation
    with pytest.raises(ValueError, match="observations have shape"):
        domain_for_model("large", model)


def test_zero_problems_is_an_error():
    with pytest.raises(ValueError, match="problems"):
        evaluate(TargetToTargetPolicy(), "simple", problems=0)


def test_metrics_of_a_hand_built_episode():
    # One agent (r 0.1, 0.2 m/step) drives straight from x = 1 to a target at x = 3
    # through an obstacle (r 0.2) at x = 2: after the moves it is at 1.2, 1.4, ...; it
    # overlaps the obstacle (gap < 0.3) at 1.8, 2.0 and 2.2, and reaches the target
    # (within 0.35) at 2.8, on step 9.
    from conftest import build_state

    from sb3_robosoccer.evaluation.runner import evaluate_state

    state = build_state([[1.0, 3.0]], [[3.0, 3.0]], obstacle_pos=[[2.0, 3.0]], obstacle_radius=[0.2])
    domain = load_domain("simple").replace(n_targets=1, n_obstacles=1)
    frame = evaluate_state(TargetToTargetPolicy(), domain, state)
    row = frame.iloc[0]
    assert (row.collisions, row.targets_reached, row.targets_assigned, row.steps) == (3, 1, 1, 9)
    assert row.score == 10 * 1 - 3 and not row.success
    assert row.path_length == pytest.approx(1.8)
    assert row.min_clearance == pytest.approx(-0.3)  # at x = 2.0: centres coincide


def test_chunks_give_the_same_episodes_and_one_progress_bar():
    calls = []
    whole = evaluate(TargetToTargetPolicy(), "dynamic", seeds=[10, 11], problems=5)
    chunked = evaluate(
        TargetToTargetPolicy(), "dynamic", seeds=[10, 11], problems=5, chunk_size=3,
        progress=lambda done, total: calls.append((done, total)),
    )  # fmt: skip
    cols = [c for c in whole.columns if c != "decision_ms"]
    pd.testing.assert_frame_equal(whole[cols], chunked[cols])
    dones = [d for d, _ in calls]
    assert {t for _, t in calls} == {4 * 200} and dones == sorted(dones) and dones[-1] == 4 * 200
    # one timing for the whole evaluation, whatever the chunks
    assert chunked.attrs["timing"]["policy_calls"] > whole.attrs["timing"]["policy_calls"]
    assert chunked.attrs["timing"]["agent_steps"] == whole.attrs["timing"]["agent_steps"]
    assert chunked.decision_ms.nunique() == 1


def test_chunked_trajectories_match():
    _, whole = evaluate(TargetToTargetPolicy(), "simple", seeds=[10], problems=3, trajectories=True)
    _, chunked = evaluate(
        TargetToTargetPolicy(), "simple", seeds=[10], problems=3, trajectories=True, chunk_size=2
    )
    pd.testing.assert_frame_equal(whole, chunked)


def test_results_that_cannot_fit_are_refused_before_running(monkeypatch):
    from sb3_robosoccer import evaluation

    calls = []
    with pytest.raises(ValueError, match=r"3,000,000,000 problems need about 1,800.0 GB"):
        evaluate(lambda obs, state: calls.append(1), "simple", seeds=[10, 11, 12], problems=10**9)
    assert calls == []
    monkeypatch.setattr(evaluation.runner, "available_memory", lambda: 10**9)  # 1 GB free
    evaluation.check_fits("simple", 10**6)  # 0.6 GB of results: fits
    with pytest.raises(ValueError, match="drop --trajectories"):
        evaluation.check_fits("simple", 1000, trajectories=True)
    monkeypatch.setattr(evaluation.runner, "available_memory", lambda: None)  # unknown: no check
    evaluation.check_fits("simple", 10**12)


def test_reports_are_the_library_half_of_eval_and_compare_baseline(tmp_path):
    """evaluation_report / comparison_report: the files, their tables and the rows the CLI prints."""
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.report import comparison_report, evaluation_report

    baseline = make_policy("baseline", None, "simple")
    report = evaluation_report(baseline, [10], 2, trajectories=True)
    assert report.files == ["episodes.csv", "summary.csv", "timing.csv", "trajectories.csv"]
    written = report.write(lambda name: tmp_path / "eval" / name)
    assert [p.name for p in written] == report.files and all(p.is_file() for p in written)
    assert report.columns() == ["metric", "mean", "std", "95% CI"]
    assert [row[0] for row in report.rows()] == list(report.summary[report.summary.seed.isna()].metric)

    # a policy beside the baseline on the same problems, paired
    paired = comparison_report(make_policy("greedy", None, "simple"), baseline, [10], 2)
    assert paired.files == ["episodes.csv", "paired.csv", "summary.csv", "timing.csv"]
    assert paired.columns() == ["metric", "greedy", "baseline", "difference (95% CI)", "better"]
    summary = paired.tables()["summary.csv"]
    assert set(summary.policy) == {"greedy", "baseline", "greedy - baseline"}
    score = next(row for row in paired.rows() if row[0] == "score")
    means = paired.summary[paired.summary.seed.isna() & (paired.summary.metric == "score")]
    assert score[1] == f"{means[means.policy == 'greedy']['mean'].iloc[0]:.3g}"
    assert score[4] in ("greedy", "baseline", "no clear difference")


def test_a_report_names_the_better_policy_only_where_the_interval_excludes_zero():
    import math

    import pandas as pd

    from sb3_robosoccer.evaluation.report import Report

    nan = math.nan
    summary = pd.DataFrame(
        [
            {"policy": p, "seed": nan, "metric": m, "mean": v, "std": 0.0, "ci95_low": v, "ci95_high": v}
            for p, m, v in [
                ("a", "score", 2.0),
                ("b", "score", 1.0),
                ("a", "collisions", 3.0),
                ("b", "collisions", 1.0),
                ("a", "steps", 5.0),
                ("b", "steps", 5.0),
            ]
        ]
    )
    differences = pd.DataFrame(
        [
            {
                "policy": "a - b",
                "seed": nan,
                "metric": "score",
                "mean": 1.0,
                "ci95_low": 0.5,
                "ci95_high": 1.5,
            },
            {
                "policy": "a - b",
                "seed": nan,
                "metric": "collisions",
                "mean": 2.0,
                "ci95_low": 1.0,
                "ci95_high": 3.0,
            },
            {
                "policy": "a - b",
                "seed": nan,
                "metric": "steps",
                "mean": 0.1,
                "ci95_low": -1.0,
                "ci95_high": 1.2,
            },
        ]
    )
    empty = pd.DataFrame()
    report = Report("a", empty, summary, empty, paired=empty, differences=differences, reference="b")
    better = {row[0]: row[4] for row in report.rows()}
    # more score is better, more collisions worse, and an interval around 0 says nothing
    assert better == {"score": "a", "collisions": "b", "steps": "no clear difference"}
    assert report.rows()[0][1:4] == ["2", "1", "1 (0.5 .. 1.5)"]
