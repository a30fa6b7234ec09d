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


def test_scaling_paired_compares_two_policies_per_cell():
    scaling_paired = _script("scaling_paired")
    episodes = pd.concat([_episodes().assign(domain=d) for d in ("a1", "a2")], ignore_index=True)
    episodes.loc[episodes.domain == "a2", "score"] -= 4.0 * (episodes.policy == "team")  # a2: no clear winner
    table = pd.DataFrame(
        [dict(domain=d, policy=p, agents=1, opponents=5, entities_per_agent=12, observation_slots=s)
         for d in ("a1", "a2") for p, s in (("team", 22), ("single", 10))]
    )  # fmt: skip
    out = scaling_paired.paired_cells(episodes, table, "team", "single")
    assert out.domain.tolist() == ["a1", "a2"] and (out.problems == 8).all()
    for row in out.itertuples():
        cell = episodes[episodes.domain == row.domain].set_index(["policy", "seed", "problem"]).score
        assert row.a_minus_b == pytest.approx((cell["team"] - cell["single"]).mean())
        assert row.ci95_low < row.a_minus_b < row.ci95_high
    assert out.a_better.tolist() == [True, False] and not out.b_better.any()
    assert out.slots_team.tolist() == [22, 22] and out.slots_single.tolist() == [10, 10]


def test_regenerate_embedded_refuses_an_unknown_step_before_running_anything():
    import subprocess

    script = SCRIPTS / "regenerate_embedded.sh"
    assert subprocess.run(["bash", "-n", str(script)], check=False).returncode == 0
    done = subprocess.run(["bash", str(script), "bench", "nope"], capture_output=True, text=True, check=False)
    assert done.returncode == 2
    assert "==" not in done.stdout  # the valid step before it did not start
    assert (
        done.stderr.strip()
        == "error: unknown step 'nope' (compare quality scaling headroom pursuit rounds bench tables)"
    )


def test_make_default_model_sums_the_wall_time_over_resumes():
    run_wall_time = _script("make_default_model").run_wall_time
    assert run_wall_time([12.0, 30.0, 41.5]) == 41.5  # one uninterrupted run
    assert run_wall_time([12.0, 30.0, 6.0, 20.0, 3.0]) == 53.0  # resumed twice


def test_learner_curves_share_the_mpc_gain_per_checkpoint(tmp_path, monkeypatch):
    curves = _script("learner_curves")
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    for step in (0, 50, 100):
        (run / "checkpoints" / f"step_{step:06d}.zip").write_bytes(b"")
        (run / "checkpoints" / f"step_{step:06d}.state.pkl").write_bytes(b"")
    pd.DataFrame({"time/iterations": [50, 100], "time/time_elapsed": [60.0, 150.0]}).to_csv(
        run / "progress.csv", index=False
    )
    means = {"baseline": 10.0, "mpc": 30.0}
    scores = {"step_000000": 10.0, "step_000050": 15.0, "step_000100": 25.0}
    monkeypatch.setattr(
        curves,
        "mean_score",
        lambda kind, model, *a: means[kind] if kind != "model" else scores[Path(model).stem],
    )
    table = curves.curves(run, ["agile"], [0], 3, every=2)
    assert list(table.step) == [0, 100] and list(table.minutes) == [0.0, 2.5]
    np.testing.assert_allclose(table.mpc_gain_captured, [0.0, 0.75])
    table.attrs.update(seeds=[0], problems=3)
    curves.plot(table, tmp_path / "curves.png")
    assert (tmp_path / "curves.png").stat().st_size > 0
