"""Train small, test big: the grid, the table and its files, determinism, the CLI."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from sb3_robosoccer.agents.adapters import any_entity_slots, domain_for_model
from sb3_robosoccer.agents.models import load_default_model
from sb3_robosoccer.cli.app import app
from sb3_robosoccer.evaluation.results import paired_differences
from sb3_robosoccer.experiments.scaling import (
    TABLE_COLUMNS,
    run_scaling,
    scaling_files,
    scaling_grid,
    scaling_policies,
    write_scaling,
)
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, load_domain


def embedded_layout(domain: str | DomainConfig = "crowd") -> tuple[str, int]:
    """The embedded model's observation mode and the slots it sees in ``domain``."""
    config = domain_for_model(domain, load_default_model())
    mode = config.observation.mode
    return mode, config.entity_slots if mode == "entities" else config.observation.n_closest


TINY = dict(agents=(1, 2), opponents=(5, 10), seeds=(10,), problems=2)


def test_grid_domains_change_only_the_counts_and_add_the_crowd():
    cells = scaling_grid("agile", agents=(2, 1), opponents=(10, 5))
    names = [c.domain.name for c in cells]
    assert names == ["agile_a1_o5", "agile_a1_o10", "agile_a2_o5", "agile_a2_o10", "crowd"]
    assert [c.in_grid for c in cells] == [True] * 4 + [False]
    base = load_domain("agile")
    a2o10 = cells[3].domain
    assert (a2o10.n_agents, a2o10.n_obstacles, a2o10.n_entities) == (2, 10, 10 + 1 + base.n_targets)
    assert a2o10.replace(name="agile", n_agents=3, n_obstacles=12) == base
    assert cells[-1].domain == load_domain("crowd") and not any(c.skipped for c in cells)


@pytest.mark.parametrize(
    ("agents", "opponents", "message"),
    [
        ((), (5,), "at least one"),
        ((0, 1), (5,), "positive"),
        ((1,), (5, 5), "distinct"),
        ((1.5,), (5,), "positive"),
        (range(1, 41), range(1, 31), "agents x opponents: 40 x 30 = 1,200 cells, more than the 1,000"),
    ],
)
def test_grid_refuses_bad_counts(agents, opponents, message):
    with pytest.raises(ValueError, match=message):
        scaling_grid("agile", agents=agents, opponents=opponents)


def test_grid_refuses_an_unknown_base():
    with pytest.raises(DomainError, match="unknown domain"):
        scaling_grid("nosuch")


def test_a_crowded_cell_is_skipped_with_the_reason(tmp_path):
    base = load_domain("agile").replace(name="tight", obstacle_radius=[1.8, 2.0])
    table, episodes = run_scaling(
        scaling_policies(["baseline"]), base, agents=(1,), opponents=(2, 40), extra=(), seeds=(0,), problems=2
    )
    assert table.status.tolist() == ["ok", "skipped"]
    skipped = table.iloc[1]
    assert "could not place" in skipped.reason and skipped.problems == 0 and np.isnan(skipped.score)
    assert set(episodes.domain) == {"tight_a1_o2"}
    write_scaling(table, episodes, tmp_path)
    assert (
        "| 1 | " in (tmp_path / "scaling.md").read_text()
        and "skipped" in (tmp_path / "scaling.md").read_text()
    )


@pytest.fixture(scope="module")
def tiny_run():
    return run_scaling(scaling_policies(["model", "orca"]), **TINY)


def test_table_columns_and_paired_differences(tiny_run):
    table, episodes = tiny_run
    assert list(table.columns) == list(TABLE_COLUMNS)
    assert table.policy.tolist() == ["baseline"] * 5 + ["default_model"] * 5 + ["orca"] * 5
    assert (table.problems == 2).all() and (table.status == "ok").all()
    crowd = table[table.domain == "crowd"]
    assert (crowd.agents == 5).all() and (crowd.opponents == 30).all() and (~crowd.in_grid).all()
    model = table[table.policy == "default_model"]
    cells = {c.domain.name: c.domain for c in scaling_grid("agile", TINY["agents"], TINY["opponents"])}
    for row in model.itertuples():  # what it sees in each cell: every entity there (any-slot policy)
        mode, slots = embedded_layout(cells[row.domain])
        assert row.observation_mode == mode and row.observation_slots == slots
    if any_entity_slots(load_default_model()):
        assert (model.observation_slots == model.entities_per_agent).all()
    assert table[table.policy == "baseline"].observation_slots.isna().all()
    assert table[table.policy == "baseline"].score_minus_baseline.isna().all()
    for row in table[table.policy != "baseline"].itertuples():
        cell = episodes[episodes.domain == row.domain]
        diff = paired_differences(cell, row.policy, "baseline")["score"]
        assert row.score_minus_baseline == pytest.approx(diff.mean())
        assert row.diff_ci95_low <= row.score_minus_baseline <= row.diff_ci95_high
        mine = cell[cell.policy == row.policy].score.mean()
        assert row.score_minus_baseline == pytest.approx(mine - cell[cell.policy == "baseline"].score.mean())
    # every policy ran on the same problems of a cell
    keys = episodes.groupby("policy")[["domain", "seed", "problem"]].apply(
        lambda g: sorted(map(tuple, g.values))
    )
    assert all(k == keys.iloc[0] for k in keys)


def test_files_are_written(tiny_run, tmp_path):
    table, episodes = tiny_run
    files = write_scaling(table, episodes, tmp_path, seeds=(10,), problems=2)
    specs = scaling_policies(["model", "orca"])
    assert sorted(files) == sorted(scaling_files(specs))
    for name in scaling_files(specs):
        assert (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "heatmap_orca.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not (tmp_path / "difference_baseline.png").exists()
    back = pd.read_csv(tmp_path / "scaling.csv")
    assert list(back.columns) == list(TABLE_COLUMNS) and len(back) == 15
    assert "crowd" in set(back.domain)
    mode, slots = embedded_layout()
    text = (tmp_path / "scaling.md").read_text()
    if any_entity_slots(load_default_model()):  # every entity of each cell: 10 to 44 here
        assert f"## default_model ({mode} observations, 10-{slots} slots: every entity)" in text
    else:
        assert f"## default_model ({mode} observations, {slots} slots)" in text


def test_results_do_not_depend_on_the_number_of_jobs(tiny_run):
    table, _ = tiny_run
    again, _ = run_scaling(scaling_policies(["model", "orca"]), **TINY, jobs=2)
    timing = ["decision_ms", "wall_s"]
    pd.testing.assert_frame_equal(table.drop(columns=timing), again.drop(columns=timing))


def test_policy_labels_are_unique_and_the_baseline_comes_first(tmp_path):
    specs = scaling_policies(["orca", "model", "baseline"], [tmp_path / "a.zip", tmp_path / "b" / "a.zip"])
    assert [s.label for s in specs] == ["baseline", "orca", "a", "a_2"]
    with pytest.raises(ValueError, match="go with the policy kind 'model'"):
        scaling_policies(["orca"], ["m.zip"])
    with pytest.raises(ValueError, match="must include the 'baseline'"):
        run_scaling(scaling_policies(["orca"])[1:], **TINY)


def test_an_entities_model_keeps_its_slots_on_a_bigger_cell(tmp_path):
    from stable_baselines3 import PPO

    from sb3_robosoccer import make_vec_env
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.policies import DeepSetsExtractor
    from sb3_robosoccer.sim.observation import observation_size

    small = load_domain("agile").replace(
        name="small", n_agents=1, n_obstacles=5, observation={"mode": "entities"}
    )
    assert small.entity_slots == 10  # 5 opponents + 5 targets
    policy_kwargs = dict(
        features_extractor_class=DeepSetsExtractor, features_extractor_kwargs=dict(features_dim=16)
    )
    model = PPO(
        "MlpPolicy", make_vec_env(small, n_envs=2, seed=0), policy_kwargs=policy_kwargs, seed=0, device="cpu"
    )
    model.robosoccer_observation = small.observation_layout()  # as robosoccer train records it
    model.save(tmp_path / "entities.zip")

    _, config, _ = make_policy(
        "model", tmp_path / "entities.zip", scaling_grid(agents=(2,), opponents=(10,))[0].domain
    )
    assert config.entity_slots == 10 and observation_size(config) == observation_size(small)
    table, _ = run_scaling(
        scaling_policies(["model"], [tmp_path / "entities.zip"]),
        agents=(2,),
        opponents=(10,),
        seeds=(10,),
        problems=2,
    )
    row = table[(table.policy == "entities") & (table.domain == "agile_a2_o10")].iloc[0]
    assert row.entities_per_agent == 16 and row.observation_slots == 10 and row.observation_mode == "entities"
    assert row.problems == 2 and np.isfinite(row.score)
    crowd = table[(table.policy == "entities") & (table.domain == "crowd")].iloc[0]
    assert crowd.entities_per_agent == 44 and crowd.observation_slots == 10


def run_cli(*args: str):
    return CliRunner().invoke(app, ["scaling", *args])


def test_cli_happy_path(tmp_path):
    out = tmp_path / "s"
    args = ["--agents", "1,2", "--opponents", "5", "--problems", "1", "--out", str(out), "--no-progress"]
    result = run_cli(*args, "--policy", "baseline", "--extra", "none")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(out / "scaling.csv")
    assert table.domain.tolist() == ["agile_a1_o5", "agile_a2_o5"] and (table.problems == 1).all()
    assert (out / "heatmap_baseline.png").exists() and (out / "scaling.md").exists()
    again = run_cli(*args, "--policy", "baseline", "--extra", "none")
    assert again.exit_code == 1 and "--force" in again.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--agents", ""], "expected comma-separated positive integers"),
        (["--agents", "1,x"], "expected comma-separated positive integers"),
        (["--opponents", "0,5"], "expected distinct positive integers"),
        (["--agents", "2,2"], "expected distinct positive integers"),
        (
            ["--agents", ",".join(map(str, range(1, 101))), "--opponents", "1,2,3,4,5,6,7,8,9,10,11"],
            "1,100 cells",
        ),
        (["--base", "nosuch"], "unknown domain 'nosuch'"),
        (["--extra", "nosuch"], "unknown domain 'nosuch'"),
        (["--problems", "0"], "--problems"),
        (["--policy", "orca", "--model", "m.zip"], "--model goes with --policy model"),
        (["--model", "/nonexistent/m.zip"], "no such model file"),
    ],
)
def test_cli_bad_inputs_are_one_line_errors(tmp_path, args, message):
    result = run_cli(*args, "--out", str(tmp_path / "bad"), "--no-progress")
    assert result.exit_code != 0
    assert message in result.output and len(result.output.strip().splitlines()) == 1, result.output
    assert not (tmp_path / "bad" / "scaling.csv").exists()


def test_a_cell_too_large_for_the_memory_is_skipped_with_the_reason():
    from sb3_robosoccer.experiments.scaling import scaling_grid

    cells = scaling_grid("agile", [1, 100000], [5], [], seeds=[10], problems=2)
    assert [c.domain.name for c in cells] == ["agile_a1_o5", "agile_a100000_o5"]
    assert cells[0].skipped == "" and (cells[1].domain.n_agents, cells[1].domain.n_obstacles) == (100000, 5)
    assert "GB of memory" in cells[1].skipped
