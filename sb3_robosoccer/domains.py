"""Domain configurations: what a problem of a domain looks like.

A domain is plain data read from YAML (``configs/domains/*.yaml`` or any user file of
the same schema) into a frozen, validated :class:`DomainConfig`. Every key has a
default, the value ``../shared/SPEC.md`` pins for the simple domain, so a user file
only names what it changes. Validation is strict: an unknown key, a wrong type, a
negative count or radius, an empty or inverted range raises :class:`DomainError`,
whose one-line message names the file and the key.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml

__all__ = [
    "BUILTIN_DOMAINS",
    "DomainConfig",
    "DomainError",
    "FieldConfig",
    "ObservationConfig",
    "RewardConfig",
    "domain_to_dict",
    "load_domain",
    "parse_domain",
]

#: Domains shipped with the package (``configs/domains/NAME.yaml``).
BUILTIN_DOMAINS: tuple[str, ...] = ("simple", "dynamic", "large")


class DomainError(ValueError):
    """A domain could not be found, read or validated. The message is one line."""


Range = tuple[float, float]


@dataclass(frozen=True)
class FieldConfig:
    """The playing field, a rectangle ``[0, length] x [0, width]`` in metres.

    :param length: extent along x (RoboCup SSL division B: 9 m)
    :param width: extent along y (6 m)
    :param spawn_margin: agents, obstacles and targets spawn at least this far from the edge
    """

    length: float = 9.0
    width: float = 6.0
    spawn_margin: float = 0.3


@dataclass(frozen=True)
class ObservationConfig:
    """What an agent observes.

    :param mode: ``"paper"``: the paper's features ``[x_a, y_a, x_t, y_t] + N x [x_o, y_o,
        r_o, d_o]`` (4 + 4N numbers); ``"relative"``: egocentric features (see
        :mod:`sb3_robosoccer.observation`)
    :param n_closest: N, the number of closest obstacle entities observed
    """

    mode: Literal["paper", "relative"] = "paper"
    n_closest: int = 10


@dataclass(frozen=True)
class RewardConfig:
    """The per-agent, per-step reward.

    :param mode: ``"paper"``: eq. 1, ``-alpha D(u, v) + sum_i g(D(u, o_i), r_i)``;
        ``"score"``: aligned with the score metric, ``target_bonus`` per target reached,
        ``-collision_penalty`` per step in collision, plus ``progress_weight`` times the
        progress toward the target in units of the agent's step length
    :param alpha: weight of the distance to the current target (paper: 10)
    :param beta1: weight of the clearance to an obstacle entity when clear (paper: 1)
    :param beta2: weight of the penetration into an obstacle entity (paper: 100)
    :param target_bonus: score mode, reward per target reached
    :param collision_penalty: score mode, penalty per step in collision
    :param progress_weight: score mode, reward per step length of progress to the target
    """

    mode: Literal["paper", "score"] = "paper"
    alpha: float = 10.0
    beta1: float = 1.0
    beta2: float = 100.0
    target_bonus: float = 10.0
    collision_penalty: float = 1.0
    progress_weight: float = 1.0


@dataclass(frozen=True)
class DomainConfig:
    """A domain: how problems are drawn and how the world behaves (``SPEC.md``).

    :param name: the domain's name (defaults to the file's stem)
    :param n_agents: A, teammates controlled by the planner
    :param n_targets: M, targets; every agent visits all M in its own random order
    :param n_obstacles: O, opponents (circular keep-out discs)
    :param obstacle_motion: ``"static"`` or ``"chase"`` (each obstacle moves straight at
        one agent, drawn at reset, by that agent's step length)
    :param horizon: T, steps before the episode is truncated (one step is 0.1 s)
    :param field: the playing field
    :param agent_radius: ``[lo, hi]``, each agent's collision radius drawn uniformly
    :param agent_speed: ``[lo, hi]``, each agent's maximum step length (m per step)
    :param obstacle_radius: ``[lo, hi]``, each obstacle's keep-out radius
    :param target_radius: the radius of every target
    :param observation: observation mode and N
    :param reward: reward mode and coefficients
    """

    name: str = "simple"
    n_agents: int = 1
    n_targets: int = 3
    n_obstacles: int = 10
    obstacle_motion: Literal["static", "chase"] = "static"
    horizon: int = 200
    field: FieldConfig = dataclasses.field(default_factory=FieldConfig)
    agent_radius: Range = (0.09, 0.15)
    agent_speed: Range = (0.15, 0.25)
    obstacle_radius: Range = (0.2, 0.5)
    target_radius: float = 0.25
    observation: ObservationConfig = dataclasses.field(default_factory=ObservationConfig)
    reward: RewardConfig = dataclasses.field(default_factory=RewardConfig)

    def replace(self, **changes: Any) -> DomainConfig:
        """A copy with fields changed, validated like a loaded file.

        A mapping given for a nested section (``observation={"n_closest": 5}``) changes
        only the keys it names.
        """
        data = domain_to_dict(self)
        for key, value in changes.items():
            if isinstance(value, Mapping) and isinstance(data.get(key), dict):
                data[key] = {**data[key], **value}
            else:
                data[key] = value
        return parse_domain(data, source=f"domain {self.name!r}")


# Lower bounds checked after the types: (minimum, inclusive).
_MINIMA: dict[str, tuple[float, bool]] = {
    "n_agents": (1, True),
    "n_targets": (1, True),
    "n_obstacles": (0, True),
    "horizon": (1, True),
    "field.length": (0, False),
    "field.width": (0, False),
    "field.spawn_margin": (0, True),
    "agent_radius": (0, False),
    "agent_speed": (0, False),
    "obstacle_radius": (0, False),
    "target_radius": (0, False),
    "observation.n_closest": (1, True),
    "reward.alpha": (0, True),
    "reward.beta1": (0, True),
    "reward.beta2": (0, True),
    "reward.target_bonus": (0, True),
    "reward.collision_penalty": (0, True),
    "reward.progress_weight": (0, True),
}


def _check_value(value: Any, hint: Any, key: str, err: typing.Callable[[str, str], DomainError]) -> Any:
    origin = typing.get_origin(hint)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, key, err)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise err(key, f"must be one of {', '.join(map(str, choices))}, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise err(key, f"must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise err(key, f"must be a number, got {value!r}")
        if not math.isfinite(value):
            raise err(key, f"must be finite, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str) or not value:
            raise err(key, f"must be a non-empty string, got {value!r}")
        return value
    if hint == Range or (origin is tuple and typing.get_args(hint) == (float, float)):
        if isinstance(value, bool) or isinstance(value, (int, float)):
            value = [value, value]
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise err(key, f"must be a range [lo, hi], got {value!r}")
        lo, hi = (_check_value(v, float, key, err) for v in value)
        if lo > hi:
            raise err(key, f"range is inverted: lo {lo} > hi {hi}")
        return (lo, hi)
    raise TypeError(f"unsupported config type {hint!r} for {key}")  # pragma: no cover


def _build(cls: Any, data: Any, prefix: str, err: typing.Callable[[str, str], DomainError]) -> Any:
    if isinstance(data, cls):
        data = dataclasses.asdict(data)
    if not isinstance(data, Mapping):
        raise err(prefix or "(top level)", f"must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            raise err(where, f"unknown key (expected one of {', '.join(sorted(names))})")
    values = {}
    for name in names & set(data):
        key = f"{prefix}.{name}" if prefix else name
        values[name] = _check_value(data[name], hints[name], key, err)
        if key in _MINIMA:
            minimum, inclusive = _MINIMA[key]
            parts = values[name] if isinstance(values[name], tuple) else (values[name],)
            if any(p < minimum or (p == minimum and not inclusive) for p in parts):
                bound = f">= {minimum}" if inclusive else f"> {minimum}"
                raise err(key, f"must be {bound}, got {data[name]!r}")
    return cls(**values)


def parse_domain(data: Mapping[str, Any], source: str = "<domain>") -> DomainConfig:
    """Validate a mapping (as read from YAML) into a :class:`DomainConfig`.

    :param data: the mapping; missing keys take the simple domain's values
    :param source: where it came from, for error messages (a file name)
    :raises DomainError: on an unknown key, a wrong type or an out-of-range value
    """

    def err(key: str, message: str) -> DomainError:
        return DomainError(f"{source}: {key}: {message}")

    config: DomainConfig = _build(DomainConfig, data, "", err)
    f = config.field
    if 2 * f.spawn_margin >= min(f.length, f.width):
        raise err("field.spawn_margin", "leaves no room to spawn inside the field")
    return config


def domain_to_dict(config: DomainConfig) -> dict[str, Any]:
    """The config as plain YAML-ready data (ranges as lists)."""

    def plain(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        if isinstance(value, tuple):
            return list(value)
        return value

    return plain(dataclasses.asdict(config))


def _builtin_path(name: str) -> Any:
    return resources.files("sb3_robosoccer.configs").joinpath("domains", f"{name}.yaml")


def load_domain(domain: str | Path | DomainConfig | Mapping[str, Any]) -> DomainConfig:
    """Resolve a domain given by name, by YAML path, as a mapping or as a config.

    :param domain: ``"simple"``, ``"dynamic"``, ``"large"``, a path to a YAML file of the
        same schema, a mapping of that schema, or a :class:`DomainConfig` (returned as is)
    :raises DomainError: the domain is unknown, the file is missing or malformed, or a
        value is invalid; the message names the file and the key
    """
    if isinstance(domain, DomainConfig):
        return domain
    if isinstance(domain, Mapping):
        return parse_domain(domain)
    if isinstance(domain, str) and domain in BUILTIN_DOMAINS:
        text = _builtin_path(domain).read_text(encoding="utf-8")
        source, stem = f"{domain}.yaml", domain
    else:
        path = Path(domain)
        if path.suffix.lower() not in (".yaml", ".yml") and not path.exists():
            raise DomainError(
                f"unknown domain {str(domain)!r}: expected one of "
                f"{', '.join(BUILTIN_DOMAINS)} or a path to a YAML file"
            )
        if not path.is_file():
            raise DomainError(f"{path}: no such domain file")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise DomainError(f"{path}: cannot read: {exc}") from None
        source, stem = str(path), path.stem
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise DomainError(f"{source}: invalid YAML{where}: {problem}") from None
    if data is None:
        data = {}
    if isinstance(data, Mapping) and "name" not in data:
        data = {**data, "name": stem}
    return parse_domain(data, source=source)
