"""Decentralized team evaluation: every agent of every problem runs the same policy.

All agents of all problems step together in one batched :class:`~sb3_robosoccer.World`;
each agent acts on its own observation, in which teammates still in play, opponents and
the targets other than its current one are obstacle entities (``SPEC.md``,
"Evaluation"). A policy is called once per step for the whole batch.

Metrics per problem (``SPEC.md``): ``collisions`` (agent-steps in collision while in
play), ``targets_reached``, ``score = 10 * targets_reached - collisions``, ``success``
(every target reached, no collision), ``steps`` (until every agent is done, or the
horizon), ``path_length`` (metres, all agents), ``min_clearance`` (metres, the smallest
gap to an obstacle or teammate while in play; negative in collision). The rows also
name the observation settings the policy was given (``observation_mode``,
``observation_n_closest``: the model's own for a model, the domain's otherwise).

Decision time is measured once per evaluation, not per problem: the policy acts for the
whole batch in one call, so ``episodes.attrs["timing"]`` holds ``policy_calls``,
``agent_steps`` (in play), ``policy_s`` and ``decision_ms`` (policy wall time per
agent-step in play); the ``decision_ms`` column repeats that one value on every row.

Problems are run in chunks of at most :data:`CHUNK_WORLDS` worlds (fewer with
trajectories), so the world's memory is bounded whatever the number of problems; the
results themselves are kept, and :func:`check_fits` refuses an evaluation whose results
would not fit in the memory available.

With ``trajectories=True``, :func:`evaluate` also returns the positions of every agent
and obstacle at every step (and of every target once), in long format: one row per
(problem, step, entity) with columns ``domain, seed, problem, step, entity`` (``agent``,
``obstacle`` or ``target``), ``index``, ``x``, ``y`` (metres), ``radius`` and, for agents,
``in_play``, ``current_target`` (-1 once done) and ``collided`` (in that step's move).
Step 0 is the start; targets appear at step 0 only, as they never move; a problem's rows
end at its own last step (``steps``), whatever the other problems of its batch do.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence

import numpy as np
import pandas as pd

from sb3_robosoccer.agents.adapters import TeamPolicy
from sb3_robosoccer.common.memory import available_memory
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.observation import observe
from sb3_robosoccer.sim.world import World, WorldState

__all__ = [
    "CHUNK_WORLDS",
    "SEED_MAX",
    "check_fits",
    "check_seeds",
    "evaluate",
    "evaluate_state",
    "run_policies",
]


#: Problem seeds and indices are held as int64 in the world's state.
SEED_MAX = 2**63 - 1


def check_seeds(seeds: Sequence[int], problems: int = 1) -> None:
    """:raises ValueError: a seed outside ``[0, SEED_MAX]``, or more problems than int64 holds"""
    for seed in seeds:
        if isinstance(seed, bool) or not 0 <= int(seed) <= SEED_MAX:
            raise ValueError(f"seed {seed} is out of range: seeds go from 0 to {SEED_MAX}")
    if problems - 1 > SEED_MAX:
        raise ValueError(f"{problems} problems: problem indices go from 0 to {SEED_MAX}")


#: Worlds stepped together in one chunk of an evaluation (without trajectories).
CHUNK_WORLDS = 4096
#: The same with trajectories, whose positions are recorded at every step.
TRAJECTORY_CHUNK_WORLDS = 256
#: Peak bytes per problem of the results (the episode row, its copies while summarized
#: and written) and per trajectory row (the rows, the concatenated and sorted copies).
EPISODE_BYTES = 600
TRAJECTORY_ROW_BYTES = 500


def results_bytes(domain: str | DomainConfig, n_problems: int, trajectories: bool = False) -> int:
    """About how much memory the results of ``n_problems`` problems take at their peak."""
    config = domain_config(domain)
    per_problem = EPISODE_BYTES
    if trajectories:
        rows = (config.horizon + 1) * (config.n_agents + config.n_obstacles) + config.n_targets
        per_problem += rows * TRAJECTORY_ROW_BYTES
    return n_problems * per_problem


def check_fits(domain: str | DomainConfig, n_problems: int, trajectories: bool = False) -> None:
    """:raises ValueError: the results of ``n_problems`` problems would not fit in memory"""
    need = results_bytes(domain, n_problems, trajectories)
    free = available_memory()
    if free is not None and need > 0.8 * free:
        what = "their results and trajectories" if trajectories else "their results"
        raise ValueError(
            f"{n_problems:,} problems need about {need / 1e9:,.1f} GB of memory for {what}, "
            f"but about {free / 1e9:,.1f} GB is available: evaluate fewer problems"
            + (" or drop --trajectories" if trajectories else "")
        )


def evaluate(
    policy: TeamPolicy | Callable[[np.ndarray, WorldState], np.ndarray],
    domain: str | DomainConfig,
    seeds: Sequence[int] = (10, 11, 12),
    problems: int = 100,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
    chunk_size: int | None = None,
    opponents: Callable[[WorldState], np.ndarray] | None = None,
) -> pd.DataFrame | tuple[pd.DataFrame, pd.DataFrame]:
    """Run ``problems`` problems of every seed, in chunks of worlds stepped together.

    :param trajectories: also return the long-format trajectories (module docstring)
    :param progress: called after every step with (steps done, steps in all) over the
        chunks (a chunk counts the horizon's steps, however early it ends)
    :param chunk_size: worlds per chunk (default :data:`CHUNK_WORLDS`, with trajectories
        :data:`TRAJECTORY_CHUNK_WORLDS`); the results do not depend on it
    :param opponents: external opponents' actions ``state -> (B, O, 2)`` (a domain with
        ``obstacle_control: external``; default: straight at their agents,
        :func:`~sb3_robosoccer.sim.baselines.pursuit_actions`; :mod:`sb3_robosoccer.agents.opponents`)
    :return: columns ``domain, seed, problem, policy, n_agents, n_targets, n_obstacles,
        obstacle_motion, observation_mode, observation_n_closest, observation_max_entities,
        observation_sensing_radius,
        observation_noise_std, observation_dropout, collisions,
        targets_reached, targets_assigned, score, success, steps, path_length,
        min_clearance, decision_ms``, and ``attrs["timing"]`` (module docstring); with
        ``trajectories``, the pair (episodes, trajectories)
    :raises ValueError: no problems, a seed out of range, or results too large for memory
    """
    if problems < 1:
        raise ValueError(f"problems must be >= 1, got {problems}")
    check_seeds(seeds, problems)
    config = domain_config(domain)
    seeds = [int(s) for s in seeds]
    total = len(seeds) * problems
    check_fits(config, total, trajectories)
    if chunk_size is None:
        chunk_size = TRAJECTORY_CHUNK_WORLDS if trajectories else CHUNK_WORLDS
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    n_chunks = -(-total // chunk_size)
    seed_of = np.asarray(seeds, dtype=np.int64)
    frames, paths = [], []
    timing = {"policy_calls": 0, "agent_steps": 0, "policy_s": 0.0}
    world = World(config)
    for c in range(n_chunks):
        k = np.arange(c * chunk_size, min((c + 1) * chunk_size, total), dtype=np.int64)

        def report(step: int, horizon: int, c: int = c) -> None:
            if progress is not None:
                progress(c * horizon + step, n_chunks * horizon)

        world.reset(seed_of[k // problems], k % problems)
        result = evaluate_state(policy, config, world.state, trajectories, report, opponents)
        episodes, path = result if trajectories else (result, None)
        for key in timing:
            timing[key] += episodes.attrs["timing"][key]
        frames.append(episodes)
        if path is not None:
            paths.append(path)
        report(config.horizon, config.horizon)  # a chunk that ended early is done
    episodes = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    _set_timing(episodes, **timing)
    if not trajectories:
        return episodes
    return episodes, (pd.concat(paths, ignore_index=True) if len(paths) > 1 else paths[0])


def _set_timing(episodes: pd.DataFrame, policy_calls: int, agent_steps: int, policy_s: float) -> None:
    decision_ms = 1e3 * policy_s / max(agent_steps, 1)
    episodes["decision_ms"] = decision_ms
    episodes.attrs["timing"] = {
        "policy_calls": int(policy_calls),
        "agent_steps": int(agent_steps),
        "policy_s": float(policy_s),
        "decision_ms": decision_ms,
    }


def evaluate_state(
    policy: TeamPolicy | Callable[[np.ndarray, WorldState], np.ndarray],
    domain: str | DomainConfig,
    state: WorldState,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
    opponents: Callable[[WorldState], np.ndarray] | None = None,
) -> pd.DataFrame | tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`evaluate` from a given start state (a batch of problems, hand-built or not).

    All worlds of ``state`` step together (no chunks).
    """
    config = domain_config(domain)
    if config.obstacle_control == "external" and opponents is None:
        from sb3_robosoccer.sim.baselines import pursuit_actions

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
    policy_calls = 0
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
        policy_calls += 1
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
    observation = {f"observation_{k}": v for k, v in dataclasses.asdict(config.observation).items()}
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
            **observation,
            "collisions": collisions,
            "targets_reached": reached,
            "targets_assigned": assigned,
            "score": 10 * reached - collisions,
            "success": (reached == assigned) & (collisions == 0),
            "steps": finished,
            "path_length": path,
            "min_clearance": np.where(np.isfinite(clearance), clearance, np.nan),
        }
    )
    _set_timing(episodes, policy_calls, agent_steps, policy_time)
    if record is None:
        return episodes
    return episodes, record.frame(config, finished)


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

    def frame(self, config: DomainConfig, finished: np.ndarray) -> pd.DataFrame:
        """The rows of every problem up to its own last step (``finished``), whatever
        the others in its batch did."""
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
            cols["keep"] = np.broadcast_to(np.arange(steps)[:, None, None] <= finished[None, :, None], shape)
            flat = {
                k: (
                    np.ascontiguousarray(v.transpose(1, 0, 2)).reshape(-1) if isinstance(v, np.ndarray) else v
                )
                for k, v in cols.items()
            }
            frame = pd.DataFrame(flat)
            return frame[frame.pop("keep")]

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


def run_policies(
    policies: Sequence[tuple[TeamPolicy, DomainConfig, dict[str, str]]],
    seeds: Sequence[int],
    problems: int,
    trajectories: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """Evaluate several policies on the same problems; episodes gain model file columns.

    :param progress: called with (steps done, steps in all) across the policies
    :return: (episodes, trajectories or ``None``); ``episodes.attrs["timing"]`` is a list
        of one timing row per policy (``domain, policy, problems, policy_calls,
        agent_steps, policy_s, decision_ms``)
    :raises ValueError: a seed out of range, or results too large for memory
    """
    check_seeds(seeds, problems)
    for config in {id(c): c for _, c, _ in policies}.values():  # all of them, before any runs
        check_fits(config, len(policies) * len(seeds) * problems, trajectories)
    frames, paths, timing = [], [], []
    for i, (policy, config, files) in enumerate(policies):

        def report(done: int, total: int, i: int = i) -> None:
            if progress is not None:
                progress(i * total + done, len(policies) * total)

        result = evaluate(policy, config, seeds, problems, trajectories=trajectories, progress=report)
        episodes, path = result if trajectories else (result, None)
        episodes.insert(4, "model_file", files["model_file"])
        episodes.insert(5, "model_sha256", files["model_sha256"])
        timing.append(
            {
                "domain": config.name,
                "policy": policy.name,
                "problems": len(episodes),
                **episodes.attrs["timing"],
            }
        )
        frames.append(episodes)
        if path is not None:
            path.insert(3, "policy", policy.name)
            paths.append(path)
    out = pd.concat(frames, ignore_index=True)
    out.attrs["timing"] = timing
    return out, (pd.concat(paths, ignore_index=True) if paths else None)
