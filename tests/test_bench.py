"""robosoccer bench: a tiny run writes its CSVs, plot and metadata; bad flags fail cleanly."""

from __future__ import annotations

import json

import pandas as pd
from typer.testing import CliRunner

from sb3_robosoccer.cli.app import app

runner = CliRunner()


def test_tiny_bench(tmp_path):
    args = [
        "bench",
        "--out",
        str(tmp_path),
        "--sections",
        "env",
        "--batch-sizes",
        "1,2",
        "--domains",
        "simple",
    ]
    result = runner.invoke(app, [*args, "--repeats", "1", "--work", "40"])
    assert result.exit_code == 0, result.output
    env = pd.read_csv(tmp_path / "bench_env.csv")
    assert env.n_envs.tolist() == [1, 2] and (env.speedup > 0).all()
    assert (tmp_path / "bench_env.png").stat().st_size > 0
    memory = pd.read_csv(tmp_path / "bench_memory.csv")
    assert memory.section.tolist() == ["env"] and (memory.peak_rss_mib > 10).all()
    meta = json.loads((tmp_path / "bench_meta.json").read_text())
    assert {"numpy", "torch", "machine", "command"} <= set(meta)


def test_bad_bench_flags(tmp_path):
    result = runner.invoke(app, ["bench", "--out", str(tmp_path), "--sections", "gpu"])
    assert result.exit_code == 2 and "unknown gpu" in result.output
    result = runner.invoke(app, ["bench", "--out", str(tmp_path), "--batch-sizes", "0,x"])
    assert result.exit_code == 2 and "positive integers" in result.output
    assert not (tmp_path / "bench_env.csv").exists()


def test_env_section_times_the_steady_state_with_resets(tmp_path):
    from sb3_robosoccer.experiments.bench import section_env

    (row,) = section_env([4], ["simple"], repeats=1, work=8)
    assert row["native_ms_per_step_with_resets"] > 0 and row["native_agent_steps_per_s_with_resets"] > 0


def test_planners_section_rows():
    from sb3_robosoccer.experiments.bench import section_planners

    policies = [("baseline", None), ("orca", None), ("rrtconnect", None)]
    rows = section_planners(1, domains=["simple"], problems=1, policies=policies)
    by = {r["policy"]: r for r in rows}
    assert set(by) == {"baseline", "orca", "rrtconnect"} or "note" in by.get("rrtconnect", {})
    for row in rows:
        if "note" not in row:
            assert row["decision_ms"] > 0 and 0 <= row["targets_reached"] <= row["targets_assigned"]
    if "planned_share" in by["rrtconnect"]:
        assert 0 <= by["rrtconnect"]["failed_share_of_plans"] <= 1
