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
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv
from sb3_robosoccer.sim.domains import DomainConfig, domain_config
from sb3_robosoccer.sim.problems import largest_remainder

__all__ = ["MultiDomainVecEnv", "common_layout", "make_multi_vec_env"]


def common_layout(domains: Sequence[DomainConfig]) -> list[DomainConfig]:
    """The domains with one observation layout: the first's mode and N; in ``entities``
    mode the largest domain's slot count (``observation.max_entities`` if the first
    domain sets it)."""
    first = domains[0].observation
    change: dict[str, Any] = {"mode": first.mode, "n_closest": first.n_closest}
    if first.mode == "entities":
        change["max_entities"] = first.max_entities or max(d.n_entities for d in domains)
    return [d.replace(observation=change) for d in domains]


class MultiDomainVecEnv(VecEnv):
    """``n_envs`` worlds split among several domains (see the module docstring).

    :param domains: a mapping of domain names, paths or registered env ids to weights, or
        a list of domains (names, paths, env ids or configs)
    :param n_envs: sub-environments in all; every domain gets at least one
    :param weights: the list's weights (default: equal)
    """

    def __init__(
        self,
        domains: Mapping[str, float] | Sequence[Any],
        n_envs: int,
        weights: Sequence[float] | None = None,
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
        counts = largest_remainder([w / sum(weights) for w in weights], n_envs - len(items)) + 1
        self.parts = [RoboSoccerVecEnv(c, int(n)) for c, n in zip(configs, counts, strict=True)]
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        self.configs = configs
        low = np.min([p.observation_space.low for p in self.parts], axis=0)
        high = np.max([p.observation_space.high for p in self.parts], axis=0)
        super().__init__(n_envs, spaces.Box(low, high, dtype=np.float32), self.parts[0].action_space)
        self.metadata = dict(self.parts[0].metadata)
        self.render_mode = None

    def _slices(self) -> list[slice]:
        return [slice(int(a), int(b)) for a, b in zip(self.offsets[:-1], self.offsets[1:], strict=True)]

    def _locate(self, i: int) -> tuple[RoboSoccerVecEnv, int]:
        k = int(np.searchsorted(self.offsets, i, side="right") - 1)
        return self.parts[k], i - int(self.offsets[k])

    # -- VecEnv API ---------------------------------------------------------------------
    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        for part, start in zip(self.parts, self.offsets[:-1], strict=True):
            part.seed(None if seed is None else seed + int(start))
        return [None if seed is None else seed + i for i in range(self.num_envs)]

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

    def score_actions(self, actions: np.ndarray, **kwargs: Any) -> np.ndarray:
        """(n_envs, K) rewards of K candidate actions per sub-environment (each part's
        :meth:`~sb3_robosoccer.envs.vec_env.RoboSoccerVecEnv.score_actions`)."""
        actions = np.asarray(actions)
        return np.concatenate(
            [
                part.score_actions(actions[sl], **kwargs)
                for part, sl in zip(self.parts, self._slices(), strict=True)
            ]
        )


def make_multi_vec_env(
    domains: Mapping[str, float] | Sequence[Any],
    n_envs: int,
    seed: int | None = 0,
    monitor: bool = True,
    weights: Sequence[float] | None = None,
) -> VecEnv:
    """:class:`MultiDomainVecEnv`, seeded, in a ``VecMonitor`` (as :func:`make_vec_env`)."""
    venv: VecEnv = MultiDomainVecEnv(domains, n_envs, weights)
    if seed is not None:
        venv.seed(seed)
    return VecMonitor(venv) if monitor else venv
