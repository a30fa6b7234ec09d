"""Classical planners as team policies: RRT* / RRTConnect replanning (OMPL) and ORCA.

Each planner is a :class:`~sb3_robosoccer.evaluation.TeamPolicy`: called once per step
with the observations and the :class:`~sb3_robosoccer.world.WorldState` of every world,
it returns (B, A, 2) actions. Like the learned policy, it plans for each agent on its
own, treating obstacles, teammates in play and unassigned targets as discs.

- :class:`~sb3_robosoccer.planners.orca.ORCAPolicy` (``orca``): ORCA, compiled with
  numba (a core dependency), no extra dependency.
- :class:`~sb3_robosoccer.planners.rrtstar.RRTStarPolicy` (``rrtstar``, ``rrtconnect``):
  replanning with OMPL at every step; needs the ``classical`` extra
  (``pip install "sb3-robosoccer[classical]"``).
"""

from __future__ import annotations

from typing import Any

from sb3_robosoccer.domains import DomainConfig

__all__ = ["PLANNERS", "MissingExtraError", "make_planner"]

PLANNERS = ("orca", "rrtstar", "rrtconnect")


class MissingExtraError(RuntimeError):
    """A planner needs an optional dependency that is not installed."""


def make_planner(
    name: str, domain: str | DomainConfig, planning_ms: float | None = None, seed: int = 0, **options: Any
) -> Any:
    """The planner ``name`` (one of :data:`PLANNERS`) as a team policy for ``domain``.

    :param planning_ms: RRT* / RRTConnect: the planning time per decision, milliseconds
        (``None``: stop at the first solution); not used by ORCA
    :param seed: RRT* / RRTConnect: mixed into the seed of every plan
    :param options: further keyword arguments of the planner's class
    :raises MissingExtraError: OMPL is not installed
    :raises ValueError: an unknown name, or options the planner does not take
    """
    if name == "orca":
        from sb3_robosoccer.planners.orca import ORCAPolicy

        if planning_ms is not None:
            raise ValueError("a planning time goes with rrtstar or rrtconnect, not orca")
        return ORCAPolicy(domain, **options)
    if name in ("rrtstar", "rrtconnect"):
        try:
            from sb3_robosoccer.planners.rrtstar import RRTStarPolicy
        except ImportError as exc:
            raise MissingExtraError(
                f'--policy {name} needs OMPL, which is not installed: pip install "sb3-robosoccer[classical]"'
            ) from exc
        return RRTStarPolicy(domain, planner=name, time_limit_ms=planning_ms, seed=seed, **options)
    raise ValueError(f"unknown planner {name!r}: expected one of {', '.join(PLANNERS)}")
