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
import re
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from sb3_robosoccer.config import ConfigError, build_config, plain, read_yaml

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


class DomainError(ConfigError):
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

    :param name: the domain's name, a plain identifier (letters, digits, ``_`` and ``-``,
        at most 64; it names output folders such as ``results/eval/NAME``); defaults to
        the file's stem with other characters replaced by ``_``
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


#: What a domain's name may be: it becomes part of output paths.
NAME_PATTERN = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")


def _plain_name(stem: str) -> str:
    """A file's stem made a valid name (``my domain.v2`` -> ``my_domain_v2``)."""
    name = re.sub(r"[^A-Za-z0-9_-]", "_", stem)[:64]
    return name if NAME_PATTERN.fullmatch(name) else f"_{name}"[:64]


def parse_domain(data: Mapping[str, Any], source: str = "<domain>") -> DomainConfig:
    """Validate a mapping (as read from YAML) into a :class:`DomainConfig`.

    :param data: the mapping; missing keys take the simple domain's values
    :param source: where it came from, for error messages (a file name)
    :raises DomainError: on an unknown key, a wrong type or an out-of-range value
    """
    try:
        config: DomainConfig = build_config(DomainConfig, data, source, _MINIMA)
    except ConfigError as exc:
        raise DomainError(str(exc)) from None
    if not NAME_PATTERN.fullmatch(config.name):
        raise DomainError(
            f"{source}: name: must be a plain name (letters, digits, _ and -, at most 64), "
            f"got {config.name!r}"
        )
    f = config.field
    if 2 * f.spawn_margin >= min(f.length, f.width):
        raise DomainError(f"{source}: field.spawn_margin: leaves no room to spawn inside the field")
    return config


def domain_to_dict(config: DomainConfig) -> dict[str, Any]:
    """The config as plain YAML-ready data (ranges as lists)."""
    return plain(config)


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
        path, text = f"{domain}.yaml", _builtin_path(domain).read_text(encoding="utf-8")
        stem = domain
    else:
        path, text = Path(domain), None
        if path.suffix.lower() not in (".yaml", ".yml") and not path.exists():
            raise DomainError(
                f"unknown domain {str(domain)!r}: expected one of "
                f"{', '.join(BUILTIN_DOMAINS)} or a path to a YAML file"
            )
        if not path.is_file():
            raise DomainError(f"{path}: no such domain file")
        stem = path.stem
    try:
        data = read_yaml(path, text)
    except ConfigError as exc:
        raise DomainError(str(exc)) from None
    if data is None:
        data = {}
    if isinstance(data, Mapping) and "name" not in data:
        data = {**data, "name": _plain_name(stem)}
    return parse_domain(data, source=str(path))
