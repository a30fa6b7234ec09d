"""Sampling model-predictive control with the world's own transition: an oracle reference.

:class:`MPCPolicy` plans for every agent of every world by rolling candidate action
sequences forward with :func:`sb3_robosoccer.sim.world.transition`, the same step the
evaluation uses. It therefore knows the opponents' rules exactly (who chases whom, at
what speed, and any other motion the world implements) and is **not a fair competitor**
of the learned policy or the classical planners, which see only the current snapshot:
it is the reference for how much a planner can gain in a domain.

Per decision, for every agent in play that replans:

1. **Candidates**, K action sequences of ``horizon`` steps for the planning agent: the
   pure rollout policy (the baseline, straight at the current target); the previous best
   plan shifted by the steps since it was made (warm start; the baseline when there is
   none); and K - 2 headings at full speed, held for ``hold`` steps and then the rollout
   policy, evenly spaced around the circle from the target direction with a seeded
   random offset.
2. **Rollouts**: one :class:`~sb3_robosoccer.sim.world.WorldState` of R x K worlds (R
   planning agents, each its world's copy K times: ``state.take``) stepped with one
   ``transition`` call per rollout step, all worlds, agents and candidates at once. In
   its copies only the planning agent follows the candidate; its **teammates are
   predicted with the baseline** (:func:`~sb3_robosoccer.sim.baselines.baseline_actions`,
   straight at their current target), whatever they really do: every agent plans alone,
   decentralized, as the learned policy acts. Obstacles move by the world's rules.
   ``observed=slice(0, 0)``: the N-closest selection, the dearest part of a step, is
   skipped; the score reads the events.
3. **Score** of a rollout, for the planning agent only: the score metric, 10 per target
   reached and -1 per step in collision (steps past the episode's horizon do not
   count), discounted by ``gamma``, plus a terminal term ``-terminal_weight x`` the
   length of the rest of its route (to its current target, then through its remaining
   targets in order) in units of its step length. The route, not only the distance to
   the current target, so that reaching a target never makes the term jump by the
   next leg; a candidate that makes progress is preferred.
4. Optionally ``cem_iterations`` rounds of cross-entropy refinement: per step of the
   held segment, a circular normal over headings is fitted to the best
   ``elite_fraction`` of the candidates so far (the baseline's steps count as the
   target direction), K new sequences are drawn from it and rolled out; the best of all
   rounds wins.
5. The agent follows the best plan for ``commit`` steps (replanning every ``commit``
   steps) and acts on step ``age`` of it in between: the plan's own action, or the
   rollout policy's action where the plan hands over to it. Done agents get zero actions.

Determinism. Every random number is a hash of (``seed``, the world's seed and problem,
the step, the agent, the candidate): the same problem gets the same actions in any
batch, process or machine. The policy remembers the plans of the last call and uses
them only when a world's seed and problem are unchanged and its ``t`` is the remembered
one plus one (or the same, with the same positions: a repeated call gives the same
actions); otherwise it replans. :meth:`MPCPolicy.reset` forgets the memory.

Cost: per replanning agent K x horizon world-steps per round (plus the baseline for the
teammates), in one array operation per rollout step; so the time per agent-step falls
with the batch, like the other vectorized policies. Measured in ``docs/performance.md``
("The MPC reference"): the defaults (18 candidates, 20 steps, commit 1, no
cross-entropy) cost about 0.2 ms per agent-step in a batch of 30 problems and 4-35 s for
300 problems of a built-in domain on one core; larger settings and cross-entropy rounds
did not score measurably better there.

The policy never builds a :class:`~sb3_robosoccer.sim.world.WorldState` by its fields (only
``take`` and array operations on the positions, progress and targets), so new opponent
motions and state fields of the world reach its rollouts unchanged.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sb3_robosoccer.common.memory import check_memory
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import DomainConfig, domain_config, world_bytes
from sb3_robosoccer.sim.policy import ObservingPolicy
from sb3_robosoccer.sim.world import WorldState, gather, transition

__all__ = ["MPCPolicy", "TARGET_POINTS", "COLLISION_POINTS"]

#: Points per target reached and per agent-step in collision: the score metric (``SPEC.md``).
TARGET_POINTS = 10.0
COLLISION_POINTS = 1.0

#: The smallest heading spread (radians) the cross-entropy fit keeps.
MIN_HEADING_STD = 0.05


def _splitmix(x: np.ndarray) -> np.ndarray:
    """One splitmix64 step on uint64 arrays (wrapping arithmetic)."""
    x = x + np.uint64(0x9E3779B97F4A7C15)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def hash_uniform(*keys: np.ndarray | int) -> np.ndarray:
    """Uniform numbers in [0, 1) from integer keys (broadcast together), by splitmix64.

    The same keys give the same numbers everywhere; no generator state is involved.
    """
    arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(k, dtype=np.int64)) for k in keys))
    h = np.zeros(arrays[0].shape, dtype=np.uint64)
    for k in arrays:
        h = _splitmix(h ^ k.astype(np.uint64))
    return (h >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def _normal(u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """Standard normal numbers from two uniform arrays (Box-Muller)."""
    return np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * np.pi * u2)


@dataclass
class _Memory:
    """The plans of the last call, per world and agent."""

    shapes: tuple
    seed: np.ndarray  # (B,)
    problem: np.ndarray  # (B,)
    t: np.ndarray  # (B,)
    agent_pos: np.ndarray  # (B, A, 2)
    actions: np.ndarray  # (B, A, H, 2) the plan's own actions
    own: np.ndarray  # (B, A, H) where the plan gives its own action (else the rollout policy)
    hold: np.ndarray  # (B, A, 2) the last own action ("hold" rollouts; NaN: none)
    age: np.ndarray  # (B, A) steps since the plan was made


class MPCPolicy(ObservingPolicy):
    """Sampling MPC over the world's own transition, for every agent (module docstring).

    An oracle reference: it rolls out the true opponent model, so it is not a fair
    competitor of policies that see only observations. Teammates are predicted with the
    baseline (straight at their current target) in every agent's rollouts.

    :param domain: the domain (anything :func:`~sb3_robosoccer.sim.domains.load_domain` takes)
    :param candidates: rollouts per agent and round, K >= 3: the baseline, the previous
        plan shifted (warm start) and K - 2 held headings
    :param horizon: rollout length, steps
    :param hold: steps a heading candidate holds its heading before the rollout policy
        takes over (cut to ``horizon``)
    :param commit: replan every ``commit`` steps and follow the plan in between (at most
        ``horizon``)
    :param rollout: what the planning agent does after a candidate's own segment:
        ``"baseline"`` (straight at its current target) or ``"hold"`` (keep the
        segment's last action)
    :param cem_iterations: rounds of cross-entropy refinement after the first (0: none)
    :param elite_fraction: share of the candidates the cross-entropy fit uses
    :param gamma: discount per rollout step of the score (1: none)
    :param terminal_weight: points per step length of route left at the rollout's end
    :param collision_weight: points per agent-step in collision in the rollouts' score (1:
        the score metric's :data:`COLLISION_POINTS`; the learner's score reward prices a
        contact by its own ``collision_penalty``, which this matches)
    :param seed: mixed into every random number (the candidates' headings, the
        cross-entropy samples)
    :raises ValueError: a parameter is out of range

    :ivar decisions: agent-steps acted on (agents in play)
    :ivar plans: decisions that replanned
    :ivar world_steps: world-steps simulated in rollouts
    :ivar plan_seconds: wall time spent planning, seconds
    """

    name = "mpc"

    def __init__(
        self,
        domain: str | DomainConfig = "simple",
        candidates: int = 18,
        horizon: int = 20,
        hold: int = 5,
        commit: int = 1,
        rollout: Literal["baseline", "hold"] = "baseline",
        cem_iterations: int = 0,
        elite_fraction: float = 0.25,
        gamma: float = 0.97,
        terminal_weight: float = 1.0,
        collision_weight: float = COLLISION_POINTS,
        seed: int = 0,
    ) -> None:
        if candidates < 3:
            raise ValueError(f"candidates must be >= 3 (baseline, warm start, a heading), got {candidates}")
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        if hold < 1:
            raise ValueError(f"hold must be >= 1, got {hold}")
        if not 1 <= commit <= horizon:
            raise ValueError(f"commit must be in [1, horizon = {horizon}], got {commit}")
        if rollout not in ("baseline", "hold"):
            raise ValueError(f"rollout must be 'baseline' or 'hold', got {rollout!r}")
        if cem_iterations < 0:
            raise ValueError(f"cem_iterations must be >= 0, got {cem_iterations}")
        if not 0 < elite_fraction <= 1:
            raise ValueError(f"elite_fraction must be in (0, 1], got {elite_fraction}")
        if not 0 < gamma <= 1:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if not terminal_weight >= 0:
            raise ValueError(f"terminal_weight must be >= 0, got {terminal_weight}")
        if not collision_weight >= 0:
            raise ValueError(f"collision_weight must be >= 0, got {collision_weight}")
        self.config = domain_config(domain)
        self.candidates = int(candidates)
        self.horizon = int(horizon)
        self.hold = min(int(hold), self.horizon)
        self.commit = int(commit)
        self.rollout = rollout
        self.cem_iterations = int(cem_iterations)
        self.elite_fraction = float(elite_fraction)
        self.gamma = float(gamma)
        self.terminal_weight = float(terminal_weight)
        self.collision_weight = float(collision_weight)
        self.seed = int(seed)
        self._memory: _Memory | None = None
        self.reset_stats()
        self.check_fits(self.config.n_agents)  # the agents of one world, before any work

    def check_fits(self, rows: int) -> None:
        """Refuse to plan for ``rows`` agents at once when their rollouts would not fit in
        memory: each rolls ``candidates`` copies of its world out over ``horizon`` steps.

        :raises MemoryNeedError: (a ``ValueError``) they would not fit
        """
        K, H = self.candidates, self.horizon
        per_candidate = sum(world_bytes(self.config).values()) + H * (2 * 2 * 8 + 2) + 64
        where = "one world" if rows == self.config.n_agents else f"{rows:,} agents"
        check_memory(
            rows * K * per_candidate, f"{self.name}: {self._sizes()}: planning for {where}", self._smaller
        )

    _smaller = "use fewer candidates or a shorter horizon"

    def _sizes(self) -> str:
        return f"candidates {self.candidates}, horizon {self.horizon}"

    def reset(self) -> None:
        """Forget the plans: the next call replans every agent."""
        self._memory = None

    def reset_stats(self) -> None:
        """Zero the counters (:attr:`decisions`, :attr:`plans`, ...)."""
        self.decisions = 0
        self.plans = 0
        self.world_steps = 0
        self.plan_seconds = 0.0

    # -- the policy -------------------------------------------------------------------

    def __call__(
        self, obs: np.ndarray | None, state: WorldState, agents: np.ndarray | None = None
    ) -> np.ndarray:
        """(B, A, 2) actions of every agent of every world (``obs`` is not used).

        :param agents: (B, A) bool, plan only for these agents (for instance agent 0 of
            every world, to label a single-agent env's states); the others get zero
            actions. Default: every agent.
        """
        B, A = state.agent_radius.shape
        H = self.horizon
        in_play = ~state.done if agents is None else ~state.done & np.asarray(agents, dtype=bool)
        memory = self._carry(state)
        replan = in_play & (memory.age >= self.commit)
        self.decisions += int(in_play.sum())
        if replan.any():
            start = time.perf_counter()
            wb, wa = np.nonzero(replan)
            actions, own, hold = self._plan(state, wb, wa, memory)
            memory.actions[wb, wa], memory.own[wb, wa], memory.hold[wb, wa] = actions, own, hold
            memory.age[wb, wa] = 0
            self.plans += len(wb)
            self.plan_seconds += time.perf_counter() - start
        bi, ai = np.indices((B, A))
        step = np.minimum(memory.age, H - 1)
        own_action, own_now = memory.actions[bi, ai, step], memory.own[bi, ai, step]
        default = self._default(baseline_actions(state), memory.hold)
        out = np.where(own_now[..., None], own_action, default)
        return np.where(in_play[..., None], out, 0.0)

    def _default(self, baseline: np.ndarray, hold: np.ndarray) -> np.ndarray:
        """The rollout policy's action: the baseline, or the held action where there is one."""
        if self.rollout == "hold":
            return np.where(np.isnan(hold), baseline, hold)
        return baseline

    def _carry(self, state: WorldState) -> _Memory:
        """The memory for this call: plans aged by one step where the world went on, kept
        where the call repeats, due for replanning elsewhere (``age = commit``)."""
        B, A = state.agent_radius.shape
        H = self.horizon
        shapes = (state.agent_pos.shape, state.obstacle_pos.shape, state.target_pos.shape)
        m = self._memory
        if m is None or m.shapes != shapes:
            m = _Memory(
                shapes,
                state.seed.copy(),
                state.problem.copy(),
                state.t.copy(),
                state.agent_pos.copy(),
                np.zeros((B, A, H, 2)),
                np.zeros((B, A, H), dtype=bool),
                np.full((B, A, 2), np.nan),
                np.full((B, A), self.commit, dtype=np.int64),
            )
        else:
            same = (m.seed == state.seed) & (m.problem == state.problem)
            nxt = same & (state.t == m.t + 1)
            again = same & (state.t == m.t) & (m.agent_pos == state.agent_pos).all(axis=(1, 2))
            m.age = np.where(nxt[:, None], m.age + 1, np.where(again[:, None], m.age, self.commit))
            stale = ~(nxt | again)  # another problem: no warm start from its plans
            m.own[stale], m.hold[stale] = False, np.nan
            m.seed, m.problem, m.t = state.seed.copy(), state.problem.copy(), state.t.copy()
            m.agent_pos = state.agent_pos.copy()
        self._memory = m
        return m

    # -- planning ---------------------------------------------------------------------

    def _plan(
        self, state: WorldState, wb: np.ndarray, wa: np.ndarray, memory: _Memory
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Best plans (actions (R, H, 2), own (R, H), hold (R, 2)) of the agents (wb, wa)."""
        R, K, H, S = len(wb), self.candidates, self.horizon, self.hold
        self.check_fits(R)
        keys = (self.seed, state.seed[wb][:, None], state.problem[wb][:, None], state.t[wb][:, None])
        agent = wa[:, None]
        to_target = state.current_target_pos[wb, wa] - state.agent_pos[wb, wa]
        target_angle = np.arctan2(to_target[:, 1], to_target[:, 0])

        actions = np.zeros((R, K, H, 2))
        own = np.zeros((R, K, H), dtype=bool)
        hold = np.full((R, K, 2), np.nan)
        # k = 1: the previous plan, shifted by its age (the baseline where there is none).
        age = memory.age[wb, wa]
        shift = np.arange(H)[None, :] + age[:, None]
        keep = shift < H
        shift = np.minimum(shift, H - 1)
        prev_actions = np.take_along_axis(memory.actions[wb, wa], shift[..., None].repeat(2, -1), 1)
        prev_own = np.take_along_axis(memory.own[wb, wa], shift, 1) & keep
        actions[:, 1], own[:, 1], hold[:, 1] = prev_actions, prev_own, memory.hold[wb, wa]
        # k >= 2: held headings, evenly spaced from the target direction, seeded offset.
        offset = hash_uniform(*keys, agent, -1)
        angles = target_angle[:, None] + 2 * np.pi * (np.arange(K - 2)[None, :] + offset) / (K - 2)
        heading = np.stack([np.cos(angles), np.sin(angles)], -1)  # (R, K - 2, 2)
        actions[:, 2:, :S] = heading[:, :, None]
        own[:, 2:, :S] = True
        hold[:, 2:] = heading

        scores = self._rollouts(state, wb, wa, actions, own, hold)
        n_elite = max(1, math.ceil(self.elite_fraction * K))
        for it in range(self.cem_iterations):
            # Fit per step of the held segment a circular normal to the elites' headings.
            elite = np.argsort(-scores, axis=1, kind="stable")[:, :n_elite]
            e_act = np.take_along_axis(actions[:, :, :S], elite[:, :, None, None], 1)
            e_own = np.take_along_axis(own[:, :, :S], elite[:, :, None], 1)
            e_ang = np.where(e_own, np.arctan2(e_act[..., 1], e_act[..., 0]), target_angle[:, None, None])
            mean = np.arctan2(np.sin(e_ang).mean(1), np.cos(e_ang).mean(1))  # (R, S)
            dev = np.angle(np.exp(1j * (e_ang - mean[:, None])))
            std = np.maximum(np.sqrt((dev**2).mean(1)), MIN_HEADING_STD)
            j = np.arange(K)[None, :, None]
            s = np.arange(S)[None, None, :]
            u1 = hash_uniform(*(np.asarray(k)[..., None] for k in keys), agent[..., None], it, j, s, 0)
            u2 = hash_uniform(*(np.asarray(k)[..., None] for k in keys), agent[..., None], it, j, s, 1)
            new_ang = mean[:, None] + std[:, None] * _normal(u1, u2)  # (R, K, S)
            new_actions = np.zeros((R, K, H, 2))
            new_actions[:, :, :S] = np.stack([np.cos(new_ang), np.sin(new_ang)], -1)
            new_own = np.zeros((R, K, H), dtype=bool)
            new_own[:, :, :S] = True
            new_hold = new_actions[:, :, S - 1].copy()
            new_scores = self._rollouts(state, wb, wa, new_actions, new_own, new_hold)
            # Keep the best K of old and new (the scores are exact: the rollouts are deterministic).
            actions = np.concatenate([actions, new_actions], 1)
            own = np.concatenate([own, new_own], 1)
            hold = np.concatenate([hold, new_hold], 1)
            scores = np.concatenate([scores, new_scores], 1)
            best = np.argsort(-scores, axis=1, kind="stable")[:, :K]
            actions = np.take_along_axis(actions, best[:, :, None, None], 1)
            own = np.take_along_axis(own, best[:, :, None], 1)
            hold = np.take_along_axis(hold, best[:, :, None], 1)
            scores = np.take_along_axis(scores, best, 1)
        best = np.argmax(scores, axis=1)  # ties: the first, so the baseline before the others
        rows = np.arange(R)
        return actions[rows, best], own[rows, best], hold[rows, best]

    def _rollouts(
        self,
        state: WorldState,
        wb: np.ndarray,
        wa: np.ndarray,
        actions: np.ndarray,
        own: np.ndarray,
        hold: np.ndarray,
    ) -> np.ndarray:
        """Scores (R, K) of the candidates (actions (R, K, H, 2), own (R, K, H), hold
        (R, K, 2)) of agents (wb, wa), rolled out in one batch of R x K worlds."""
        R, K, H = own.shape
        sim = state.take(np.repeat(wb, K))
        agent = np.repeat(wa, K)
        rows = np.arange(R * K)
        actions = actions.reshape(R * K, H, 2)
        own = own.reshape(R * K, H)
        hold = hold.reshape(R * K, 2)
        score = np.zeros(R * K)
        weight = 1.0
        for s in range(H):
            joint = baseline_actions(sim)
            mine = joint[rows, agent]
            if self.rollout == "hold":
                mine = np.where(np.isnan(hold), mine, hold)
            joint[rows, agent] = np.where(own[:, s, None], actions[:, s], mine)
            counts = sim.t < self.config.horizon
            sim, events, _ = transition(self.config, sim, joint, observed=slice(0, 0))
            points = (
                TARGET_POINTS * events.reached[rows, agent]
                - self.collision_weight * events.collided[rows, agent]
            )
            score += weight * np.where(counts, points, 0.0)
            weight *= self.gamma
        self.world_steps += R * K * H
        route = remaining_route(sim, agent)
        score -= weight * self.terminal_weight * route / sim.agent_speed[rows, agent]
        return score.reshape(R, K)


def remaining_route(state: WorldState, agent: np.ndarray) -> np.ndarray:
    """(B,) length of agent ``agent[b]``'s route left in world b: to its current target,
    then through its remaining targets in order; 0 once done."""
    B = state.n_worlds
    rows = np.arange(B)
    order = state.agent_targets[rows, agent]  # (B, M)
    M = order.shape[1]
    points = gather(state.target_pos, order)  # (B, M, 2) in visiting order
    legs = np.linalg.norm(np.diff(points, axis=1), axis=-1)  # (B, M - 1)
    after = np.concatenate([np.cumsum(legs[:, ::-1], axis=1)[:, ::-1], np.zeros((B, 1))], 1)  # (B, M)
    progress = state.agent_progress[rows, agent]
    step = np.minimum(progress, M - 1)
    to_current = np.linalg.norm(points[rows, step] - state.agent_pos[rows, agent], axis=-1)
    return np.where(progress >= M, 0.0, to_current + after[rows, step])
