"""Training runs: a validated YAML config in, a run folder out (``robosoccer train``).

A run folder holds::

    config.yaml          the resolved config (every default filled in, the domain inline)
    model.zip            the final model (SB3 ``save``; load with the algorithm's ``load``)
    checkpoints/step_000500.zip         the model after 500 training steps
    checkpoints/step_000500.state.pkl   what else a bit-exact resume needs (RNG states,
                                        the environment, the step count)
    progress.csv         SB3's CSV log; events.out.tfevents.*: TensorBoard
    manifest.json        the command, its arguments and its files (``"complete"`` once
                         model.zip is written); the run holds ``.robosoccer.lock``
                         while it trains (:mod:`sb3_robosoccer.common.outputs`)

A *training step* is one iteration of the on-policy loop: one rollout, then its update.
For BatchMeanREINFORCE in branch mode that is one gradient update from ``n_steps``
decisions of each of the ``n_envs`` worlds (the paper: ``n_steps = 1``, one Adam step per
decision); for PPO one rollout of ``n_steps x n_envs`` env steps and its epochs. So
``total_timesteps = training_steps * n_steps * n_envs`` (times the agents of a world with
``team: true``, where every agent of every world is one of the learner's envs); in
BatchMeanREINFORCE's episode
mode, where a training step is K whole episodes, the run stops after ``training_steps``
updates.

Every file is written atomically; an interrupted run (Ctrl-C) finishes the training step
in progress, writes a checkpoint and raises :class:`TrainingInterrupted`, and
:func:`train` with ``resume=True`` continues from the last checkpoint to the same
weights as an uninterrupted run with the same seed.
"""

from __future__ import annotations

import csv
import dataclasses
import inspect
import random
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import cloudpickle
import numpy as np
import torch as th
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import CSVOutputFormat, Logger, make_output_format
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer.common.config import ConfigError, apply_overrides, build_config, plain, read_yaml
from sb3_robosoccer.common.fileio import atomic_path, check_folder
from sb3_robosoccer.common.outputs import MANIFEST, OutputFolder, sigint_handled_by
from sb3_robosoccer.dagger import DAgger
from sb3_robosoccer.envs.multi_vec_env import common_layout, make_multi_vec_env
from sb3_robosoccer.envs.team_vec_env import make_team_vec_env
from sb3_robosoccer.envs.vec_env import make_vec_env
from sb3_robosoccer.policies import EXTRACTORS, POLICIES, TARGET_INDICES
from sb3_robosoccer.reinforce import BatchMeanREINFORCE
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, domain_to_dict, load_domain

__all__ = [
    "ALGORITHMS",
    "TrainConfig",
    "TrainResult",
    "TrainingInterrupted",
    "build_model",
    "load_train_config",
    "train",
]

#: Algorithms a config can name.
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {
    "batch_mean_reinforce": BatchMeanREINFORCE,
    "ppo": PPO,
    "dagger": DAgger,
}

_ACTIVATIONS = {"tanh": th.nn.Tanh, "relu": th.nn.ReLU, "elu": th.nn.ELU, "leaky_relu": th.nn.LeakyReLU}
_OPTIMIZERS = {
    "adam": th.optim.Adam,
    "adamw": th.optim.AdamW,
    "sgd": th.optim.SGD,
    "rmsprop": th.optim.RMSprop,
}
# Constructor arguments a config does not set: the trainer passes them.
_RESERVED = {"self", "policy", "env", "seed", "device", "verbose", "tensorboard_log", "policy_kwargs"}


class TrainingInterrupted(Exception):
    """Training stopped on request (Ctrl-C); ``checkpoint`` is where it was saved."""

    def __init__(self, checkpoint: Path) -> None:
        super().__init__(f"interrupted: checkpoint saved to {checkpoint}")
        self.checkpoint = checkpoint


@dataclass(frozen=True)
class TrainConfig:
    """A training run (``configs/train/*.yaml``).

    :param algorithm: ``"batch_mean_reinforce"``, ``"ppo"`` or ``"dagger"`` (imitation of the MPC)
    :param domain: a domain name, the path to a domain YAML file, or a domain mapping
    :param domain_overrides: changes to the domain (``{observation: {mode: relative}}``);
        with ``domains``, to every one of them
    :param domains: several domains to train one policy on, each with a weight
        (``{simple: 1, dynamic: 1, agile: 2}``): ``n_envs`` worlds split among them by
        weight, one observation layout padded to the largest
        (:class:`~sb3_robosoccer.envs.multi_vec_env.MultiDomainVecEnv`); ``domain`` is
        then unused
    :param n_envs: worlds stepped together (the native batched VecEnv)
    :param training_steps: training steps (one rollout and its update each; see the module)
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
        worlds give ``n_envs * n_agents`` slots, each a learner's env. ``False``: agent 0
        of each world learns while its teammates follow the baseline. ``"opponents"``
        (a domain with ``obstacle_control: external``): the opponents learn, one slot per
        opponent, with the opponents' observations and the pursuit reward
    :param partner_model: the other team's model file while one team learns: the agents'
        with ``team: opponents`` (``"default"``: the embedded default model), the external
        opponents' with ``team: true``; ``None``: the straight-line rules
        (:mod:`sb3_robosoccer.agents.opponents`)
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

    @property
    def algorithm_class(self) -> type[BaseAlgorithm]:
        return ALGORITHMS[self.algorithm]

    def domain_configs(self) -> list[tuple[DomainConfig, float]]:
        """The domains trained on and their weights, with ``domain_overrides`` applied and
        (several domains) one observation layout
        (:func:`~sb3_robosoccer.envs.multi_vec_env.common_layout`)."""
        items = list(self.domains.items()) if self.domains else [(self.domain, 1.0)]
        configs = [load_domain(d) for d, _ in items]
        if self.domain_overrides:
            configs = [c.replace(**self.domain_overrides) for c in configs]
        if len(configs) > 1:
            configs = common_layout(configs)
        return list(zip(configs, [w for _, w in items], strict=True))

    def domain_config(self) -> DomainConfig:
        """The domain trained on (the first of ``domains``, with the shared layout)."""
        return self.domain_configs()[0][0]

    @property
    def n_steps(self) -> int:
        default = inspect.signature(self.algorithm_class.__init__).parameters["n_steps"].default
        return int(self.hyperparams.get("n_steps", default))

    @property
    def n_slots(self) -> int:
        """The learner's envs: ``n_envs``, times the domain's agents with ``team``."""
        if self.team == "opponents":
            return self.n_envs * self.domain_config().n_obstacles
        return self.n_envs * (self.domain_config().n_agents if self.team else 1)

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
    try:
        domain = config.domain_config()
    except DomainError as exc:
        raise err("domains" if config.domains else "domain", str(exc)) from None
    for name, weight in config.domains.items():
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
            raise err(f"domains.{name}", f"must be a weight > 0, got {weight!r}")
    if len(config.domains) > 1 and config.team:
        raise err("domains", "several domains train one agent per world (team: false)")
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
            start = _linear_start(value)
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
        ("activation_fn", _ACTIVATIONS),
        ("optimizer_class", _OPTIMIZERS),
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


# -- model ----------------------------------------------------------------------------------
def _policy_kwargs(config: TrainConfig) -> dict[str, Any]:
    kwargs = dict(config.policy_kwargs)
    if "activation_fn" in kwargs:
        kwargs["activation_fn"] = _ACTIVATIONS[kwargs["activation_fn"]]
    if "optimizer_class" in kwargs:
        kwargs["optimizer_class"] = _OPTIMIZERS[kwargs["optimizer_class"]]
    if "features_extractor_class" in kwargs:
        kwargs["features_extractor_class"] = EXTRACTORS[kwargs["features_extractor_class"]]
    if config.policy in POLICIES:
        kwargs.setdefault("target_indices", TARGET_INDICES[config.domain_config().observation.mode])
    return kwargs


def build_env(config: TrainConfig) -> VecEnv:
    """The batched VecEnv of the run's domain, seeded with the run's seed (``team``: the
    team VecEnv, every agent a slot)."""
    if config.team:
        domain, side = config.domain_config(), "opponents" if config.team == "opponents" else "agents"
        partner = None
        if config.partner_model is not None:
            from sb3_robosoccer.agents.opponents import state_policy

            partner = state_policy(
                config.partner_model, domain, "agents" if side == "opponents" else "opponents"
            )
        return make_team_vec_env(
            domain,
            n_envs=config.n_envs,
            seed=config.seed,
            team=side,  # type: ignore[arg-type]
            agent_policy=partner if side == "opponents" else None,
            opponent_policy=partner if side == "agents" else None,
        )
    if len(config.domains) > 1:
        configs, weights = zip(*config.domain_configs(), strict=True)
        return make_multi_vec_env(
            list(configs), n_envs=config.n_envs, seed=config.seed, weights=list(weights)
        )
    return make_vec_env(config.domain_config(), n_envs=config.n_envs, seed=config.seed)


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


def _linear_start(value: str) -> float | None:
    """X of ``lin_X`` (X a number > 0), else None."""
    if not value.startswith("lin_"):
        return None
    try:
        start = float(value[len("lin_") :])
    except ValueError:
        return None
    return start if start > 0 and np.isfinite(start) else None


def build_model(config: TrainConfig, env: VecEnv, tensorboard_log: str | None = None) -> BaseAlgorithm:
    """A fresh model of the configured algorithm on ``env`` (``lin_X`` values as :class:`LinearDecay`)."""
    hyperparams = {
        key: LinearDecay(_linear_start(value)) if key in SCHEDULED and isinstance(value, str) else value
        for key, value in config.hyperparams.items()
    }
    return config.algorithm_class(
        POLICIES.get(config.policy, config.policy),
        env,
        seed=config.seed,
        device=config.device,
        tensorboard_log=tensorboard_log,
        policy_kwargs=_policy_kwargs(config) or None,
        **hyperparams,
    )


# -- checkpoints -------------------------------------------------------------------------------
_NOT_STATE = ("venv", "class_attributes")  # a VecEnvWrapper's link and its cached class members


def _env_layers(env: VecEnv) -> Iterator[VecEnv]:
    while True:
        yield env
        if not hasattr(env, "venv"):
            return
        env = env.venv


def env_snapshot(env: VecEnv) -> list[dict[str, Any]]:
    """The state of a VecEnv and its wrappers (the attributes of every layer)."""
    return [{k: v for k, v in vars(layer).items() if k not in _NOT_STATE} for layer in _env_layers(env)]


def env_restore(env: VecEnv, snapshot: list[dict[str, Any]]) -> None:
    """Put a snapshot back into a VecEnv built the same way (same wrappers)."""
    layers = list(_env_layers(env))
    if len(layers) != len(snapshot):
        raise ValueError("the environment does not have the checkpoint's wrappers")
    for layer, state in zip(layers, snapshot, strict=True):
        vars(layer).update(state)


def checkpoint_name(step: int) -> str:
    return f"step_{step:06d}"


def list_checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """``(training step, model path)`` of every complete checkpoint, in order."""
    found = []
    for path in (run_dir / "checkpoints").glob("step_*.zip"):
        try:
            step = int(path.stem.split("_")[1])
        except (IndexError, ValueError):
            continue
        if path.with_suffix(".state.pkl").is_file():
            found.append((step, path))
    return sorted(found)


def _save_checkpoint(model: BaseAlgorithm, run_dir: Path, step: int) -> Path:
    path = run_dir / "checkpoints" / f"{checkpoint_name(step)}.zip"
    extra = {
        "training_step": step,
        "torch_rng": th.get_rng_state(),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "generators": {k: v for k, v in vars(model).items() if isinstance(v, np.random.Generator)},
        "env": env_snapshot(model.get_env()),
        # What the model file leaves out and the algorithm needs to go on (DAgger's dataset).
        "algorithm": model.checkpoint_state() if hasattr(model, "checkpoint_state") else None,
    }
    with atomic_path(path.with_suffix(".state.pkl")) as tmp:
        tmp.write_bytes(cloudpickle.dumps(extra))
    with atomic_path(path) as tmp:
        model.save(tmp)
    return path


def _load_checkpoint(config: TrainConfig, path: Path) -> tuple[BaseAlgorithm, int]:
    try:
        extra = cloudpickle.loads(path.with_suffix(".state.pkl").read_bytes())
        env = build_env(config)
        env_restore(env, extra["env"])
        model = config.algorithm_class.load(path, env=env, device=config.device, force_reset=False)
    except Exception as exc:  # a truncated or foreign file: say which
        raise ConfigError(f"{path}: cannot resume from this checkpoint: {exc}") from None
    # load() reseeds everything with the run's seed (the env's next reset included): put
    # back the states of the moment.
    env_restore(model.get_env(), extra["env"])
    th.set_rng_state(extra["torch_rng"])
    np.random.set_state(extra["numpy_rng"])
    random.setstate(extra["python_rng"])
    for name, generator in extra["generators"].items():
        setattr(model, name, generator)
    if extra.get("algorithm") is not None:
        model.restore_checkpoint_state(extra["algorithm"])
    return model, int(extra["training_step"])


# -- logging and progress ---------------------------------------------------------------------
class _AppendingCSV(CSVOutputFormat):
    """SB3's CSV writer, but appending to an existing ``progress.csv`` (for resumes)."""

    def __init__(self, filename: str) -> None:
        path = Path(filename)
        header = path.read_text(encoding="utf-8").splitlines()[:1] if path.exists() else []
        # r+ so that SB3's header rewrite (seek(0), write) overwrites in place, as with w+.
        self.file = open(filename, "r+t" if header else "w+t", encoding="utf-8")  # noqa: SIM115
        self.file.seek(0, 2)
        self.keys = header[0].split(",") if header and header[0] else []
        self.separator = ","
        self.quotechar = '"'


class _RunLogger(Logger):
    """SB3's logger, counting ``time/iterations`` from the training step a run resumed at
    (``learn()`` counts its own iterations from 1)."""

    iteration_offset = 0

    def record(self, key: str, value: Any, exclude: str | tuple[str, ...] | None = None) -> None:
        if key == "time/iterations":
            value = value + self.iteration_offset
        super().record(key, value, exclude)


def _logger(run_dir: Path, verbose: bool, start: int = 0) -> Logger:
    formats = [_AppendingCSV(str(run_dir / "progress.csv")), make_output_format("tensorboard", str(run_dir))]
    if verbose:
        formats.append(make_output_format("stdout", str(run_dir)))
    logger = _RunLogger(str(run_dir), formats)
    logger.iteration_offset = start
    return logger


def _trim_progress(path: Path, num_timesteps: int) -> None:
    """Drop the rows of ``progress.csv`` logged after a checkpoint (a run killed before
    its next one): the resumed run logs those updates again. A torn last line goes too."""
    if not path.is_file():
        return
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    tail = lines.pop()  # "" after a complete last line, else a torn one
    if not lines:
        return
    header = lines[0].split(",")
    if "time/total_timesteps" not in header:
        return
    column = header.index("time/total_timesteps")
    kept = [lines[0]]
    for line in lines[1:]:
        cells = next(csv.reader([line]), [])
        try:
            if float(cells[column]) > num_timesteps:
                continue
        except (IndexError, ValueError):
            pass  # a row without the count (SB3 leaves cells empty): keep it
        kept.append(line)
    if len(kept) == len(lines) and not tail:
        return
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(kept) + "\n", encoding="utf-8")


class _EndOfRun(Exception):
    """Raised at a training-step boundary to end ``learn()`` there (target or time reached)."""


class _RunCallback(BaseCallback):
    """Counts training steps; checkpoints; stops at the target or on Ctrl-C; reports progress."""

    def __init__(
        self,
        run_dir: Path,
        start: int,
        target: int,
        every: int,
        progress: Callable[[int, int, dict[str, float]], None] | None,
    ) -> None:
        super().__init__()
        self.run_dir, self.step, self.target, self.every = run_dir, start, target, every
        self.progress = progress
        self.deadline = float("inf")
        self.stop_requested = False
        self._first = True
        self.last_checkpoint: Path | None = None

    def _on_rollout_start(self) -> None:
        # A rollout starts after the previous training step's update: a clean boundary.
        if self._first:
            self._first = False
        else:
            self.step += 1
            if self.step % self.every == 0 or self.step >= self.target:
                self.last_checkpoint = _save_checkpoint(self.model, self.run_dir, self.step)
            if self.progress is not None:
                self.progress(self.step, self.target, self._stats())
        out_of_time = time.perf_counter() > self.deadline
        if self.step >= self.target or out_of_time or self.stop_requested:
            if self.last_checkpoint is None or self.last_checkpoint.stem != checkpoint_name(self.step):
                self.last_checkpoint = _save_checkpoint(self.model, self.run_dir, self.step)
            if self.stop_requested and self.step < self.target and not out_of_time:
                raise TrainingInterrupted(self.last_checkpoint)
            self.target = self.step
            raise _EndOfRun

    def _on_step(self) -> bool:
        return True

    def _stats(self) -> dict[str, float]:
        buf = self.model.ep_info_buffer
        if buf:
            return {"ep_rew_mean": float(np.mean([e["r"] for e in buf]))}
        return {}


@contextmanager
def _sigint_requests_stop(callback: _RunCallback) -> Iterator[None]:
    """The first Ctrl-C asks for a clean stop; a second one interrupts at once."""

    def handler(signum: int, frame: Any) -> None:
        if callback.stop_requested:
            raise KeyboardInterrupt
        callback.stop_requested = True

    with sigint_handled_by(handler):
        yield


# -- the run -----------------------------------------------------------------------------------
@dataclass
class TrainResult:
    """What a finished run produced."""

    run_dir: Path
    model_path: Path
    training_steps: int
    num_timesteps: int
    wall_time_s: float


#: What a run folder holds (the module docstring); anything else is someone else's.
RUN_FILES = ("config.yaml", "model.zip", "checkpoints", "progress.csv")


def _foreign_files(run_dir: Path) -> list[str]:
    """Names in ``run_dir`` that a training run does not write (results, say), sorted."""
    if not run_dir.is_dir():
        return []
    return sorted(
        p.name
        for p in run_dir.iterdir()
        if p.name not in (*RUN_FILES, MANIFEST) and not p.name.startswith(("events.out.tfevents.", "."))
    )


def _log_last_step(model: BaseAlgorithm, step: int) -> None:
    """Write what the last update logged, whatever ``log_interval``: SB3 dumps before an
    update, so a run's last update (a whole short run) would never reach the logs."""
    if getattr(model.logger, "name_to_value", None) and getattr(model, "ep_info_buffer", None) is not None:
        model.dump_logs(step - getattr(model.logger, "iteration_offset", 0))


def _write_yaml(path: Path, data: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def train(
    config: TrainConfig | None,
    run_dir: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[int, int, dict[str, float]], None] | None = None,
    verbose: bool = False,
    manifest_args: Mapping[str, Any] | None = None,
    say: Callable[[str], None] | None = None,
) -> TrainResult:
    """Train one run into ``run_dir``, holding its lock (:mod:`sb3_robosoccer.common.outputs`).

    :param config: the run's config; with ``resume`` it may be ``None`` (read from
        ``run_dir/config.yaml``)
    :param resume: continue from the last checkpoint of ``run_dir``
    :param force: start over in a folder that already holds a finished run
    :param progress: called after every training step with (step, target, stats)
    :param verbose: also log to stdout (SB3's table)
    :param manifest_args: the arguments the run's manifest records (default: ``resume``, ``force``)
    :param say: called with a line for the user (what ``force`` removed)
    :raises ConfigError: a bad config, a finished run or a folder holding other files (results)
        without ``force``, nothing to resume
    :raises NotAFolderError: ``run_dir`` or a folder above it is a file
    :raises FolderBusyError: another command is writing ``run_dir``
    :raises TrainingInterrupted: Ctrl-C; a checkpoint was written
    """
    run_dir = check_folder(run_dir)
    args = {"resume": resume, "force": force} if manifest_args is None else manifest_args
    with OutputFolder(
        run_dir, "train", args, in_place=RUN_FILES, force=force and not resume, say=say
    ) as folder:
        return _train(folder, config, run_dir, resume, force, progress, verbose)


def _train(
    folder: OutputFolder,
    config: TrainConfig | None,
    run_dir: Path,
    resume: bool,
    force: bool,
    progress: Callable[[int, int, dict[str, float]], None] | None,
    verbose: bool,
) -> TrainResult:
    # Before any model is built: torch's orthogonal init (a QR) differs with the thread
    # count, so the same seed gives the same weights only with the same threads.
    config_threads = config.torch_threads if config is not None else None
    if config_threads is not None:
        th.set_num_threads(config_threads)
    if resume:
        if not (run_dir / "config.yaml").is_file():
            raise ConfigError(f"{run_dir}: nothing to resume: no config.yaml")
        config = parse_train_config(read_yaml(run_dir / "config.yaml"), str(run_dir / "config.yaml"))
        checkpoints = list_checkpoints(run_dir)
        if not checkpoints:
            raise ConfigError(f"{run_dir}: nothing to resume: no checkpoint")
        model, start = _load_checkpoint(config, checkpoints[-1][1])
        # A run killed after a checkpoint logged updates that the resumed run logs again.
        _trim_progress(run_dir / "progress.csv", int(model.num_timesteps))
        folder.start()
    else:
        assert config is not None
        if (run_dir / "model.zip").exists() and not force:
            raise ConfigError(f"{run_dir}: holds a finished run (model.zip); pass --force to overwrite it")
        if list_checkpoints(run_dir) and not force:
            raise ConfigError(
                f"{run_dir}: holds an unfinished run; continue it with --resume {run_dir}, or pass --force"
            )
        foreign = _foreign_files(run_dir)
        if foreign and not force:
            raise ConfigError(
                f"{run_dir}: holds files that are not a training run's ({', '.join(foreign)}); "
                "choose another folder, or pass --force to write beside them"
            )
        # The model first: a config that cannot build one leaves the folder as it was.
        try:
            model = build_model(config, build_env(config))
        except (TypeError, ValueError, AssertionError) as exc:  # SB3 checks its arguments so
            raise ConfigError(f"cannot build the {config.algorithm} model: {exc}") from None
        # Recorded in the saved model, so evaluation can rebuild the observations.
        model.robosoccer_observation = config.domain_config().observation_layout()
        folder.start()  # with force: the earlier set goes (a run's files, or another command's)
        if force:
            for old in run_dir.glob("events.out.tfevents.*"):
                old.unlink()
        resolved = config.resolved()
        if config.device == "auto":  # what it ran on, not what SB3 was asked to choose
            resolved["device"] = str(model.device)
        _write_yaml(run_dir / "config.yaml", resolved)
        start = 0
        _save_checkpoint(model, run_dir, 0)  # the untrained policy: learning curves start here
    th.set_num_threads(config.torch_threads)  # (again: a resumed run reads its config above)
    model.set_logger(_logger(run_dir, verbose, start))
    callback = _RunCallback(run_dir, start, config.training_steps, config.checkpoint_every, progress)
    remaining = (config.training_steps - start) * config.n_steps * config.n_slots
    if getattr(model, "advantage", "branch") == "episode":  # variable-length steps: the callback stops it
        remaining = (config.training_steps - start) * 10**9
    began = time.perf_counter()
    if config.max_wall_time_s is not None:
        callback.deadline = began + config.max_wall_time_s
    with _sigint_requests_stop(callback):
        if remaining > 0:
            try:
                model.learn(
                    remaining,
                    callback=callback,
                    log_interval=config.log_interval,
                    reset_num_timesteps=not resume,
                )
            except _EndOfRun:
                pass
            except TrainingInterrupted:
                _log_last_step(model, callback.step)
                model.logger.close()
                raise
    # learn() ends after the last update, before the next rollout: count it.
    if callback.step < callback.target:
        callback.step += 1
        callback.last_checkpoint = _save_checkpoint(model, run_dir, callback.step)
        if progress is not None:
            progress(callback.step, config.training_steps, callback._stats())
    _log_last_step(model, callback.step)
    with atomic_path(run_dir / "model.zip") as tmp:
        model.save(tmp)
    model.logger.close()
    folder.commit(in_place=sorted(p.name for p in run_dir.glob("events.out.tfevents.*")))
    return TrainResult(
        run_dir, run_dir / "model.zip", callback.step, int(model.num_timesteps), time.perf_counter() - began
    )
