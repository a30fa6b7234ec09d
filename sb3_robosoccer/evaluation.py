"""Decentralized team evaluation: every agent of every problem runs the same policy.

All agents of all problems step together in one batched :class:`~sb3_robosoccer.World`;
each agent acts on its own observation, in which teammates still in play, opponents and
the targets other than its current one are obstacle entities (``SPEC.md``,
"Evaluation"). A policy is called once per step for the whole batch.

Metrics per problem (``SPEC.md``): ``collisions`` (agent-steps in collision while in
play), ``targets_reached``, ``score = 10 * targets_reached - collisions``, ``success``
(every target reached, no collision), ``steps`` (until every agent is done, or the
horizon), ``path_length`` (metres, all agents), ``min_clearance`` (metres, the smallest
gap to an obstacle or teammate while in play; negative in collision) and
``decision_ms`` (policy time per agent-step in play, milliseconds).

With ``trajectories=True``, :func:`evaluate` also returns the positions of every agent
and obstacle at every step (and of every target once), in long format: one row per
(problem, step, entity) with columns ``domain, seed, problem, step, entity`` (``agent``,
``obstacle`` or ``target``), ``index``, ``x``, ``y`` (metres), ``radius`` and, for agents,
``in_play``, ``current_target`` (-1 once done) and ``collided`` (in that step's move).
Step 0 is the start; targets appear at step 0 only, as they never move.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import pandas as pd
import torch as th

from sb3_robosoccer.baselines import baseline_actions
from sb3_robosoccer.domains import DomainConfig, load_domain
from sb3_robosoccer.observation import observation_size, observe
from sb3_robosoccer.world import World, WorldState, entity_distances

__all__ = [
    "POLICY_KINDS",
    "BaselinePolicy",
    "ModelPolicy",
    "StatePolicy",
    "TeamPolicy",
    "domain_for_model",
    "evaluate",
    "evaluate_state",
    "make_policy",
    "model_observation",
    "run_policies",
]


class TeamPolicy(Protocol):
    """Acts for every agent of every world: ``(obs (B, A, D), state) -> actions (B, A, 2)``."""

    name: str

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray: ...


class BaselinePolicy:
    """The straight-line target-to-target heuristic."""

    name = "baseline"

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        return baseline_actions(state)


class ModelPolicy:
    """An SB3 model (BatchMeanREINFORCE, PPO, ...) applied to every agent's observation.

    Deterministic actions of a model the fast path reproduces (an MLP policy on a flat
    ``Box``: :class:`~sb3_robosoccer.inference.FastPolicy`) are computed in numpy, the same
    actions as ``predict`` to float32 rounding, much faster; the fast copy of the weights
    is rebuilt when the model's parameters change (an optimizer step, ``set_parameters``).
    Other models, and stochastic actions, go through ``model.predict``.

    :param model: anything with SB3's ``predict(obs, deterministic=...)``
    :param deterministic: the mean action (default) or a sample
    """

    def __init__(self, model: Any, name: str = "model", deterministic: bool = True) -> None:
        from sb3_robosoccer.inference import FastPolicy

        self.model, self.name, self.deterministic = model, name, deterministic
        self._from_model = FastPolicy.from_model
        self.fast: Any = None  # the FastPolicy, or None: predict
        self._fast_version: tuple[Any, ...] | None = None
        self._params: list[Any] = []
        if deterministic:
            self._refresh()

    def _version(self) -> tuple[Any, ...]:
        """Changes when the weights change (torch's in-place version counters) or the policy
        object is replaced; reads the cached parameter list, so it costs about a microsecond."""
        policy = getattr(self.model, "policy", self.model)
        return (id(policy), getattr(self.model, "action_clipping", None), *(p._version for p in self._params))

    def _refresh(self) -> None:
        """Rebuild the fast path from the model's current weights (None: predict instead)."""
        try:
            self.fast = self._from_model(self.model)
        except ValueError:
            self.fast = None
        policy = getattr(self.model, "policy", self.model)
        params = getattr(policy, "parameters", None)
        self._params = list(params()) if callable(params) else []
        self._fast_version = self._version()

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        B, A, D = obs.shape
        if self.deterministic and self._fast_version is not None:
            if self._version() != self._fast_version:
                self._refresh()
            if self.fast is not None:
                return self.fast(obs.reshape(B * A, D)).astype(np.float64).reshape(B, A, 2)
        with th.no_grad():
            actions, _ = self.model.predict(obs.reshape(B * A, D), deterministic=self.deterministic)
        return np.asarray(actions, dtype=np.float64).reshape(B, A, 2)


class StatePolicy:
    """A team policy as ``act(state) -> actions`` (what :func:`record_episode` drives).

    :param policy: the team policy
    :param domain: the domain whose observations it reads
    """

    def __init__(self, policy: TeamPolicy, domain: str | DomainConfig) -> None:
        self.policy, self.config = policy, load_domain(domain)

    def act(self, state: WorldState) -> np.ndarray:
        obs = observe(self.config, state, entity_distances(self.config, state))
        return self.policy(obs, state)


def model_observation(model: Any) -> dict[str, Any] | None:
    """The observation settings a model of this project was trained with, if recorded."""
    return getattr(model, "robosoccer_observation", None)


def domain_for_model(domain: str | DomainConfig, model: Any) -> DomainConfig:
    """The domain, with the observation settings the model was trained with.

    :raises ValueError: the model's observation space does not fit the domain
    """
    config = load_domain(domain)
    recorded = model_observation(model)
    if recorded:
        config = config.replace(observation=recorded)
    shape = tuple(model.observation_space.shape)
    if shape != (observation_size(config),):
        raise ValueError(
            f"the model's observations have shape {shape}, but domain {config.name!r} gives "
            f"({observation_size(config)},) ({config.observation.mode} mode, N = "
            f"{config.observation.n_closest})"
        )
    return config


def evaluate(
    policy: TeamPolicy | Callable[[np.ndarray, WorldState], np.ndarray],
    domain: str | DomainConfig,
    seeds: Sequence[int] = (10, 11, 12),
    problems: int = 100,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
    opponents: Callable[[WorldState], np.ndarray] | None = None,
) -> pd.DataFrame | tuple[pd.DataFrame, pd.DataFrame]:
    """Run ``problems`` problems of every seed, all at once; one row per problem.

    :param trajectories: also return the long-format trajectories (module docstring)
    :param progress: called after every step with (step, horizon)
    :param opponents: external opponents' actions ``state -> (B, O, 2)`` (a domain with
        ``obstacle_control: external``; default: straight at their agents,
        :func:`~sb3_robosoccer.baselines.pursuit_actions`; :mod:`sb3_robosoccer.teams`)
    :return: columns ``domain, seed, problem, policy, n_agents, n_targets, n_obstacles,
        obstacle_motion, collisions, targets_reached, targets_assigned, score, success,
        steps, path_length, min_clearance, decision_ms``; with ``trajectories``, the pair
        (episodes, trajectories)
    """
    if problems < 1:
        raise ValueError(f"problems must be >= 1, got {problems}")
    config = load_domain(domain)
    seeds_arr = np.repeat(np.asarray(seeds, dtype=np.int64), problems)
    index = np.tile(np.arange(problems), len(seeds))
    world = World(config)
    world.reset(seeds_arr, index)
    return evaluate_state(policy, config, world.state, trajectories, progress, opponents)


def evaluate_state(
    policy: TeamPolicy | Callable[[np.ndarray, WorldState], np.ndarray],
    domain: str | DomainConfig,
    state: WorldState,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
    opponents: Callable[[WorldState], np.ndarray] | None = None,
) -> pd.DataFrame | tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`evaluate` from a given start state (a batch of problems, hand-built or not)."""
    config = load_domain(domain)
    if config.obstacle_control == "external" and opponents is None:
        from sb3_robosoccer.baselines import pursuit_actions

        opponents = pursuit_actions
    world = World(config)
    world.set_state(state)
    seeds_arr, index = world.state.seed, world.state.problem
    B, A = world.state.agent_radius.shape
    collisions = np.zeros(B, dtype=np.int64)
    path = np.zeros(B)
    clearance = np.full(B, np.inf)
    finished = np.full(B, config.horizon, dtype=np.int64)
    agent_steps = 0
    policy_time = 0.0
    record = _Recorder(world.state) if trajectories else None
    for t in range(config.horizon):
        state = world.state
        in_play = ~state.done
        if not in_play.any():
            break
        obs = observe(config, state, world.entities())
        start = time.perf_counter()
        actions = policy(obs, state)
        policy_time += time.perf_counter() - start
        agent_steps += int(in_play.sum())
        events = world.step(actions, obstacle_actions=None if opponents is None else opponents(state))
        collisions += events.collided.sum(axis=1)
        path += events.step_length.sum(axis=1)
        gaps = np.where(events.in_play, events.clearance, np.inf).min(axis=1)
        clearance = np.minimum(clearance, gaps)
        newly = events.terminated & (finished == config.horizon)
        finished[newly] = t + 1
        if record is not None:
            record.add(world.state, events.collided)
        if progress is not None:
            progress(t + 1, config.horizon)
    reached = world.state.agent_progress.sum(axis=1)
    assigned = A * config.n_targets
    episodes = pd.DataFrame(
        {
            "domain": config.name,
            "seed": seeds_arr,
            "problem": index,
            "policy": getattr(policy, "name", "policy"),
            "n_agents": A,
            "n_targets": config.n_targets,
            "n_obstacles": config.n_obstacles,
            "obstacle_motion": config.motion_label,
            "collisions": collisions,
            "targets_reached": reached,
            "targets_assigned": assigned,
            "score": 10 * reached - collisions,
            "success": (reached == assigned) & (collisions == 0),
            "steps": finished,
            "path_length": path,
            "min_clearance": np.where(np.isfinite(clearance), clearance, np.nan),
            "decision_ms": 1e3 * policy_time / max(agent_steps, 1),
        }
    )
    if record is None:
        return episodes
    return episodes, record.frame(config)


class _Recorder:
    """Positions of every step, turned into the long-format trajectory table at the end."""

    def __init__(self, state: WorldState) -> None:
        self.start = state.copy()
        self.agents = [state.agent_pos.copy()]
        self.obstacles = [state.obstacle_pos.copy()]
        self.current = [np.where(state.done, -1, state.current_target)]
        self.in_play = [~state.done]
        self.collided = [np.zeros_like(state.done)]

    def add(self, state: WorldState, collided: np.ndarray) -> None:
        self.agents.append(state.agent_pos.copy())
        self.obstacles.append(state.obstacle_pos.copy())
        self.current.append(np.where(state.done, -1, state.current_target))
        self.in_play.append(~state.done)
        self.collided.append(collided)

    def frame(self, config: DomainConfig) -> pd.DataFrame:
        s = self.start
        T = len(self.agents)
        B, M = s.agent_radius.shape[0], s.target_pos.shape[1]

        def block(entity: str, pos: np.ndarray, radius: np.ndarray, steps: int, **extra) -> pd.DataFrame:
            # pos (steps, B, n, 2), radius (B, n) -> rows ordered by problem, step, index
            n = pos.shape[2]
            shape = (steps, B, n)
            cols = {
                "domain": config.name,
                "seed": np.broadcast_to(s.seed[None, :, None], shape),
                "problem": np.broadcast_to(s.problem[None, :, None], shape),
                "step": np.broadcast_to(np.arange(steps)[:, None, None], shape),
                "entity": entity,
                "index": np.broadcast_to(np.arange(n)[None, None, :], shape),
                "x": pos[..., 0],
                "y": pos[..., 1],
                "radius": np.broadcast_to(radius[None], shape),
                **extra,
            }
            flat = {
                k: (
                    np.ascontiguousarray(v.transpose(1, 0, 2)).reshape(-1) if isinstance(v, np.ndarray) else v
                )
                for k, v in cols.items()
            }
            return pd.DataFrame(flat)

        agents = block(
            "agent",
            np.stack(self.agents),
            s.agent_radius,
            T,
            in_play=np.stack(self.in_play),
            current_target=np.stack(self.current),
            collided=np.stack(self.collided),
        )
        obstacles = block("obstacle", np.stack(self.obstacles), s.obstacle_radius, T)
        targets = block("target", s.target_pos[None], np.full((B, M), config.target_radius), 1)
        out = pd.concat([agents, obstacles, targets], ignore_index=True)
        out["current_target"] = out["current_target"].astype("Int64")
        out["in_play"] = out["in_play"].astype("boolean")
        out["collided"] = out["collided"].astype("boolean")
        return out.sort_values(["seed", "problem", "step"], kind="stable", ignore_index=True)


POLICY_KINDS = ("model", "baseline", "untrained", "orca", "rrtstar", "rrtconnect")


def make_policy(
    kind: str,
    model_path: str | Path | None,
    domain: str | DomainConfig,
    deterministic: bool = True,
    planning_ms: float | None = None,
    planner_seed: int = 0,
) -> tuple[TeamPolicy, DomainConfig, dict[str, str]]:
    """The policy to evaluate, the domain with its observation settings, and its model file.

    :param kind: one of :data:`POLICY_KINDS`: ``"model"`` (``model_path``, or the
        embedded default model when it is ``None``), ``"baseline"``, ``"untrained"`` (the
        default config's network, freshly initialized with the config's seed), or a
        classical planner (:func:`sb3_robosoccer.planners.make_planner`: ``"orca"``,
        ``"rrtstar"``, ``"rrtconnect"``)
    :param planning_ms: RRT* / RRTConnect: planning time per decision (``None``: the
        first solution)
    :param planner_seed: RRT* / RRTConnect: the seed mixed into every plan
    :return: (policy, domain config, ``{"model_file": ..., "model_sha256": ...}``)
    :raises ModelFileError: the model file is missing or corrupt
    :raises MissingExtraError: the planner's optional dependency is not installed
    :raises ValueError: the model's observations do not fit the domain
    """
    from sb3_robosoccer import models
    from sb3_robosoccer.planners import PLANNERS, make_planner

    config = load_domain(domain)
    no_file = {"model_file": "", "model_sha256": ""}
    if kind in PLANNERS:
        return make_planner(kind, config, planning_ms=planning_ms, seed=planner_seed), config, no_file
    if planning_ms is not None:
        raise ValueError("a planning time goes with rrtstar or rrtconnect")
    if kind == "baseline":
        return BaselinePolicy(), config, no_file
    if kind == "untrained":
        from sb3_robosoccer.training import build_env, build_model, builtin_train_config, load_train_config

        train_config = load_train_config(builtin_train_config("default"))
        model = build_model(train_config, build_env(train_config))
        model.robosoccer_observation = train_config.domain_config().observation.layout()
        policy = ModelPolicy(model, "untrained", deterministic)
        return policy, domain_for_model(config, model), {"model_file": "", "model_sha256": ""}
    if kind != "model":
        raise ValueError(f"unknown policy {kind!r}: expected one of {', '.join(POLICY_KINDS)}")
    path = Path(model_path) if model_path is not None else models.default_model_path()
    model = models.load_model(path)
    name = "default_model" if model_path is None else type(model).__name__
    policy = ModelPolicy(model, name, deterministic)
    return (
        policy,
        domain_for_model(config, model),
        {"model_file": str(path), "model_sha256": models.file_sha256(path)},
    )


def run_policies(
    policies: Sequence[tuple[TeamPolicy, DomainConfig, dict[str, str]]],
    seeds: Sequence[int],
    problems: int,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Evaluate several policies on the same problems; episodes gain model file columns.

    :param progress: called with (steps done, steps in all) across the policies
    """
    frames, paths = [], []
    for i, (policy, config, files) in enumerate(policies):

        def report(step: int, horizon: int, i: int = i) -> None:
            if progress is not None:
                progress(i * horizon + step, len(policies) * horizon)

        result = evaluate(policy, config, seeds, problems, trajectories=trajectories, progress=report)
        episodes, path = result if trajectories else (result, None)
        episodes.insert(4, "model_file", files["model_file"])
        episodes.insert(5, "model_sha256", files["model_sha256"])
        frames.append(episodes)
        if path is not None:
            path.insert(3, "policy", policy.name)
            paths.append(path)
    return pd.concat(frames, ignore_index=True), (pd.concat(paths, ignore_index=True) if paths else None)
