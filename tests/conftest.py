"""Shared test helpers: hand-built worlds, planner rollouts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sb3_robosoccer.sim.domains import load_domain
from sb3_robosoccer.sim.world import World, WorldState


def rollout(policy, domain, problems, steps=10, seed=5) -> np.ndarray:
    """(steps, B, A, 2) the actions a state policy ``policy(obs, state)`` plays from the
    given problems of ``seed``, the world stepped with them."""
    world = World(domain)
    world.reset(seed, problems)
    out = []
    for _ in range(steps):
        actions = policy(None, world.state)
        out.append(actions)
        world.step(actions)
    return np.stack(out)


def build_state(
    agent_pos,
    target_pos,
    agent_radius=None,
    agent_speed=None,
    agent_targets=None,
    obstacle_pos=(),
    obstacle_radius=(),
    obstacle_chases=None,
    progress=None,
) -> WorldState:
    """A one-world state from plain lists (no batch axis)."""
    agent_pos = np.asarray(agent_pos, dtype=float).reshape(-1, 2)
    target_pos = np.asarray(target_pos, dtype=float).reshape(-1, 2)
    A, M = len(agent_pos), len(target_pos)
    obstacle_pos = np.asarray(obstacle_pos, dtype=float).reshape(-1, 2)
    O = len(obstacle_pos)
    agent_radius = np.full(A, 0.1) if agent_radius is None else np.asarray(agent_radius, float)
    agent_speed = np.full(A, 0.2) if agent_speed is None else np.asarray(agent_speed, float)
    if agent_targets is None:
        agent_targets = np.tile(np.arange(M), (A, 1))
    chases = np.full(O, -1) if obstacle_chases is None else np.asarray(obstacle_chases)
    progress = np.zeros(A, dtype=np.int64) if progress is None else np.asarray(progress)
    return WorldState(
        agent_pos=agent_pos[None],
        agent_radius=agent_radius[None],
        agent_speed=agent_speed[None],
        agent_targets=np.asarray(agent_targets, dtype=np.int64)[None],
        agent_progress=progress.astype(np.int64)[None],
        obstacle_pos=obstacle_pos[None],
        obstacle_radius=np.asarray(obstacle_radius, dtype=float).reshape(O)[None],
        obstacle_chases=chases.astype(np.int64)[None],
        target_pos=target_pos[None],
        t=np.zeros(1, dtype=np.int64),
        seed=np.zeros(1, dtype=np.int64),
        problem=np.zeros(1, dtype=np.int64),
    )


def world_with(state: WorldState, domain="simple", **changes) -> World:
    """A World of ``domain`` (with top-level changes) holding ``state``."""
    config = load_domain(domain)
    if changes:
        config = config.replace(**changes)
    world = World(config)
    world.set_state(state)
    return world


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


#: A trained BatchMeanREINFORCE MLP on the relative observation (tests/data/README.md).
MLP_MODEL = Path(__file__).parent / "data" / "mlp_relative_simple.zip"


def load_mlp_model():
    """The trained MLP of :data:`MLP_MODEL`, a BatchMeanREINFORCE model."""
    from sb3_robosoccer.reinforce import BatchMeanREINFORCE

    return BatchMeanREINFORCE.load(MLP_MODEL, device="cpu")
