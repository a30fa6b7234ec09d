"""A tracker for ``entities`` observations under partial observability.

With ``observation.noise_std`` or ``dropout`` (:class:`~sb3_robosoccer.sim.domains.ObservationConfig`)
an agent sees each opponent and teammate at a noisy position, and loses it in some
steps. :class:`EntityTracker` is what a robot's perception would put between such a
sensor and the planner: it keeps one track per observed opponent and teammate, from the
observations alone (no world state, no entity identity), and hands the policy the same
``entities`` layout with the tracks in place of the raw detections.

Per row (one agent) and step:

* **Predict.** Every track moves by its entity's observed velocity minus the agent's own
  (both exact in the observation: last displacements), so that it stays egocentric.
* **Associate.** Each detected opponent or teammate (closest first) takes the unclaimed
  track of the same kind and radius (radii are observed exactly and drawn from a
  continuous range: they tell entities apart) nearest to it, however far: a teammate
  can turn by any angle in a step, and its coasted track be far off.
* **Update.** A matched track moves toward the detection by the gain ``max(1/n,
  gain)`` (``n`` its detections so far: the mean of the first ones, then an exponential
  filter), takes the detection's velocity and radius; an unmatched detection starts a
  track; a track not detected this step coasts on its last velocity, for at most
  ``coast`` steps.
* **Report.** The tracks are written back as slots (distance and gap recomputed from the
  estimate, closest first, the rest padding); targets, the agent's own features and
  every other slot are left as observed.

A row restarts (its tracks cleared) at an episode's first step (``starts``), and the
whole tracker when the number of rows or slots changes.

The state is per row, so the calls must follow the episode step by step, as
:func:`~sb3_robosoccer.evaluation.runner.evaluate` and the team runner call a
:class:`~sb3_robosoccer.agents.adapters.ModelPolicy`; a model carries its tracker settings as
``model.robosoccer_tracking`` (``{"gain": ..., "coast": ...}``), applied
where the domain's observation is partial. For a Gymnasium env or an SB3 VecEnv:
:class:`~sb3_robosoccer.envs.tracking.TrackEntities` and
:class:`~sb3_robosoccer.envs.tracking.VecTrackEntities`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

from sb3_robosoccer.sim.kernels import ENTITY_OWN, ENTITY_SLOT
from sb3_robosoccer.sim.observation import STEPS_PER_SECOND

__all__ = ["TRACKED_KINDS", "EntityTracker", "parse_tracking", "tracking_settings"]

#: Slot indices of the one-hot kinds a track is kept for: opponents and teammates (the
#: moving entities; targets stand still and are left as observed).
TRACKED_KINDS = (7, 8)
_MASK = ENTITY_SLOT - 1
_DEFAULTS = {"gain": 0.2, "coast": 3}
#: Radii closer than this (field-scaled) are the same entity's (float32 rounding).
RADIUS_TOLERANCE = 1e-4


#: The longest coast: far past any episode, and a number the compiled tracker holds.
MAX_COAST = 10**9


def tracking_settings(settings: Any) -> dict[str, Any] | None:
    """Checked tracker settings (``None`` stays ``None``), the defaults filled in.

    :raises ValueError: not a mapping, an unknown key, a gain that is not a number in
        (0, 1], or a coast that is not a whole number of steps in [0, :data:`MAX_COAST`];
        a bad value is echoed as it was given (``'0.5'`` for a string)
    """
    if settings is None:
        return None
    if not isinstance(settings, dict):
        raise ValueError(f"tracking settings must be a mapping of gain and coast, got {settings!r}")
    unknown = set(settings) - set(_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown tracking settings {sorted(unknown)}: expected {sorted(_DEFAULTS)}")
    out = {**_DEFAULTS, **settings}
    gain, coast = out["gain"], out["coast"]
    number = (int, float, np.integer, np.floating)
    if isinstance(gain, bool) or not isinstance(gain, number) or not 0.0 < float(gain) <= 1.0:
        raise ValueError(f"tracking gain must be a number in (0, 1], got {gain!r}")
    whole = isinstance(coast, number) and not isinstance(coast, bool) and float(coast).is_integer()
    if not whole or not 0 <= coast <= MAX_COAST:
        raise ValueError(f"tracking coast must be a whole number of steps in [0, {MAX_COAST}], got {coast!r}")
    return {"gain": float(gain), "coast": int(coast)}


def parse_tracking(text: str) -> dict[str, Any]:
    """Tracker settings from ``"gain=0.2,coast=3"`` (``""``: the defaults), checked.

    :raises ValueError: an item that is not ``key=number``, or settings that are not valid
    """
    settings: dict[str, Any] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = item.partition("=")
        try:
            settings[key.strip()] = float(value) if sep else None
        except ValueError:
            raise ValueError(f"tracking setting {item!r}: expected key=number") from None
        if not sep:
            raise ValueError(f"tracking setting {item!r}: expected key=number")
    checked = tracking_settings(settings)
    assert checked is not None
    return checked


class EntityTracker:
    """Tracks of the opponents and teammates in ``entities`` observations (module docstring).

    :param gain: the smallest gain of the update (1: the last detection, no filtering)
    :param coast: steps a track is kept without a detection
    """

    def __init__(self, gain: float = 0.2, coast: int = 3) -> None:
        settings = tracking_settings({"gain": gain, "coast": coast})
        assert settings is not None
        self.gain, self.coast = settings["gain"], settings["coast"]
        self._tracks: np.ndarray | None = None  # (n, S, 13) slots, egocentric
        self._age = np.zeros((0, 0), dtype=np.int64)  # steps since detected; -1: no track
        self._count = np.zeros((0, 0), dtype=np.int64)  # detections so far

    def reset(self) -> None:
        """Forget every track."""
        self._tracks = None

    def __call__(self, obs: np.ndarray, starts: np.ndarray | None = None) -> np.ndarray:
        """(n, 13 + 13 S) observations with the tracks in place of the detections.

        :param obs: (n, 13 + 13 S) this step's ``entities`` observations, one row per agent
        :param starts: (n,) rows whose episode starts at this step (None: none)
        """
        obs = np.asarray(obs, dtype=np.float32)
        n, width = obs.shape
        if width <= ENTITY_OWN or (width - ENTITY_OWN) % ENTITY_SLOT:
            raise ValueError(f"the tracker needs entities observations (13 + 13 S numbers), got {width}")
        S = (width - ENTITY_OWN) // ENTITY_SLOT
        if self._tracks is None or self._tracks.shape[:2] != (n, S):
            self._tracks = np.zeros((n, S, ENTITY_SLOT))
            self._age = np.full((n, S), -1, dtype=np.int64)
            self._count = np.zeros((n, S), dtype=np.int64)
        starts = np.zeros(n, dtype=np.bool_) if starts is None else np.asarray(starts, dtype=np.bool_)
        out = obs.copy()
        _track(
            np.ascontiguousarray(obs),
            starts.reshape(n),
            self._tracks,
            self._age,
            self._count,
            self.gain,
            self.coast,
            1.0 / STEPS_PER_SECOND,
            out,
        )
        return out


@njit(cache=True)
def _track(
    obs: np.ndarray,
    starts: np.ndarray,
    tracks: np.ndarray,
    age: np.ndarray,
    count: np.ndarray,
    gain: float,
    coast: int,
    dt: float,
    out: np.ndarray,
) -> None:
    n, S = age.shape
    k7, k8 = TRACKED_KINDS
    claimed = np.zeros(S, dtype=np.bool_)
    order = np.empty(2 * S, dtype=np.int64)
    dist = np.empty(2 * S)
    for i in range(n):
        own = obs[i, :ENTITY_OWN]
        vx_a, vy_a, r_a = own[4], own[5], own[3]
        if starts[i]:
            age[i, :] = -1
        for j in range(S):  # predict (velocities are per second: one step is dt of them)
            if age[i, j] >= 0:
                tracks[i, j, 0] += (tracks[i, j, 5] - vx_a) * dt
                tracks[i, j, 1] += (tracks[i, j, 6] - vy_a) * dt
                age[i, j] += 1
            claimed[j] = False
        for k in range(S):  # associate and update, detections closest first
            base = ENTITY_OWN + ENTITY_SLOT * k
            slot = obs[i, base : base + ENTITY_SLOT]
            if slot[_MASK] < 0.5 or (slot[k7] < 0.5 and slot[k8] < 0.5):
                continue
            best, best_d = -1, np.inf
            for j in range(S):
                if age[i, j] < 0 or claimed[j]:
                    continue
                t = tracks[i, j]
                if (t[k7] > 0.5) != (slot[k7] > 0.5) or abs(t[4] - slot[4]) > RADIUS_TOLERANCE:
                    continue
                # the track's prediction used its last velocity; the detection's is this step's
                px = t[0] + (slot[5] - t[5]) * dt
                py = t[1] + (slot[6] - t[6]) * dt
                d = np.hypot(px - slot[0], py - slot[1])
                if d <= best_d:
                    best, best_d = j, d
            if best < 0:  # a new track, in a free place
                for j in range(S):
                    if age[i, j] < 0:
                        best = j
                        break
                if best < 0:
                    continue
                tracks[i, best, :] = slot
                count[i, best] = 1
            else:
                t = tracks[i, best]
                px = t[0] + (slot[5] - t[5]) * dt
                py = t[1] + (slot[6] - t[6]) * dt
                count[i, best] += 1
                g = max(1.0 / count[i, best], gain)
                t[:] = slot
                t[0] = px + g * (slot[0] - px)
                t[1] = py + g * (slot[1] - py)
            age[i, best] = 0
            claimed[best] = True
        live = 0
        for j in range(S):
            if age[i, j] > coast:
                age[i, j] = -1
            if age[i, j] >= 0:
                t = tracks[i, j]
                d = np.hypot(t[0], t[1])
                t[2] = d
                t[3] = d - t[4] - r_a
                order[live] = j  # >= 0: a track
                dist[live] = d
                live += 1
        pad = -1
        for k in range(S):  # targets as observed; the first empty slot is the padding
            base = ENTITY_OWN + ENTITY_SLOT * k
            slot = obs[i, base : base + ENTITY_SLOT]
            if slot[_MASK] < 0.5:
                if pad < 0:
                    pad = k
            elif slot[k7] < 0.5 and slot[k8] < 0.5 and live < 2 * S:
                order[live] = -1 - k  # < 0: slot k as observed
                dist[live] = slot[2]
                live += 1
        row = out[i]
        w = ENTITY_OWN
        for q in np.argsort(dist[:live], kind="mergesort")[:S]:  # closest first, ties in order
            src = order[q]
            if src >= 0:
                row[w : w + ENTITY_SLOT] = tracks[i, src]
            else:
                base = ENTITY_OWN + ENTITY_SLOT * (-1 - src)
                row[w : w + ENTITY_SLOT] = obs[i, base : base + ENTITY_SLOT]
            w += ENTITY_SLOT
        while w < row.shape[0]:  # padding (the observation had at least as many empty slots)
            base = ENTITY_OWN + ENTITY_SLOT * pad
            row[w : w + ENTITY_SLOT] = obs[i, base : base + ENTITY_SLOT]
            w += ENTITY_SLOT
