"""Decentralized team evaluation: metrics, the baseline, models on other domains."""

from __future__ import annotations

import numpy as np
import pytest

from sb3_robosoccer import make_vec_env
from sb3_robosoccer.domains import load_domain
from sb3_robosoccer.evaluation import BaselinePolicy, ModelPolicy, domain_for_model, evaluate
from sb3_robosoccer.reinforce import BatchMeanREINFORCE


def test_baseline_reaches_every_target_without_obstacles():
    domain = load_domain("large").replace(n_obstacles=0, horizon=1000)  # 10 targets each need time
    frame = evaluate(BaselinePolicy(), domain, seeds=[10], problems=10)
    assert (frame.targets_reached == frame.targets_assigned).all()
    assert (frame.targets_assigned == 30).all()
    assert (frame.score == 10 * frame.targets_reached - frame.collisions).all()
    assert (frame.steps < 1000).all()


def test_columns_and_one_row_per_problem():
    frame = evaluate(BaselinePolicy(), "dynamic", seeds=[10, 11], problems=3)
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
        evaluate(BaselinePolicy(), "simple", problems=0)
