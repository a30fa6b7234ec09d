"""The headroom table: the separation rule, the table and its rendering, a tiny real run."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sb3_robosoccer.experiments.headroom import (
    headroom_markdown,
    headroom_table,
    plot_headroom,
    run_headroom,
    separates,
)


@pytest.mark.parametrize(
    ("mpc", "baseline", "expected"),
    [
        (60.0, 50.0, True),  # +10 points, 20 % of 50
        (59.9, 50.0, False),  # short of 10 points
        (119.0, 100.0, False),  # +19 points but 19 % of 100
        (-30.0, -46.0, True),  # +16 points, 35 % of |-46|
        (-170.0, -179.0, False),  # the paper's large domain, as measured before
    ],
)
def test_separation_needs_ten_points_and_a_fifth(mpc, baseline, expected):
    assert separates(mpc, baseline) is expected


def synthetic() -> pd.DataFrame:
    rows = []
    for policy, scores in {"baseline": [10, 20, 30, 40], "mpc": [30, 35, 50, 60]}.items():
        for problem, score in enumerate(scores):
            rows.append(
                dict(domain="d", policy=policy, seed=0, problem=problem, score=score, collisions=1,
                     targets_reached=3, success=0, decision_ms=0.5, wall_s=1.0)
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_table_has_paired_differences_and_the_separation_flag(tmp_path):
    table = headroom_table(synthetic())
    mpc = table[table.policy == "mpc"].iloc[0]
    assert mpc.score == pytest.approx(43.75) and mpc.score_minus_baseline == pytest.approx(18.75)
    diffs = np.array([20, 15, 20, 20])  # paired: t-interval of the per-problem differences
    half = 3.182446 * diffs.std(ddof=1) / 2
    assert (mpc.diff_ci95_low, mpc.diff_ci95_high) == pytest.approx((18.75 - half, 18.75 + half), rel=1e-5)
    assert bool(mpc.separates) is True
    assert np.isnan(table[table.policy == "baseline"].iloc[0].separates)
    text = headroom_markdown(table)
    assert "| d | mpc (separates) | 43.8 ±" in text and text.count("\n") == 4
    assert plot_headroom(table, tmp_path / "h.png").stat().st_size > 0


def test_a_tiny_run_on_real_problems():
    episodes = run_headroom(["agile"], policies=("baseline", "orca"), seeds=(0,), problems=2, jobs=2)
    assert sorted(set(episodes.policy)) == ["baseline", "orca"] and len(episodes) == 4
    table = headroom_table(episodes)
    assert (table.problems == 2).all() and (table.decision_ms > 0).all()


def test_bench_headroom_section_writes_the_table_episodes_png_and_markdown(tmp_path):
    from typer.testing import CliRunner

    from sb3_robosoccer.cli.app import app

    args = ["bench", "--out", str(tmp_path), "--sections", "headroom", "--headroom-domains", "agile"]
    result = CliRunner().invoke(app, [*args, "--headroom-problems", "1"])
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "bench_headroom.csv")
    assert table.policy.tolist() == ["baseline", "orca", "rrtstar", "mpc", "model"]
    assert (table.problems == 3).all()  # one problem of each test seed
    episodes = pd.read_csv(tmp_path / "headroom_episodes.csv")
    assert sorted(set(episodes.seed)) == [10, 11, 12] and len(episodes) == 15
    assert "| agile | mpc (" in (tmp_path / "headroom.md").read_text()
    assert (tmp_path / "headroom.png").stat().st_size > 0
