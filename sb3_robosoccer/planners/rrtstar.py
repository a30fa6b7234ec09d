"""RRT* (and RRTConnect) replanning with OMPL, as a team policy.

:class:`RRTStarPolicy` plans, at every step, for every agent of every world still in
play, a fresh geometric path from the agent's position to its current target, and
moves the agent one step along it. Like the learned policy it plans for each agent on
its own (decentralized): the other agents are discs frozen where they are now.

What it plans
    A path in the field ``[0, length] x [0, width]`` (``config.field``) for the agent's
    centre, among the agent's obstacle entities (:func:`~sb3_robosoccer.sim.world.entity_distances`:
    every opponent, every teammate in play, every target other than the current one), as
    they stand at this step (chasing opponents are planned around as static discs; the
    next step replans).

Collision model
    Configuration space: each disc is inflated by the agent's radius plus ``margin``. A
    point is free iff its distance to every disc centre is ``> r_disc + r_agent + margin``
    (the world counts a collision when the distance is ``< r_disc + r_agent``). Motions
    are checked exactly, segment against disc (closest point of the segment to the
    centre), in a custom OMPL ``MotionValidator``: no discretization, no tunneling, one
    Python callback per motion. ``margin`` (default 1 mm) keeps paths that hug a disc
    clear of it by rounding.

Goal
    Reaching is ``|p - p_t| <= r_t + r_a`` (``SPEC.md``), so the goal is the target's
    centre with that threshold (less 1 µm): RRT* stops on the first tree node inside the
    reach disc; RRTConnect connects to the centre. When the centre itself is covered by a
    disc (another target, a teammate, an opponent), the goal is the free point of the
    reach disc nearest the centre (rings of 16 points), with the threshold reduced so that
    every state within it still reaches; when none is free the plan fails.

Start in collision
    When an inflated disc already covers the agent (a chaser caught it; it just reached a
    target, which is no longer current and so an obstacle entity; teammates overlap), the
    rule ``start_overlap`` applies to the discs that cover it: ``"ignore"`` (default) drops
    them for this plan; ``"shrink"`` shrinks each to pass just inside the agent (radius =
    current centre distance less 0.1 µm), so the start is free and the path may not go
    deeper than the agent already is. In the chase domains a caught agent cannot shake off
    a chaser of its own speed, and heading on for the target costs fewer collisions
    (``dynamic``, seed 10, 30 problems: 167 collisions with ``"ignore"``, 190 with
    ``"shrink"``; ``simple``: no difference).

Budget modes
    ``time_limit_ms=None``: stop at the first exact solution (RRT* with an infinite cost
    threshold, so its own loop stops at the first solution; RRTConnect stops there
    anyway), capped at ``max_checks`` motion checks (deterministic; 1500 by default, which
    99 % of the successful first-solution plans in ``dynamic`` stay under) and at
    ``max_time_ms`` of wall time, whichever comes
    first. A number: RRT* plans for that fixed time and
    returns its best (shortest) path, the path-length objective; for RRTConnect it only
    caps the time.

Straight line first
    With ``straight_line=True`` (default), when the segment from the agent into the reach
    disc is free it is the shortest path, taken without calling OMPL (counted in
    :attr:`RRTStarPolicy.direct`). ``False`` runs OMPL at every decision.

Following the path
    The world turns an action ``u`` into the displacement ``v_a * u / max(1, |u|)``. The
    policy aims at the point at arc length ``v_a`` along the path (the path's end when it
    is shorter, with an action of length < 1, so the agent stops there instead of
    overshooting). When the chord to that point cuts a corner through an inflated disc,
    it moves along the first path segment instead (stopping at its vertex). With
    ``simplify=True`` every exact path goes through OMPL's ``PathSimplifier.simplifyMax``
    first: about 3x the time per plan for paths about 3 % shorter (``simple``), so it is
    off by default.

Fallback
    A decision with no exact path (none within the budget, or no free goal point) counts
    in :attr:`RRTStarPolicy.failures` and takes the ``fallback`` action: ``"straight"``
    (default) the straight-line baseline action
    (:func:`~sb3_robosoccer.sim.baselines.baseline_actions`), ``"approximate"`` OMPL's
    approximate path (the tree node closest to the goal) when there is one, else the
    straight line, or ``"stop"`` a zero action. Agents that are done get zero actions.

Seeding and repeatability
    OMPL draws every random number from RNGs whose seeds come from one process-wide seed
    generator; ``ompl.util.RNG.setSeed`` resets that generator. In OMPL 2.0 this works
    after RNGs exist too (it logs "Random number generation already started", silenced
    here, and the RNGs created afterwards get the new seed's sequence); RNGs that exist
    keep their state. So before every plan the policy sets the seed to a hash of
    (``seed``, world seed, problem index, step, agent), and creates the objects that own
    an RNG afresh: the state sampler (every solve after ``clear()``), the RRT* planner
    (its goal-bias RNG; about 20 µs) and the path simplifier. A plan's random draws then
    depend only on the plan's identity: in the first-solution mode (RRT* or RRTConnect)
    an evaluation repeats exactly, across processes, batch sizes, world order and other
    OMPL users in the process, as long as no plan is cut by ``max_time_ms`` before
    ``max_checks`` (counted in :attr:`RRTStarPolicy.timeouts`; raise ``max_time_ms`` to
    rule it out on a slow or loaded machine). With a fixed time budget the number of
    iterations depends on the machine's speed and load: results do not repeat. The
    policy sets OMPL's global seed and log level (``LOG_NONE``): other OMPL users in the
    process see both.

Cost
    Every motion check is a Python callback (a few µs with 10-20 discs) and OMPL checks
    every motion it tries, so a plan costs a few microseconds per motion it checks; a
    failing first-solution plan runs to its cap. docs/performance.md ("Classical planners
    and the paper's claim") gives the measured times per plan.
    :attr:`RRTStarPolicy.plan_seconds` sums the time spent in OMPL.
"""

from __future__ import annotations

import atexit
import math
import time
import weakref
from typing import Literal

import numpy as np

try:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou
except ImportError as err:  # the optional [classical] extra is not installed
    raise ImportError('RRT* needs OMPL: pip install "sb3-robosoccer[classical]"') from err

from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.policy import ObservingPolicy
from sb3_robosoccer.sim.world import WorldState, entity_distances

__all__ = ["RRTStarPolicy", "segment_free"]

Disc = tuple[float, float, float, float]  # centre x, centre y, inflated radius R, R * R
Point = tuple[float, float]

#: The goal threshold is the reach radius less this (metres), so the path's end reaches.
_GOAL_SLACK = 1e-6
#: A disc that covers the start shrinks to the centre distance less this (metres).
_SHRINK_SLACK = 1e-7


def point_free(discs: list[Disc], x: float, y: float) -> bool:
    """Whether the point is outside every (inflated) disc: distance > R."""
    for cx, cy, _, r2 in discs:
        dx = x - cx
        dy = y - cy
        if dx * dx + dy * dy <= r2:
            return False
    return True


def segment_free(discs: list[Disc], x1: float, y1: float, x2: float, y2: float) -> bool:
    """Whether the segment (x1, y1)-(x2, y2) stays outside every disc: exact test.

    The distance from a disc's centre to the segment's closest point must exceed R. A
    bounding-box test skips the discs that cannot touch the segment.

    :param discs: (x, y, R, R * R) of each inflated disc
    """
    dx = x2 - x1
    dy = y2 - y1
    l2 = dx * dx + dy * dy
    if x1 < x2:
        lo_x, hi_x = x1, x2
    else:
        lo_x, hi_x = x2, x1
    if y1 < y2:
        lo_y, hi_y = y1, y2
    else:
        lo_y, hi_y = y2, y1
    for cx, cy, r, r2 in discs:
        if cx + r < lo_x or cx - r > hi_x or cy + r < lo_y or cy - r > hi_y:
            continue
        ex = cx - x1
        ey = cy - y1
        t = ex * dx + ey * dy
        if t <= 0.0:
            if ex * ex + ey * ey <= r2:
                return False
        elif t >= l2:
            fx = cx - x2
            fy = cy - y2
            if fx * fx + fy * fy <= r2:
                return False
        else:
            c = ex * dy - ey * dx
            if c * c <= r2 * l2:
                return False
    return True


class _SegmentValidator(ob.MotionValidator):
    """OMPL motion validator: the exact segment-versus-disc test on the current discs."""

    def __init__(self, si: ob.SpaceInformation) -> None:
        super().__init__(si)
        self.discs: list[Disc] = []
        self.checks = 0  # motions checked, ever

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 (OMPL's name)
        self.checks += 1
        return segment_free(self.discs, s1[0], s1[1], s2[0], s2[1])


def _plan_seed(*parts: int) -> int:
    """A seed in [1, 2**31 - 1] mixed from integers (splitmix64 steps)."""
    h = 0x9E3779B97F4A7C15
    mask = (1 << 64) - 1
    for p in parts:
        h = (h ^ (int(p) & mask)) * 0xBF58476D1CE4E5B9 & mask
        h ^= h >> 31
        h = h * 0x94D049BB133111EB & mask
        h ^= h >> 29
    return h % 0x7FFFFFFF + 1


_LIVE: weakref.WeakSet[RRTStarPolicy] = weakref.WeakSet()


@atexit.register
def _release_all() -> None:
    """Drop the OMPL objects of live policies before interpreter shutdown.

    Without this, nanobind reports the OMPL objects still referenced at exit as leaks.
    """
    for policy in list(_LIVE):
        policy._release()


class RRTStarPolicy(ObservingPolicy):
    """RRT* (or RRTConnect) replanning for every agent at every step (module docstring).

    :param domain: a domain name, YAML path, mapping or :class:`DomainConfig`
    :param planner: ``"rrtstar"`` (OMPL's geometric RRTstar) or ``"rrtconnect"``
    :param time_limit_ms: ``None``: stop at the first exact solution (capped at
        ``max_time_ms``); a number: RRT* plans for that long and takes its best path
        (RRTConnect: a cap)
    :param seed: mixed into every plan's OMPL seed
    :param max_time_ms: the wall-time cap of the first-solution mode, milliseconds
    :param max_checks: the motion-check cap of the first-solution mode (deterministic);
        ``None``: time only
    :param margin: added to every inflated radius, metres
    :param goal_bias: probability of sampling the goal (OMPL's default 0.05)
    :param range_m: the longest tree edge, metres (``None``: OMPL's default, 20 % of the
        field's diagonal)
    :param straight_line: take the straight segment without planning when it is free
    :param simplify: shorten every OMPL path with OMPL's path simplifier (costs more
        motion checks; the first-solution paths of RRT* are not straight, those of a
        fixed budget nearly are)
    :param avoid_targets: plan around the targets other than the current one (they are
        obstacle entities, ``SPEC.md``, but touching one is no collision); ``False`` plans
        among opponents and teammates only
    :param start_overlap: ``"shrink"`` or ``"ignore"`` a disc that already covers the agent
    :param fallback: the action without an exact path: ``"straight"``, ``"approximate"``
        or ``"stop"``

    :ivar name: identifies the configuration: ``rrtstar``, ``rrtstar_5ms``, ``rrtconnect``
    :ivar decisions: agent-steps acted on (agents in play)
    :ivar direct: decisions where the straight segment was free (no OMPL call)
    :ivar plans: decisions that planned (``decisions - direct``)
    :ivar failures: plans without an exact path (the fallback acted)
    :ivar start_overlaps: decisions whose start was inside an inflated disc
    :ivar timeouts: first-solution plans cut by ``max_time_ms`` (not repeatable)
    :ivar plan_seconds: wall time spent planning (OMPL calls), seconds
    """

    def __init__(
        self,
        domain: str | DomainConfig = "simple",
        planner: Literal["rrtstar", "rrtconnect"] = "rrtstar",
        time_limit_ms: float | None = None,
        seed: int = 0,
        max_time_ms: float = 50.0,
        max_checks: int | None = 1500,
        margin: float = 1e-3,
        goal_bias: float = 0.05,
        range_m: float | None = None,
        straight_line: bool = True,
        simplify: bool = False,
        avoid_targets: bool = True,
        start_overlap: Literal["shrink", "ignore"] = "ignore",
        fallback: Literal["straight", "approximate", "stop"] = "straight",
    ) -> None:
        if planner not in ("rrtstar", "rrtconnect"):
            raise ValueError(f"unknown planner {planner!r}: expected rrtstar or rrtconnect")
        if time_limit_ms is not None and not time_limit_ms > 0:
            raise ValueError(f"time_limit_ms must be > 0 or None, got {time_limit_ms}")
        if not max_time_ms > 0:
            raise ValueError(f"max_time_ms must be > 0, got {max_time_ms}")
        if start_overlap not in ("shrink", "ignore"):
            raise ValueError(f"unknown start_overlap {start_overlap!r}: expected shrink or ignore")
        if fallback not in ("straight", "approximate", "stop"):
            raise ValueError(f"unknown fallback {fallback!r}: expected straight, approximate or stop")
        self.config = domain_config(domain)
        self.planner = planner
        self.time_limit_ms = time_limit_ms
        self.seed = int(seed)
        self.max_time_ms = float(max_time_ms)
        self.max_checks = max_checks
        self.margin = float(margin)
        self.goal_bias = float(goal_bias)
        self.range_m = range_m
        self.straight_line = straight_line
        self.simplify = simplify
        self.avoid_targets = avoid_targets
        self.start_overlap = start_overlap
        self.fallback = fallback
        self.name = planner if time_limit_ms is None else f"{planner}_{time_limit_ms:g}ms"
        self.reset_stats()
        self._build()
        _LIVE.add(self)

    # -- OMPL objects, built once -------------------------------------------------------

    def _build(self) -> None:
        ou.setLogLevel(ou.LOG_NONE)
        field = self.config.field
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        bounds.setLow(0, 0.0)
        bounds.setHigh(0, float(field.length))
        bounds.setLow(1, 0.0)
        bounds.setHigh(1, float(field.width))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        validator = _SegmentValidator(si)
        discs = validator.discs  # the validity checker reads the same list, updated in place

        def valid(state: ob.State) -> bool:
            return point_free(discs, state[0], state[1])

        si.setStateValidityChecker(valid)
        si.setMotionValidator(validator)
        si.setup()
        pdef = ob.ProblemDefinition(si)
        objective = ob.PathLengthOptimizationObjective(si)
        if self.time_limit_ms is None:
            objective.setCostThreshold(ob.Cost(math.inf))  # any solution satisfies: stop at the first
        pdef.setOptimizationObjective(objective)
        self._space, self._si, self._validator, self._valid = space, si, validator, valid
        self._pdef, self._objective = pdef, objective
        self._start, self._goal = si.allocState(), si.allocState()
        self._planner_obj = self._new_planner() if self.planner == "rrtconnect" else None
        budget_ms = self.max_time_ms if self.time_limit_ms is None else self.time_limit_ms
        self._budget_s = budget_ms / 1e3
        self._max_checks = self.max_checks if self.time_limit_ms is None else None

    def _new_planner(self) -> ob.Planner:
        if self.planner == "rrtstar":
            planner = og.RRTstar(self._si)
            planner.setGoalBias(self.goal_bias)
        else:
            planner = og.RRTConnect(self._si)
        if self.range_m is not None:
            planner.setRange(float(self.range_m))
        planner.setProblemDefinition(self._pdef)
        planner.setup()
        return planner

    def _release(self) -> None:
        """Drop every OMPL object (the policy is unusable afterwards)."""
        for attr in ("_planner_obj", "_start", "_goal", "_pdef", "_objective"):
            setattr(self, attr, None)
        for attr in ("_valid", "_validator", "_si", "_space"):
            setattr(self, attr, None)

    def reset_stats(self) -> None:
        """Zero the counters (:attr:`decisions`, :attr:`plans`, :attr:`failures`, ...)."""
        self.decisions = 0
        self.direct = 0
        self.plans = 0
        self.failures = 0
        self.start_overlaps = 0
        self.timeouts = 0
        self.plan_seconds = 0.0

    # -- one plan -----------------------------------------------------------------------

    def _goal_point(
        self, discs: list[Disc], sx: float, sy: float, tx: float, ty: float, reach: float
    ) -> tuple[float, float, float] | None:
        """A free goal point within the reach disc and its threshold, or None."""
        if point_free(discs, tx, ty):
            return tx, ty, reach - _GOAL_SLACK
        # Rings of 16 points, inner first, starting from the direction of the agent.
        base = math.atan2(sy - ty, sx - tx)
        for k in (1, 2, 3, 4):
            rho = 0.24 * k * reach
            for j in range(16):
                angle = base + (j + 1) // 2 * (1 if j % 2 else -1) * (math.pi / 8)
                gx, gy = tx + rho * math.cos(angle), ty + rho * math.sin(angle)
                if point_free(discs, gx, gy):
                    return gx, gy, reach - rho - _GOAL_SLACK
        return None

    def _solve(
        self,
        discs: list[Disc],
        sx: float,
        sy: float,
        gx: float,
        gy: float,
        threshold: float,
        key: tuple[int, ...],
    ) -> tuple[list[Point] | None, bool]:
        """Run OMPL: (path from the start, exact?) or (None, False)."""
        self._validator.discs[:] = discs
        ou.RNG.setSeed(_plan_seed(self.seed, *key))
        planner = self._new_planner() if self.planner == "rrtstar" else self._planner_obj
        planner.clear()
        pdef = self._pdef
        pdef.clearSolutionPaths()
        pdef.clearStartStates()
        start, goal = self._start, self._goal
        start[0], start[1], goal[0], goal[1] = sx, sy, gx, gy
        pdef.setStartAndGoalStates(start, goal, threshold)
        clock = time.perf_counter()
        validator = self._validator
        if self._max_checks is None:
            planner.solve(ob.timedPlannerTerminationCondition(self._budget_s))
        else:
            # Stop after max_checks motion checks (deterministic) or at the time cap.
            limit = validator.checks + self._max_checks
            deadline = clock + self._budget_s

            def stop(now=time.perf_counter) -> bool:
                return validator.checks >= limit or now() > deadline

            planner.solve(ob.PlannerTerminationCondition(stop))
        exact = pdef.hasExactSolution()
        if not exact and self._max_checks is not None and time.perf_counter() - clock >= self._budget_s:
            self.timeouts += 1
        path = None
        if exact or pdef.hasApproximateSolution():
            solution = pdef.getSolutionPath()
            if exact and self.simplify:
                # A fresh simplifier: its RNG is seeded from the plan's seed, as the planner's.
                og.PathSimplifier(self._si).simplifyMax(solution)
            path = [(s[0], s[1]) for s in solution.getStates()]
        self.plan_seconds += time.perf_counter() - clock
        return path, exact

    def _act(
        self,
        discs: list[Disc],
        sx: float,
        sy: float,
        tx: float,
        ty: float,
        reach: float,
        speed: float,
        key: tuple[int, ...],
    ) -> Point:
        """The action (length <= 1) of one agent."""
        self.decisions += 1
        if not point_free(discs, sx, sy):
            self.start_overlaps += 1
            kept: list[Disc] = []
            for disc in discs:
                cx, cy, _, r2 = disc
                d2 = (sx - cx) ** 2 + (sy - cy) ** 2
                if d2 > r2:
                    kept.append(disc)
                elif self.start_overlap == "shrink":
                    r = math.sqrt(d2) - _SHRINK_SLACK
                    if r > 0.0:
                        kept.append((cx, cy, r, r * r))
            discs = kept
        goal = self._goal_point(discs, sx, sy, tx, ty, reach)
        path: list[Point] | None = None
        exact = False
        if goal is not None:
            gx, gy, threshold = goal
            if self.straight_line:
                # The segment into the reach disc: stop `threshold` short of the goal point.
                d = math.hypot(gx - sx, gy - sy)
                f = max(0.0, 1.0 - threshold / d) if d > 0 else 0.0
                ex, ey = sx + f * (gx - sx), sy + f * (gy - sy)
                if segment_free(discs, sx, sy, ex, ey):
                    self.direct += 1
                    return _follow([(sx, sy), (ex, ey)], speed, discs)
            self.plans += 1
            path, exact = self._solve(discs, sx, sy, gx, gy, threshold, key)
        else:
            self.plans += 1
        if exact:
            return _follow(path, speed, discs)
        self.failures += 1
        if self.fallback == "approximate" and path is not None and len(path) > 1:
            return _follow(path, speed, discs)
        if self.fallback == "stop":
            return 0.0, 0.0
        d = math.hypot(tx - sx, ty - sy)
        return ((tx - sx) / d, (ty - sy) / d) if d > 0 else (0.0, 0.0)

    # -- the team policy ----------------------------------------------------------------

    def __call__(self, obs: np.ndarray, state: WorldState) -> np.ndarray:
        """(B, A, 2) actions; ``obs`` is not read.

        :param obs: (B, A, D) observations (ignored: the policy plans from ``state``)
        :param state: the worlds
        """
        if self._si is None:
            raise RuntimeError("this RRTStarPolicy was released")
        B, A = state.agent_radius.shape
        actions = np.zeros((B, A, 2))
        in_play = ~state.done
        if not in_play.any():
            return actions
        ent = entity_distances(self.config, state)
        agent_r = state.agent_radius
        inflated = ent.radius[:, None, :] + agent_r[..., None] + self.margin  # (B, A, E)
        pos = ent.pos.tolist()
        rad = inflated.tolist()
        valid_arr = ent.valid
        if not self.avoid_targets:
            valid_arr = valid_arr.copy()
            valid_arr[:, :, state.obstacle_radius.shape[1] + A :] = False
        valid = valid_arr.tolist()
        me = state.agent_pos.tolist()
        target = state.current_target_pos.tolist()
        reach = (self.config.target_radius + agent_r).tolist()
        speed = state.agent_speed.tolist()
        seeds, problems, steps = state.seed.tolist(), state.problem.tolist(), state.t.tolist()
        for b, a in np.argwhere(in_play).tolist():
            discs = [
                (p[0], p[1], r, r * r) for p, r, ok in zip(pos[b], rad[b][a], valid[b][a], strict=True) if ok
            ]
            key = (seeds[b], problems[b], steps[b], a)
            (sx, sy), (tx, ty) = me[b][a], target[b][a]
            actions[b, a] = self._act(discs, sx, sy, tx, ty, reach[b][a], speed[b][a], key)
        return actions


def _follow(path: list[Point], speed: float, discs: list[Disc]) -> Point:
    """The action that moves one step of length ``speed`` along ``path`` (from path[0]).

    Aims at the point at arc length ``speed`` (or the end); if the chord to it leaves the
    first segment and is not free (it cuts a corner through a disc), moves along the first
    segment only, stopping at its end.
    """
    sx, sy = path[0]
    left = speed
    cx, cy = sx, sy
    aim = path[-1]
    segments = 0  # segments of positive length reached
    for nx, ny in path[1:]:
        seg = math.hypot(nx - cx, ny - cy)
        if seg >= left:
            f = left / seg
            aim = (cx + f * (nx - cx), cy + f * (ny - cy))
            segments += 1
            break
        left -= seg
        cx, cy = nx, ny
        segments += seg > 0
    if segments > 1 and not segment_free(discs, sx, sy, aim[0], aim[1]):
        for nx, ny in path[1:]:
            if nx != sx or ny != sy:
                aim = (nx, ny)
                break
        d = math.hypot(aim[0] - sx, aim[1] - sy)
        if d > speed:
            aim = (sx + (aim[0] - sx) * speed / d, sy + (aim[1] - sy) * speed / d)
    return (aim[0] - sx) / speed, (aim[1] - sy) / speed
