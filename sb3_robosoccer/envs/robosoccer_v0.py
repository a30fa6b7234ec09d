"""The PettingZoo environment, in PettingZoo's layout: ``robosoccer_v0.parallel_env(...)``.

>>> from sb3_robosoccer import robosoccer_v0
>>> env = robosoccer_v0.parallel_env(domain="large")  # agent_0 .. agent_2
>>> aec = robosoccer_v0.env(domain="large")  # the same, as an AEC env (parallel_to_aec)

Importable without PettingZoo; the constructors need the ``team`` extra and say so.
"""

from __future__ import annotations

from typing import Any

from sb3_robosoccer.planners import MissingExtraError

__all__ = ["env", "parallel_env", "raw_env"]

_MISSING = 'PettingZoo is not installed: pip install "sb3-robosoccer[team]"'


def _parallel_class() -> Any:
    try:
        from sb3_robosoccer.envs.pettingzoo_env import RoboSoccerParallelEnv
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.split(".")[0] == "pettingzoo":
            raise MissingExtraError(_MISSING) from None
        raise
    return RoboSoccerParallelEnv


def parallel_env(domain: Any = "simple", render_mode: str | None = None) -> Any:
    """The :class:`~sb3_robosoccer.envs.pettingzoo_env.RoboSoccerParallelEnv` of ``domain``."""
    return _parallel_class()(domain, render_mode=render_mode)


raw_env = parallel_env


def env(domain: Any = "simple", render_mode: str | None = None) -> Any:
    """The same environment as an AEC env (PettingZoo's ``parallel_to_aec``)."""
    parallel = parallel_env(domain, render_mode=render_mode)
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel)
