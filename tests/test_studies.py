"""The study configs (studies/configs/) stay valid train configs as the package changes."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from sb3_robosoccer.training import (
    build_env,
    build_model,
    builtin_train_config,
    builtin_train_configs,
    load_train_config,
)

STUDIES = Path(__file__).resolve().parents[1] / "studies"
CONFIGS = sorted((STUDIES / "configs").glob("*.yaml"))


def test_there_are_study_configs():
    assert len(CONFIGS) >= 10


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_a_study_config_loads_and_builds_its_model(path):
    config = load_train_config(path)  # as written
    assert config.total_timesteps == config.training_steps * config.n_steps * config.n_envs
    assert config.domain_configs()
    small = load_train_config(path, ["n_envs=8"])  # enough worlds for every domain of the mix
    env = build_env(small)
    try:
        model = build_model(small, env)
        assert model.n_envs == 8
    finally:
        env.close()


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_a_study_config_is_no_copy_of_a_shipped_one(path):
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    for name in builtin_train_configs():
        shipped = yaml.safe_load(Path(builtin_train_config(name)).read_text(encoding="utf-8"))
        assert data != shipped, f"{path.name} is configs/train/{name}.yaml"
