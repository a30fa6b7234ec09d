"""Training configs: the schema (:class:`TrainConfig`), reading a YAML file with ``--set``
overrides, validation into one-line errors, and the schedules (``lin_X``,
:class:`LinearDecay`) a config's hyperparameters may name.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_robosoccer.common.config import ConfigError, apply_overrides, build_config, plain, read_yaml
from sb3_robosoccer.dagger import DAgger
from sb3_robosoccer.envs.multi_vec_env import common_layout, split_worlds
from sb3_robosoccer.policies import EXTRACTORS, POLICIES, TARGET_INDICES
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, domain_to_dict, load_domain

__all__ = [
    "ALGORITHMS",
    "SCHEDULED",
    "LinearDecay",
    "TrainConfig",
    "builtin_train_config",
    "builtin_train_configs",
    "load_train_config",
    "parse_train_config",
]

#: Algorithms a config can name.
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {
    "batch_mean_reinforce": BatchMeanREINFORCE,
    "ppo": PPO,
    "dagger": DAgger,
}

#: The names a config gives ``policy_kwargs.activation_fn`` and ``optimizer_class``.
ACTIVATIONS = {"tanh": th.nn.Tanh, "relu": th.nn.ReLU, "elu": th.nn.ELU, "leaky_relu": th.nn.LeakyReLU}
OPTIMIZERS = {
    "adam": th.optim.Adam,
    "adamw": th.optim.AdamW,
    "sgd": th.optim.SGD,
    "rmsprop": th.optim.RMSprop,
}
# Constructor arguments a config does not set: the trainer passes them.
_RESERVED = {"self", "policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs"}


@dataclass(frozen=True)
class TrainConfig:
    """A training run (``configs/train/*.yaml``).

    :param algorithm: ``"batch_mean_reinforce"``, ``"ppo"`` or ``"dagger"`` (imitation of the MPC)
    :param domain: a domain name, the path to a domain YAML file, or a domain mapping
    :param domain_overrides: changes to the domain (``{observation: {mode: relative}}``);
        with ``domains``, to every one of them
    :param domains: several domains to train one policy on, each with a weight
        (``{simple: 1, dynamic: 1, agile: 2}``), or a weight and changes of its own
        applied after ``domain_overrides`` (``{agile: {weight: 2, overrides: {reward:
        {collision_penalty: 3}}}}``: :func:`domain_entry`): ``n_envs`` worlds split among them by
        weight, one observation layout padded to the largest
        (:class:`~sb3_robosoccer.envs.multi_vec_env.MultiDomainVecEnv`); ``domain`` is
        then unused
    :param n_envs: worlds stepped together (the native batched VecEnv)
    :param training_steps: training steps (one rollout and its update each; see
        :mod:`sb3_robosoccer.training.run`)
    :param seed: seeds the algorithm (Python, numpy, torch) and the environments
    :param checkpoint_every: write a checkpoint every this many training steps
    :param log_interval: write the logs every this many training steps
    :param policy: the policy alias (``"MlpPolicy"``)
    :param hyperparams: constructor arguments of the algorithm (``learning_rate``, ...);
        ``learning_rate``, ``clip_range`` and ``clip_range_vf`` also take rl-zoo3's
        ``lin_X``: from X linearly down to 0 at the end of the run (:class:`LinearDecay`)
    :param policy_kwargs: arguments of the policy; ``activation_fn``,
        ``optimizer_class`` and ``features_extractor_class`` by name (``tanh``, ``relu``;
        ``adam``, ``adamw``, ``sgd``; ``deepsets``, ``attention``, ``graph``: the set and
        graph extractors of :mod:`sb3_robosoccer.policies`, with the ``entities``
        observation mode), ``features_extractor_kwargs`` as a mapping
    :param device: torch device (``"cpu"``: the small MLPs are fastest there); one this
        torch does not have (``cuda`` on a CPU build) is an error, and ``auto`` is
        recorded in ``config.yaml`` as the device chosen
    :param torch_threads: torch's CPU threads during the run (1: the small MLPs train
        several times faster on one thread than on two, docs/performance.md)
    :param max_wall_time_s: stop at the first training-step boundary after this many
        seconds of training (``None``: no limit), for comparisons at equal wall time
    :param team: train every agent of every world at once, through the team VecEnv
        (:func:`~sb3_robosoccer.envs.make_team_vec_env`; one shared policy): ``n_envs``
        worlds give ``n_envs * n_agents`` slots, each a learner's env (with several
        ``domains``, each domain's share of the worlds times its agents:
        :class:`~sb3_robosoccer.envs.multi_vec_env.MultiDomainVecEnv` with ``team``). ``False``: agent 0
        of each world learns while its teammates follow the baseline. ``"opponents"``
        (a domain with ``obstacle_control: external``): the opponents learn, one slot per
        opponent, with the opponents' observations and the pursuit reward
    :param partner_model: the other team's model file while one team learns: the agents'
        with ``team: opponents`` (``"default"``: the embedded default model), the external
        opponents' with ``team: true``; ``None``: the straight-line rules
        (:mod:`sb3_robosoccer.agents.opponents`)
    :param init_model: start from the policy weights of this model file (``"default"``:
        the embedded model) instead of a fresh initialisation, as rl-zoo3's
        ``--trained-agent``: the policy class, its settings (``policy_kwargs``) and the
        observation must be the model's; the optimizer starts fresh. ``None``: a fresh policy
    """

    algorithm: Literal["batch_mean_reinforce", "ppo", "dagger"] = "batch_mean_reinforce"
    domain: str | dict[str, Any] = "simple"
    domain_overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    domains: dict[str, Any] = dataclasses.field(default_factory=dict)
    n_envs: int = 1
    training_steps: int = 4000
    seed: int = 10
    checkpoint_every: int = 500
    log_interval: int = 100
    policy: str = "MlpPolicy"
    hyperparams: dict[str, Any] = dataclasses.field(default_factory=dict)
    policy_kwargs: dict[str, Any] = dataclasses.field(default_factory=dict)
    device: str = "cpu"
    max_wall_time_s: float | None = None
    torch_threads: int = 1
    team: bool | Literal["opponents"] = False
    partner_model: str | None = None
    init_model: str | None = None

    @property
    def algorithm_class(self) -> type[BaseAlgorithm]:
        return ALGORITHMS[self.algorithm]

    def domain_configs(self) -> list[tuple[DomainConfig, float]]:
        """The domains trained on and their weights, with ``domain_overrides`` applied and
        (several domains) one observation layout
        (:func:`~sb3_robosoccer.envs.multi_vec_env.common_layout`)."""
        items = list(self.domains.items()) if self.domains else [(self.domain, 1.0)]
        configs, weights = [], []
        for name, entry in items:
            weight, own = domain_entry(entry)
            config = load_domain(name)
            for changes in (self.domain_overrides, own):
                if changes:
                    config = config.replace(**changes)
            configs.append(config)
            weights.append(weight)
        if len(configs) > 1:
            configs = common_layout(configs)
        return list(zip(configs, weights, strict=True))

    def domain_config(self) -> DomainConfig:
        """The domain trained on (the first of ``domains``, with the shared layout)."""
        return self.domain_configs()[0][0]

    @property
    def n_steps(self) -> int:
        default = inspect.signature(self.algorithm_class.__init__).parameters["n_steps"].default
        return int(self.hyperparams.get("n_steps", default))

    @property
    def n_slots(self) -> int:
        """The learner's envs: ``n_envs``, times the domain's agents with ``team`` (with
        several domains, each domain's worlds times its agents)."""
        if self.team == "opponents":
            return self.n_envs * self.domain_config().n_obstacles
        if not self.team:
            return self.n_envs
        configs, weights = zip(*self.domain_configs(), strict=True)
        counts = split_worlds(list(weights), self.n_envs)  # one domain: all n_envs
        return int(sum(int(n) * c.n_agents for n, c in zip(counts, configs, strict=True)))

    @property
    def total_timesteps(self) -> int:
        return self.training_steps * self.n_steps * self.n_slots

    def resolved(self) -> dict[str, Any]:
        """Plain data with the domain inline: what ``config.yaml`` of a run holds (with
        ``domains``, their names or paths and weights as given, and the overrides)."""
        data = plain(self)
        if self.domains:
            return data
        data["domain"] = domain_to_dict(self.domain_config())
        data["domain_overrides"] = {}
        return data


def domain_entry(entry: float | Mapping[str, Any]) -> tuple[float, dict[str, Any]]:
    """A ``domains`` entry's weight and its own changes to the domain: a number is a weight
    with no changes; a mapping ``{weight: W, overrides: {...}}`` (weight 1 when left out)
    changes the domain after ``domain_overrides``, a section's keys one by one
    (:meth:`~sb3_robosoccer.sim.domains.DomainConfig.replace`)."""
    if isinstance(entry, Mapping):
        return entry.get("weight", 1.0), dict(entry.get("overrides", {}))
    return entry, {}


_MINIMA = {
    "n_envs": (1, True),
    "training_steps": (1, True),
    "seed": (0, True),
    "checkpoint_every": (1, True),
    "log_interval": (1, True),
    "max_wall_time_s": (0, False),
    "torch_threads": (1, True),
}
#: Upper bounds: SB3 seeds numpy's legacy generator, which takes 32 bits.
_MAXIMA = {"seed": 2**32 - 1}


def _validate(config: TrainConfig, source: str) -> TrainConfig:
    def err(key: str, message: str) -> ConfigError:
        return ConfigError(f"{source}: {key}: {message}", key=key)

    for key, maximum in _MAXIMA.items():
        if getattr(config, key) > maximum:
            raise err(key, f"must be <= {maximum}, got {getattr(config, key)}")
    for name, entry in config.domains.items():
        key = f"domains.{name}"
        if isinstance(entry, Mapping):
            unknown = sorted(set(entry) - {"weight", "overrides"})
            if unknown:
                raise err(f"{key}.{unknown[0]}", "unknown key (expected weight, overrides)")
            if not isinstance(entry.get("overrides", {}), Mapping):
                raise err(f"{key}.overrides", f"must be a mapping, got {entry['overrides']!r}")
            key += ".weight"
        weight, _ = domain_entry(entry)
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
            raise err(key, f"must be a weight > 0, got {weight!r}")
    try:
        domain = config.domain_config()
    except DomainError as exc:
        raise err("domains" if config.domains else "domain", str(exc)) from None
    if len(config.domains) > 1 and config.team == "opponents":
        raise err("domains", "opponents learn in one domain (team: opponents)")
    if len(config.domains) > 1 and config.partner_model is not None:
        raise err("partner_model", "goes with one domain, not several")
    if len(config.domains) > config.n_envs:
        raise err("domains", f"{len(config.domains)} domains need n_envs >= {len(config.domains)}")
    if config.team == "opponents" and domain.obstacle_control != "external":
        raise err("team", "opponents learn only in a domain with obstacle_control: external")
    if config.partner_model is not None and not (
        config.team == "opponents" or domain.obstacle_control == "external"
    ):
        raise err("partner_model", "needs team: opponents, or team: true with external opponents")
    params = inspect.signature(config.algorithm_class.__init__).parameters
    for key, value in config.hyperparams.items():
        if key not in params or key in _RESERVED:
            allowed = ", ".join(sorted(set(params) - _RESERVED - {"_init_setup_model"}))
            raise err(f"hyperparams.{key}", f"unknown for {config.algorithm} (expected one of {allowed})")
        if key in SCHEDULED and isinstance(value, str):
            start = linear_start(value)
            if start is None:
                raise err(f"hyperparams.{key}", f"must be a number or lin_<number > 0>, got {value!r}")
            if config.algorithm == "batch_mean_reinforce" and (
                config.hyperparams.get("advantage", "branch") == "episode"
            ):
                raise err(f"hyperparams.{key}", "lin_ needs a known run length: not with advantage: episode")
        elif key == "learning_rate" and (
            isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0
        ):
            raise err("hyperparams.learning_rate", f"must be a number > 0 or lin_<number>, got {value!r}")
    _check_device(config.device, err)
    if config.policy not in config.algorithm_class.policy_aliases and config.policy not in POLICIES:
        allowed = [*config.algorithm_class.policy_aliases, *POLICIES]
        raise err("policy", f"must be one of {', '.join(allowed)}")
    if config.policy in POLICIES and "target_indices" not in config.policy_kwargs:
        mode = config.domain_config().observation.mode
        if mode not in TARGET_INDICES:
            raise err(
                "policy",
                f"{config.policy} reads the target's offset from the observation: use the "
                f"{' or '.join(TARGET_INDICES)} observation mode, not {mode!r}",
            )
    tables = (
        ("activation_fn", ACTIVATIONS),
        ("optimizer_class", OPTIMIZERS),
        ("features_extractor_class", EXTRACTORS),
    )
    for key, table in tables:
        if key in config.policy_kwargs and config.policy_kwargs[key] not in table:
            raise err(f"policy_kwargs.{key}", f"must be one of {', '.join(table)}")
    return config


def _check_device(device: str, err: Callable[[str, str], ConfigError]) -> None:
    """The device exists here: SB3 would fall back to the CPU without a word."""
    if device == "auto":  # SB3's: CUDA if there is one
        return
    try:
        kind = th.device(device).type
    except (RuntimeError, TypeError, ValueError):
        raise err("device", f"not a torch device: {device!r} (cpu, cuda, cuda:0, auto)") from None
    if kind == "cuda" and not th.cuda.is_available():
        raise err("device", f"{device!r}, but this torch ({th.__version__}) sees no CUDA device; use cpu")
    if kind == "mps" and not (getattr(th.backends, "mps", None) and th.backends.mps.is_available()):
        raise err("device", f"{device!r}, but this torch sees no MPS device; use cpu")
    if kind not in ("cpu", "cuda", "mps"):
        raise err("device", f"{device!r}: training runs on cpu, cuda or mps")


def parse_train_config(data: Any, source: str) -> TrainConfig:
    """Validate a mapping into a :class:`TrainConfig` (one-line :class:`ConfigError`)."""
    if isinstance(data, Mapping) and "algorithm" in data and data["algorithm"] not in ALGORITHMS:
        raise ConfigError(
            f"{source}: algorithm: unknown algorithm {data['algorithm']!r} "
            f"(expected one of {', '.join(ALGORITHMS)})",
            key="algorithm",
        )
    return _validate(build_config(TrainConfig, data, source, _MINIMA), source)


def builtin_train_config(name: str) -> Path:
    """The path of a shipped training config (``paper``, ``default``, ``ppo``)."""
    return Path(str(resources.files("sb3_robosoccer.configs").joinpath("train", f"{name}.yaml")))


def _override_for(key: str | None, overrides: Sequence[str]) -> str | None:
    """The last ``--set`` item that set ``key``, a key above it or one below it."""
    if key is None:
        return None
    for item in reversed(overrides):
        set_key = item.partition("=")[0].strip()
        if key == "domain" and set_key.split(".")[0] in ("domain", "domain_overrides"):
            return item  # the domain is validated whole
        if set_key == key or set_key.startswith(key + ".") or key.startswith(set_key + "."):
            return item
    return None


def builtin_train_configs() -> list[str]:
    """The names of the shipped training configs, sorted."""
    folder = resources.files("sb3_robosoccer.configs").joinpath("train")
    return sorted(p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_train_config(path: str | Path, overrides: Sequence[str] = ()) -> TrainConfig:
    """Read, override (``key.sub=value``) and validate a training config file.

    An error about a key an override set names the override (``--set bogus=1: bogus:
    unknown key``), not the file.
    """
    data = read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: (top level): must be a mapping, got {type(data).__name__}")
    if overrides:
        data = apply_overrides(data, overrides)
    try:
        return parse_train_config(data, str(path))
    except ConfigError as exc:
        item = _override_for(exc.key, overrides)
        prefix = f"{path}: "
        if item is None or not str(exc).startswith(prefix):
            raise
        raise ConfigError(f"--set {item}: {str(exc)[len(prefix) :]}", key=exc.key) from None


# -- schedules ---------------------------------------------------------------------------------
#: Hyperparameters that take a schedule in a config: ``lin_X`` (:class:`LinearDecay`).
SCHEDULED = ("learning_rate", "clip_range", "clip_range_vf")


@dataclass(frozen=True)
class LinearDecay:
    """rl-zoo3's ``lin_X``: ``start`` times SB3's progress remaining, which SB3 moves after
    each rollout, so the u-th of N training steps runs at ``X (1 - u / N)``, down to 0 at
    the last (a resumed run continues the same line). Picklable: saved with the model."""

    start: float

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining


def linear_start(value: str) -> float | None:
    """X of ``lin_X`` (X a number > 0), else None."""
    if not value.startswith("lin_"):
        return None
    try:
        start = float(value[len("lin_") :])
    except ValueError:
        return None
    return start if start > 0 and np.isfinite(start) else None
