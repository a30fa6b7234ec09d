"""The result scripts' own arithmetic (scripts/*.py), on tiny hand-made episodes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _episodes() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for policy, shift in (("team", 2.0), ("single", 0.0)):
        for seed in (10, 11):
            for problem in range(4):
                collisions = float(rng.integers(0, 5))
                rows.append(
                    dict(domain="agile", seed=seed, problem=problem, policy=policy, targets_reached=3.0,
                         collisions=collisions, score=30.0 - collisions + shift * (1 + problem))
                )  # fmt: skip
    return pd.DataFrame(rows)


def test_team_results_pairs_over_every_seed():
    team_results = _script("team_results")
    episodes = _episodes()
    rows = pd.DataFrame(team_results._paired_rows(episodes, "team", "single", trained_on="agile"))
    assert sorted(rows.metric) == ["collisions", "score", "targets_reached"]
    score = rows[rows.metric == "score"].iloc[0]
    team = episodes[episodes.policy == "team"].set_index(["seed", "problem"]).score
    single = episodes[episodes.policy == "single"].set_index(["seed", "problem"]).score
    diff = team - single
    assert score["n"] == 8 and score["mean"] == pytest.approx(diff.mean())
    assert score["ci95_low"] < score["mean"] < score["ci95_high"] and score["better"] == "team"
    assert (rows.trained_on == "agile").all() and (rows.comparison == "team - single").all()
