"""Domain configs: the shipped files match SPEC.md and bad files fail with one line."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from sb3_robosoccer.sim.domains import DomainConfig, DomainError, domain_to_dict, load_domain

CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "domains"


@pytest.mark.parametrize(
    ("name", "agents", "targets", "obstacles", "motion"),
    [("simple", 1, 3, 10, "static"), ("dynamic", 3, 3, 10, "chase"), ("large", 3, 10, 10, "chase")],
)
def test_builtin_domains_follow_the_spec_table(name, agents, targets, obstacles, motion):
    d = load_domain(name)
    assert (d.name, d.n_agents, d.n_targets, d.n_obstacles, d.obstacle_motion) == (
        name,
        agents,
        targets,
        obstacles,
        motion,
    )
    assert (d.field.length, d.field.width, d.field.spawn_margin) == (9.0, 6.0, 0.3)
    assert d.agent_radius == (0.09, 0.15) and d.agent_speed == (0.15, 0.25)
    assert d.obstacle_radius == (0.2, 0.5) and d.target_radius == 0.25
    assert d.horizon == 200 and d.observation.n_closest == 10 and d.observation.mode == "paper"
    assert (d.reward.alpha, d.reward.beta1, d.reward.beta2) == (10.0, 1.0, 100.0)


def test_a_name_and_a_path_give_the_same_domain():
    assert load_domain("large") == load_domain(CONFIGS / "large.yaml")
    assert load_domain(str(CONFIGS / "large.yaml")) == load_domain("large")


def test_a_user_file_only_names_what_it_changes(tmp_path):
    path = tmp_path / "crowded.yaml"
    path.write_text("n_obstacles: 20\nobservation:\n  n_closest: 5\n")
    d = load_domain(path)
    assert d.name == "crowded" and d.n_obstacles == 20 and d.observation.n_closest == 5
    assert d.observation.mode == "paper" and d.n_agents == 1


def test_round_trip_through_yaml(tmp_path):
    path = tmp_path / "large_copy.yaml"
    path.write_text(yaml.safe_dump(domain_to_dict(load_domain("large"))))
    assert load_domain(path) == load_domain("large")


def test_replace_validates_and_merges_sections():
    d = load_domain("simple").replace(reward={"mode": "score"})
    assert d.reward.mode == "score" and d.reward.alpha == 10.0
    with pytest.raises(DomainError, match="n_agents"):
        load_domain("simple").replace(n_agents=0)


BAD = [
    ("n_agent: 2\n", "n_agent: unknown key"),
    ("reward:\n  gamma: 0.9\n", "reward.gamma: unknown key"),
    ("n_agents: two\n", "n_agents: must be an integer"),
    ("n_agents: 2.5\n", "n_agents: must be an integer"),
    ("n_agents: true\n", "n_agents: must be an integer"),
    ("target_radius: big\n", "target_radius: must be a number"),
    ("n_obstacles: -1\n", "n_obstacles: must be >= 0"),
    ("n_agents: 0\n", "n_agents: must be >= 1"),
    ("target_radius: -0.25\n", "target_radius: must be > 0"),
    ("obstacle_radius: [-0.2, 0.5]\n", "obstacle_radius: must be > 0"),
    ("agent_radius: []\n", "agent_radius: must be a range"),
    ("agent_radius: [0.1]\n", "agent_radius: must be a range"),
    ("agent_speed: [0.3, 0.1]\n", "agent_speed: range is inverted"),
    ("obstacle_motion: teleport\n", "obstacle_motion: must be one of static, chase"),
    ("observation:\n  mode: pixels\n", "observation.mode: must be one of paper, relative"),
    ("observation:\n  n_closest: 0\n", "observation.n_closest: must be >= 1"),
    ("reward:\n  progress: route\n", "reward.progress: only the score reward"),
    ("reward:\n  mode: score\n  progress: path\n", "reward.progress: must be one of target, route"),
    ("field: 9\n", "field: must be a mapping"),
    ("field:\n  spawn_margin: 4\n", "field.spawn_margin: leaves no room"),
    ("horizon: .nan\n", "horizon: must be an integer"),
    ("target_radius: .inf\n", "target_radius: must be finite"),
    ("- 1\n- 2\n", "(top level): must be a mapping"),
    ("n_agents: [1\n", "invalid YAML at line"),
    ("name: ../../etc/evil\n", "name: must be a plain name"),
    ("name: a/b\n", "name: must be a plain name"),
    ("name: ..\n", "name: must be a plain name"),
    ("name: 'two words'\n", "name: must be a plain name"),
    ("name: 7\n", "name: must be a non-empty string"),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=[m for _, m in BAD])
def test_invalid_domain_files_name_the_file_and_the_key(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(DomainError) as info:
        load_domain(path)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(str(path))
    assert message in text


def test_unknown_name_and_missing_file():
    with pytest.raises(DomainError, match="unknown domain 'huge'.*simple, dynamic, large"):
        load_domain("huge")
    with pytest.raises(DomainError, match="no such domain file"):
        load_domain("/nonexistent/domain.yaml")


def test_an_empty_file_is_the_default_domain(tmp_path):
    path = tmp_path / "empty.yaml"
    path.write_text("")
    assert load_domain(path) == DomainConfig(name="empty")


def test_a_name_from_the_file_stem_is_made_plain(tmp_path):
    path = tmp_path / "my domain.v2.yaml"
    path.write_text("n_obstacles: 3\n")
    assert load_domain(path).name == "my_domain_v2"
    assert load_domain(path).replace(n_obstacles=4).name == "my_domain_v2"
    with pytest.raises(DomainError, match="name: must be a plain name"):
        load_domain("simple").replace(name="../x")


def test_an_evil_name_never_reaches_an_output_path(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from sb3_robosoccer.cli.app import app

    monkeypatch.chdir(tmp_path)
    (tmp_path / "evil.yaml").write_text("name: ../../etc/evil\n")
    result = CliRunner().invoke(
        app, ["eval", "--domain", "evil.yaml", "--policy", "baseline", "--problems", "1"]
    )
    assert result.exit_code == 2 and "name: must be a plain name" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["evil.yaml"]
