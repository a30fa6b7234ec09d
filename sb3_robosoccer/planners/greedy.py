"""The one-step greedy planner over a fixed set of choices: the expert of the heading policy.

:class:`GreedyPolicy` is the MPC reference (:class:`~sb3_robosoccer.planners.mpc.MPCPolicy`)
cut to one step and to the choices of
:class:`~sb3_robosoccer.policies.HeadingChoicePolicy`: per decision, for every agent in
play, it scores H + 1 actions by one step of the world's own transition and plays the
best:

- choice 0, the straight line (the baseline's action, straight at the current target);
- choices 1..H, full-speed headings at the fixed angles ``2 pi (k - 1) / H`` of the
  field's frame (not turned with the target direction, unlike the MPC's).

The score is the MPC's with ``horizon = 1``: 10 per target reached, -1 if the step ends
in collision, minus ``terminal_weight`` times the route left (to the current target,
then through the remaining targets) in step lengths. Teammates are predicted with the
baseline, obstacles move by the world's rules. Ties go to the lower choice, so to the
straight line before any heading. It knows the opponents' rules: an oracle, like the
MPC, and fast (H + 1 world-steps per agent, no memory, no random numbers).

``studies/mpc_horizon.py`` measured what one step of lookahead captures of the full
MPC's gain over the straight line (79% in agile, 74% in crowd, tuning seed 0).
:class:`~sb3_robosoccer.dagger.DAgger` uses it as ``expert: greedy``: its labels are then
exactly choices of the heading policy.
"""

from __future__ import annotations

import time

import numpy as np

from sb3_robosoccer.planners.mpc import MPCPolicy
from sb3_robosoccer.sim.baselines import baseline_actions
from sb3_robosoccer.sim.domains import DomainConfig
from sb3_robosoccer.sim.world import WorldState

__all__ = ["GreedyPolicy", "heading_choices"]


def heading_choices(headings: int) -> np.ndarray:
    """(H, 2) unit vectors at the angles ``2 pi k / H``, k = 0..H-1 (the field's frame)."""
    angle = 2.0 * np.pi * np.arange(int(headings)) / int(headings)
    return np.stack([np.cos(angle), np.sin(angle)], -1)


class GreedyPolicy(MPCPolicy):
    """The best of the straight line and H fixed headings after one step (module docstring).

    :param domain: the domain (anything :func:`~sb3_robosoccer.sim.domains.load_domain` takes)
    :param headings: H, the full-speed headings besides the straight line (at least 1)
    :param terminal_weight: points per step length of route left after the step
    :raises ValueError: a parameter is out of range
    """

    name = "greedy"

    def __init__(
        self, domain: str | DomainConfig = "simple", headings: int = 16, terminal_weight: float = 1.0
    ) -> None:
        if isinstance(headings, bool) or int(headings) < 1:
            raise ValueError(f"headings must be >= 1, got {headings}")
        self.headings = int(headings)
        super().__init__(
            domain,
            candidates=max(3, int(headings) + 1),
            horizon=1,
            hold=1,
            commit=1,
            gamma=1.0,
            terminal_weight=terminal_weight,
        )
        self._choices = heading_choices(self.headings)

    _smaller = "use fewer headings"

    def _sizes(self) -> str:
        return f"headings {self.headings}"

    def scores(self, state: WorldState, agents: np.ndarray | None = None) -> np.ndarray:
        """(B, A, H + 1) the one-step scores of every choice (-inf for agents not planned:
        done, or outside ``agents``)."""
        B, A = state.agent_radius.shape
        K = self.headings + 1
        in_play = ~state.done if agents is None else ~state.done & np.asarray(agents, dtype=bool)
        out = np.full((B, A, K), -np.inf)
        wb, wa = np.nonzero(in_play)
        if len(wb):
            self.check_fits(len(wb))
            start = time.perf_counter()
            actions = np.empty((len(wb), K, 1, 2))
            actions[:, 0, 0] = baseline_actions(state)[wb, wa]
            actions[:, 1:, 0] = self._choices
            own = np.ones((len(wb), K, 1), dtype=bool)
            out[wb, wa] = self._rollouts(state, wb, wa, actions, own, np.full((len(wb), K, 2), np.nan))
            self.plans += len(wb)
            self.plan_seconds += time.perf_counter() - start
        self.decisions += len(wb)
        return out

    def __call__(
        self, obs: np.ndarray | None, state: WorldState, agents: np.ndarray | None = None
    ) -> np.ndarray:
        """(B, A, 2) the best choice of every agent (``obs`` is not used); zero actions for
        agents done or outside ``agents`` ((B, A) bool, default every agent)."""
        return self.choose(state, self.scores(state, agents))

    def choose(self, state: WorldState, scores: np.ndarray) -> np.ndarray:
        """(B, A, 2) the actions of the best-scored choices (``scores`` from :meth:`scores`;
        zero actions where they are -inf)."""
        best = np.argmax(scores, axis=-1)  # ties: the lower choice, the straight line first
        heading = self._choices[np.maximum(best - 1, 0)]
        out = np.where((best == 0)[..., None], baseline_actions(state), heading)
        return np.where(np.isfinite(scores[..., :1]), out, 0.0)
