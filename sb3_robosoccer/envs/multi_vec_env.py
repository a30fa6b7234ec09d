"""Several domains in one SB3 VecEnv: one policy learns across them.

:class:`MultiDomainVecEnv` holds one :class:`~sb3_robosoccer.envs.vec_env.RoboSoccerVecEnv`
(a batched world) per domain and splits its ``n_envs`` among them by weight (largest
remainder, the domains' order breaking ties). Sub-environments ``0 .. n_0 - 1`` are the
first domain's, and so on; each part steps as one batch.

Every domain is given the same observation layout (:func:`common_layout`): the first
domain's mode and N, and in ``entities`` mode as many slots as the domain with the most
entities has, so that the smaller domains' observations are padded (mask 0) and all
parts share one observation space (the union of their bounds) and one network.

Seeding: ``seed(s)`` seeds sub-environment ``i`` with ``s + i``, as SB3 does. Beyond the
VecEnv API it offers the parts' batched ``score_actions`` (over the whole vector), and
``env_method("get_state" | "set_state" | "score_actions")`` per sub-environment, which is
what BatchMeanREINFORCE's branch and episode modes need.

With ``team=True`` every part is a team VecEnv
(:class:`~sb3_robosoccer.envs.team_vec_env.RoboSoccerTeamVecEnv`): ``n_envs`` worlds are
still split by weight, and every agent of every world is one slot, so the VecEnv has
``sum_d n_d A_d`` slots, the first domain's first. World ``b`` (counted over the parts)
gets seed ``s + b``, its slots sharing it, as in the team VecEnv. ``score_actions`` then
takes ``chosen`` (``scores_with_chosen``), and ``env_method`` offers what the team VecEnv
does (``get_state``, ``set_state``). The team VecEnv reports its episode statistics
itself: :func:`make_multi_vec_env` does not wrap it in ``VecMonitor``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_robosoccer.envs.team_vec_env import RoboSoccerTeamVecEnv
from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.problems import largest_remainder

__all__ = ["MultiDomainVecEnv", "common_layout", "make_multi_vec_env", "split_worlds"]


def common_layout(domains: Sequence[DomainConfig]) -> list[DomainConfig]:
    """The domains with one observation layout: the first's mode and N; in ``entities``
    mode the largest domain's slot count (``observation.max_entities`` if the first
    domain sets it)."""
    first = domains[0].observation
    change: dict[str, Any] = {"mode": first.mode, "n_closest": first.n_closest}
    if first.mode == "entities":
        change["max_entities"] = first.max_entities or max(d.n_entities for d in domains)
    return [d.replace(observation=change) for d in domains]


def split_worlds(weights: Sequence[float], n_envs: int) -> np.ndarray:
    """The worlds of every domain: one each, and the other ``n_envs - len(weights)`` by
    weight (largest remainder, the domains' order breaking ties)."""
    return largest_remainder([w / sum(weights) for w in weights], n_envs - len(weights)) + 1


class MultiDomainVecEnv(VecEnv):
    """``n_envs`` worlds split among several domains (see the module docstring).

    :param domains: a mapping of domain names, paths or registered env ids to weights, or
        a list of domains (names, paths, env ids or configs)
    :param n_envs: worlds in all (the sub-environments, or with ``team`` the worlds whose
        agents are the slots); every domain gets at least one
    :param weights: the list's weights (default: equal)
    :param team: every agent of every world a slot (the module docstring)
    """

    def __init__(
        self,
        domains: Mapping[str, float] | Sequence[Any],
        n_envs: int,
        weights: Sequence[float] | None = None,
        team: bool = False,
    ) -> None:
        if isinstance(domains, Mapping):
            items = list(domains.items())
        else:
            items = list(zip(domains, weights if weights is not None else [1.0] * len(domains), strict=True))
        if not items:
            raise ValueError("at least one domain is needed")
        weights = [float(w) for _, w in items]
        if min(weights) <= 0:
            raise ValueError(f"domain weights must be > 0, got {weights}")
        if n_envs < len(items):
            raise ValueError(f"n_envs ({n_envs}) must be at least the number of domains ({len(items)})")
        configs = common_layout([domain_config(d) for d, _ in items])
        counts = split_worlds(weights, n_envs)
        self.team = bool(team)
        part_class = RoboSoccerTeamVecEnv if self.team else RoboSoccerVecEnv
        self.parts: list[Any] = [part_class(c, int(n)) for c, n in zip(configs, counts, strict=True)]
        #: The first sub-environment (slot) of every part, and the first world.
        self.offsets = np.concatenate([[0], np.cumsum([p.num_envs for p in self.parts])]).astype(int)
        self.world_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        self.configs = configs
        low = np.min([p.observation_space.low for p in self.parts], axis=0)
        high = np.max([p.observation_space.high for p in self.parts], axis=0)
        super().__init__(
            int(self.offsets[-1]), spaces.Box(low, high, dtype=np.float32), self.parts[0].action_space
        )
        self.metadata = dict(self.parts[0].metadata)
        self.render_mode = None

    def _slices(self) -> list[slice]:
        return [slice(int(a), int(b)) for a, b in zip(self.offsets[:-1], self.offsets[1:], strict=True)]

    @property
    def scores_with_chosen(self) -> bool:
        """Whether :meth:`score_actions` takes ``chosen`` (the team parts do)."""
        return self.team

    def _locate(self, i: int) -> tuple[Any, int]:
        k = int(np.searchsorted(self.offsets, i, side="right") - 1)
        return self.parts[k], i - int(self.offsets[k])

    # -- VecEnv API ---------------------------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        seeds: list[None | int] = []
        for part, start in zip(self.parts, self.world_offsets[:-1], strict=True):
            seeds.extend(part.seed(None if seed is None else seed + int(start)))
        return seeds if seed is not None else [None] * self.num_envs

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        if isinstance(options, list):
            for part, sl in zip(self.parts, self._slices(), strict=True):
                part.set_options(options[sl])
        else:
            for part in self.parts:
                part.set_options(options)

    def reset(self) -> np.ndarray:
        obs = [part.reset() for part in self.parts]
        self.reset_infos = [info for part in self.parts for info in part.reset_infos]
        return np.concatenate(obs)

    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions)
        for part, sl in zip(self.parts, self._slices(), strict=True):
            part.step_async(actions[sl])

    def step_wait(self) -> VecEnvStepReturn:
        results = [part.step_wait() for part in self.parts]
        self.reset_infos = [info for part in self.parts for info in part.reset_infos]
        obs, rewards, dones, infos = zip(*results, strict=True)
        return (
            np.concatenate(obs),
            np.concatenate(rewards),
            np.concatenate(dones),
            [i for x in infos for i in x],
        )

    def close(self) -> None:
        for part in self.parts:
            part.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [image for part in self.parts for image in part.get_images()]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        out = []
        for i in self._get_indices(indices):
            part, j = self._locate(i)
            out.append(part.get_attr(attr_name, [j])[0])
        return out

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise AttributeError(f"MultiDomainVecEnv sub-environments have no settable attribute {attr_name!r}")

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any
    ) -> list[Any]:
        out = []
        for i in self._get_indices(indices):
            part, j = self._locate(i)
            out.extend(part.env_method(method_name, *method_args, indices=[j], **method_kwargs))
        return out

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def score_actions(
        self, actions: np.ndarray, chosen: np.ndarray | None = None, **kwargs: Any
    ) -> np.ndarray:
        """(num_envs, K) rewards of K candidate actions per sub-environment (each part's
        :meth:`~sb3_robosoccer.envs.vec_env.RoboSoccerVecEnv.score_actions`, or with
        ``team`` :meth:`~sb3_robosoccer.envs.team_vec_env.RoboSoccerTeamVecEnv.score_actions`,
        which takes ``chosen``: (num_envs,) the candidate each slot will play).

        :raises ValueError: ``chosen`` without ``team``
        """
        if chosen is not None and not self.team:
            raise ValueError("chosen goes with team=True (a single-agent part scores agent 0 alone)")
        actions = np.asarray(actions)
        scores = []
        for part, sl in zip(self.parts, self._slices(), strict=True):
            if chosen is not None:
                kwargs["chosen"] = np.asarray(chosen)[sl]
            scores.append(part.score_actions(actions[sl], **kwargs))
        return np.concatenate(scores)


def make_multi_vec_env(
    domains: Mapping[str, float] | Sequence[Any],
    n_envs: int,
    seed: int | None = 0,
    monitor: bool = True,
    weights: Sequence[float] | None = None,
    team: bool = False,
) -> VecEnv:
    """:class:`MultiDomainVecEnv`, seeded, in a ``VecMonitor`` (as :func:`make_vec_env`;
    with ``team`` never, since the team parts report their episodes themselves)."""
    venv: VecEnv = MultiDomainVecEnv(domains, n_envs, weights, team=team)
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv) if monitor and not team else venv
