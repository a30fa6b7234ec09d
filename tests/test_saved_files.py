"""Every model file in the repository loads and acts, and so do the pickles of earlier paths."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from sb3_robosoccer.agents import models
from sb3_robosoccer.training import LinearDecay

REPO = Path(__file__).resolve().parents[1]
MODEL_FILES = sorted(
    p for folder in ("sb3_robosoccer/data", "tests/data", "results") for p in (REPO / folder).rglob("*.zip")
)


def test_the_repository_has_model_files():
    names = {p.relative_to(REPO).as_posix() for p in MODEL_FILES}
    assert {"sb3_robosoccer/data/default_model.zip", "tests/data/mlp_relative_simple.zip"} <= names


@pytest.mark.parametrize("path", MODEL_FILES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_model_file_loads_and_predicts(path):
    model = models.load_model(path)
    obs = np.zeros((2, *model.observation_space.shape), dtype=np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (2, 2) and np.isfinite(actions).all()


def test_a_schedule_pickled_under_its_earlier_module_path_loads():
    # Run configs of earlier versions pickle ``sb3_robosoccer.training.LinearDecay``.
    data = pickle.dumps(LinearDecay(0.5), protocol=0)
    assert LinearDecay.__module__.encode() in data
    old = data.replace(LinearDecay.__module__.encode(), b"sb3_robosoccer.training")
    assert pickle.loads(old)(0.5) == LinearDecay(0.5)(0.5)


def test_the_readme_module_paths_are_the_listed_aliases():
    from sb3_robosoccer.domains import load_domain
    from sb3_robosoccer.observation import observe

    import sb3_robosoccer
    from sb3_robosoccer.sim import domains, observation

    assert load_domain is domains.load_domain and observe is observation.observe
    assert set(sb3_robosoccer.ALIASES) == {"sb3_robosoccer.domains", "sb3_robosoccer.observation"}
