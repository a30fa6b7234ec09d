"""Planners as team policies: RRT* / RRTConnect replanning (OMPL), ORCA, and the MPC reference.

Each planner is a :class:`~sb3_robosoccer.sim.policy.TeamPolicy`: called once per step
with the observations and the :class:`~sb3_robosoccer.sim.world.WorldState` of every world
(or ``act(state)`` with the state alone), it returns (B, A, 2) actions. Like the learned
policy, it plans for each agent on its own, treating obstacles, teammates in play and
unassigned targets as discs.

- :class:`~sb3_robosoccer.planners.orca.ORCAPolicy` (``orca``): ORCA, compiled with
  numba (a core dependency), no extra dependency.
- :class:`~sb3_robosoccer.planners.rrtstar.RRTStarPolicy` (``rrtstar``, ``rrtconnect``):
  replanning with OMPL at every step; needs the ``classical`` extra
  (``pip install "sb3-robosoccer[classical]"``).
- :class:`~sb3_robosoccer.planners.mpc.MPCPolicy` (``mpc``): sampling model-predictive
  control that rolls candidates out with the world's own transition. It knows the
  opponents' rules: an oracle reference for how much a planner can gain, not a fair
  competitor.
- :class:`~sb3_robosoccer.planners.greedy.GreedyPolicy` (``greedy``): the MPC cut to one
  step over the straight line and 16 fixed headings, also an oracle; the expert that
  :class:`~sb3_robosoccer.dagger.DAgger` distils into the heading policy.

:func:`planner_options` turns ``key=value`` strings (the CLI's ``--planner-option``) into
keyword arguments of a planner's class, typed by its signature.
"""

from __future__ import annotations

import inspect
import types
import typing
from collections.abc import Sequence
from typing import Any, Literal

from sb3_robosoccer.sim.domains import DomainConfig

__all__ = [
    "PLANNERS",
    "MissingExtraError",
    "SEEDED_PLANNERS",
    "make_planner",
    "planner_class",
    "planner_options",
]

PLANNERS = ("orca", "rrtstar", "rrtconnect", "mpc", "greedy")

#: Planners that take a seed (``make_planner(seed=...)``, the CLI's ``--planner-seed``).
SEEDED_PLANNERS = ("rrtstar", "rrtconnect", "mpc")

#: Constructor arguments set otherwise than by options: by make_planner's own arguments.
_NOT_OPTIONS = {
    "domain": "--domain",
    "seed": "--planner-seed",
    "time_limit_ms": "--planning-ms",
    "planner": "--policy",
}


class MissingExtraError(RuntimeError):
    """A planner needs an optional dependency that is not installed."""


def make_planner(
    name: str, domain: str | DomainConfig, planning_ms: float | None = None, seed: int = 0, **options: Any
) -> Any:
    """The planner ``name`` (one of :data:`PLANNERS`) as a team policy for ``domain``.

    :param planning_ms: RRT* / RRTConnect: the planning time per decision, milliseconds
        (``None``: stop at the first solution); not used by ORCA, MPC or greedy
    :param seed: RRT* / RRTConnect / MPC: mixed into the seed of every plan
    :param options: further keyword arguments of the planner's class
    :raises MissingExtraError: OMPL is not installed
    :raises ValueError: an unknown name, or options the planner does not take
    """
    cls = planner_class(name)
    if planning_ms is not None and name not in ("rrtstar", "rrtconnect"):
        raise ValueError(f"a planning time goes with rrtstar or rrtconnect, not {name}")
    if name in ("orca", "greedy"):
        return cls(domain, **options)
    if name == "mpc":
        return cls(domain, seed=seed, **options)
    return cls(domain, planner=name, time_limit_ms=planning_ms, seed=seed, **options)


def planner_class(name: str) -> type:
    """The class behind planner ``name``.

    :raises MissingExtraError: OMPL is not installed (rrtstar, rrtconnect)
    :raises ValueError: an unknown name
    """
    if name == "orca":
        from sb3_robosoccer.planners.orca import ORCAPolicy

        return ORCAPolicy
    if name == "mpc":
        from sb3_robosoccer.planners.mpc import MPCPolicy

        return MPCPolicy
    if name == "greedy":
        from sb3_robosoccer.planners.greedy import GreedyPolicy

        return GreedyPolicy
    if name in ("rrtstar", "rrtconnect"):
        try:
            from sb3_robosoccer.planners.rrtstar import RRTStarPolicy
        except ImportError as exc:
            raise MissingExtraError(
                f'--policy {name} needs OMPL, which is not installed: pip install "sb3-robosoccer[classical]"'
            ) from exc
        return RRTStarPolicy
    raise ValueError(f"unknown planner {name!r}: expected one of {', '.join(PLANNERS)}")


def planner_options(name: str, items: Sequence[str]) -> dict[str, Any]:
    """Keyword arguments of planner ``name``'s class from ``key=value`` strings.

    Each value is converted to the type of the argument in the class's signature: an
    integer, a number, ``true``/``false``, one of a ``Literal``'s strings, or ``none``
    where ``None`` is allowed. Ranges are the class's to check.

    :raises MissingExtraError: the planner's optional dependency is not installed
    :raises ValueError: a malformed item, an unknown key, a key given twice, a value of the
        wrong type
    """
    cls = planner_class(name)
    hints = typing.get_type_hints(cls.__init__)
    known = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    options: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise ValueError(f"planner option {item!r}: expected key=value")
        if key not in known:
            choices = ", ".join(k for k in known if k not in _NOT_OPTIONS)
            raise ValueError(f"unknown planner option {key!r} for {name}: expected one of {choices}")
        if key in _NOT_OPTIONS:
            raise ValueError(f"planner option {key!r}: set it with {_NOT_OPTIONS[key]}")
        if key in options:
            raise ValueError(f"planner option {key!r} given twice")
        options[key] = _convert(key, raw.strip(), hints.get(key, str))
    return options


def _convert(key: str, raw: str, hint: Any) -> Any:
    """``raw`` as a value of type ``hint`` (int, float, bool, str, Literal, X | None)."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        if raw.lower() in ("none", "null"):
            if type(None) in args:
                return None
        inner = [a for a in args if a is not type(None)]
        return _convert(key, raw, inner[0] if len(inner) == 1 else str)
    if typing.get_origin(hint) is Literal:
        if raw not in [str(a) for a in args]:
            raise ValueError(f"planner option {key}={raw!r}: expected one of {', '.join(map(str, args))}")
        return raw
    if hint is bool:
        if raw.lower() in ("true", "yes", "on", "1"):
            return True
        if raw.lower() in ("false", "no", "off", "0"):
            return False
        raise ValueError(f"planner option {key}={raw!r}: expected true or false")
    if hint in (int, float):
        try:
            value = hint(raw)
        except ValueError:
            kind = "an integer" if hint is int else "a number"
            raise ValueError(f"planner option {key}={raw!r}: expected {kind}") from None
        if hint is float and value != value:
            raise ValueError(f"planner option {key}={raw!r}: expected a number")
        return value
    return raw
