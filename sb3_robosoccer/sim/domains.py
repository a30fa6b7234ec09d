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

from sb3_robosoccer.common.config import ConfigError, build_config, plain, read_yaml
from sb3_robosoccer.common.memory import MemoryNeedError, check_memory

__all__ = [
    "BUILTIN_DOMAINS",
    "DomainConfig",
    "DomainError",
    "ENV_IDS",
    "FieldConfig",
    "OBSTACLE_MOTIONS",
    "PAPER_DOMAINS",
    "ObservationConfig",
    "RewardConfig",
    "domain_config",
    "domain_to_dict",
    "load_domain",
    "world_bytes",
    "parse_domain",
]

#: Domains shipped with the package (``configs/domains/NAME.yaml``): the paper's three,
#: then the ones beyond the paper.
BUILTIN_DOMAINS: tuple[str, ...] = ("simple", "dynamic", "large", "agile", "crowd", "agile_partial")
#: The paper's domains (the reproduction).
PAPER_DOMAINS: tuple[str, ...] = ("simple", "dynamic", "large")
#: The Gymnasium env ids the package registers (:func:`sb3_robosoccer.envs.register_envs`)
#: and the built-in domain each one loads; every entry point that takes a domain takes
#: them too, also as ``sb3_robosoccer:RoboSoccerLarge-v0``.
ENV_IDS: dict[str, str] = {
    "RoboSoccer-v0": "simple",
    "RoboSoccerNav-v0": "simple",  # the same env under the name the project's overview uses
    "RoboSoccerDynamic-v0": "dynamic",
    "RoboSoccerLarge-v0": "large",
    "RoboSoccerAgile-v0": "agile",
    "RoboSoccerCrowd-v0": "crowd",
    "RoboSoccerAgilePartial-v0": "agile_partial",
}
#: Opponent motions (:mod:`sb3_robosoccer.sim.world`), in the order of their kernel codes.
OBSTACLE_MOTIONS: tuple[str, ...] = ("static", "chase", "intercept", "patrol")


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
        :mod:`sb3_robosoccer.sim.observation`); ``"entities"``: the agent's own features and
        every entity of the domain (opponents, teammates in play, all targets) in padded
        slots with a mask, for set and graph policies
    :param n_closest: N, the number of closest obstacle entities observed (``paper``,
        ``relative``; and the entities the paper reward sums over, in every mode)
    :param max_entities: ``entities`` mode, the number of entity slots (``None``: every
        entity of the domain, ``n_obstacles + n_agents - 1 + n_targets``); more entities
        than slots keep the closest, fewer are padding
    :param sensing_radius: metres; an entity whose centre is farther than this from the
        agent is not seen: its slot is padding, as when fewer than N entities exist
        (``None``: the whole field is seen)
    :param noise_std: metres; the standard deviation of Gaussian noise added to each
        coordinate of every observed entity's position (its distance feature is taken
        from the noisy position); the agent's own position and its current target are
        exact. Seeded: the noise of a step is fixed by the episode's seed and problem,
        the step, the agent and the entity
    :param dropout: the probability that an entity goes unseen in a step (independent
        per step, agent and entity, seeded like the noise)

    Partial observability changes what the observation shows, never the world or the
    reward (the paper reward sums over the true N closest entities). Which entities fill
    the N slots is decided on true distances among the seen ones; the noise then moves
    their reported positions (:mod:`sb3_robosoccer.sim.observation`).
    """

    mode: Literal["paper", "relative", "entities"] = "paper"
    n_closest: int = 10
    max_entities: int | None = None
    sensing_radius: float | None = None
    noise_std: float = 0.0
    dropout: float = 0.0

    def layout(self) -> dict[str, Any]:
        """The settings that fix the observation vector's layout and meaning (what a model
        records of its training domain); partial observability is the domain's, not the
        model's."""
        if self.mode == "entities":
            return {"mode": self.mode, "max_entities": self.max_entities}
        return {"mode": self.mode, "n_closest": self.n_closest}

    @property
    def partial(self) -> bool:
        """Whether the agent sees less than the truth (a sensing radius, noise or dropout)."""
        return self.sensing_radius is not None or self.noise_std > 0 or self.dropout > 0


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
    :param progress: score mode, what the progress is measured on: ``"target"``, the
        distance to the current target; ``"route"``, the route left (to the current target,
        then through the remaining targets in order, the MPC reference's terminal term),
        so that the reward of reaching a target counts where it leaves the agent for the
        next one. Both add up, over an episode, to the route's length in step lengths; a
        sum over a few steps, as in branch returns, sees the next target only with
        ``"route"``
    :param pursuit_contact: external opponents (``obstacle_control: external``), reward
        per step that ends in contact with their agent
    :param pursuit_progress: external opponents, reward per own step length of distance
        closed to their agent (:func:`sb3_robosoccer.sim.world.pursuit_rewards`)
    """

    mode: Literal["paper", "score"] = "paper"
    alpha: float = 10.0
    beta1: float = 1.0
    beta2: float = 100.0
    target_bonus: float = 10.0
    collision_penalty: float = 1.0
    progress_weight: float = 1.0
    progress: Literal["target", "route"] = "target"
    pursuit_contact: float = 1.0
    pursuit_progress: float = 0.1


@dataclass(frozen=True)
class DomainConfig:
    """A domain: how problems are drawn and how the world behaves (``SPEC.md``).

    :param name: the domain's name, a plain identifier (letters, digits, ``_`` and ``-``,
        at most 64; it names output folders such as ``results/eval/NAME``); defaults to
        the file's stem with other characters replaced by ``_``
    :param n_agents: A, teammates controlled by the planner
    :param n_targets: M, targets; every agent visits all M in its own random order
    :param n_obstacles: O, opponents (circular keep-out discs)
    :param obstacle_motion: how the opponents move: ``"static"``, ``"chase"`` (straight at
        one agent, drawn at reset), ``"intercept"`` (at one agent's predicted position, a
        constant-velocity lead) or ``"patrol"`` (a loop through fixed points drawn with
        the problem); or a mapping of fractions that mixes them, e.g. ``{chase: 0.5,
        intercept: 0.3, patrol: 0.2}`` (counts by largest remainder, assigned to the
        obstacles in a random order drawn with the problem). The rules are in
        :mod:`sb3_robosoccer.sim.world`
    :param obstacle_speed: ``[lo, hi]``, a moving opponent's step as a fraction of its
        agent's step length (a patrol's: of the middle of ``agent_speed``), drawn per
        obstacle (the paper: ``[1, 1]``)
    :param obstacle_delay: k, a chaser or interceptor aims where its agent was k steps
        before the current step (the paper: 0)
    :param obstacle_turn_rate: degrees, the largest change of a moving opponent's heading
        per step (``None``, the paper: unlimited)
    :param obstacle_noise: radians, the standard deviation of a seeded random perturbation
        of a moving opponent's heading, every step (the paper: 0)
    :param obstacle_lead_steps: an interceptor's largest lead, in steps
    :param obstacle_patrol_points: the number of points of a patrol's loop
    :param obstacle_control: ``"builtin"`` (the motions above) or ``"external"``: the
        opponents are a second team of agents, moved by actions given with each step
        (:mod:`sb3_robosoccer.sim.world`; the PettingZoo env makes them agents); every
        opponent must move (no ``static`` in ``obstacle_motion``)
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
    obstacle_motion: str | dict[str, Any] = "static"
    obstacle_speed: Range = (1.0, 1.0)
    obstacle_delay: int = 0
    obstacle_turn_rate: float | None = None
    obstacle_noise: float = 0.0
    obstacle_lead_steps: float = 20.0
    obstacle_patrol_points: int = 4
    obstacle_control: Literal["builtin", "external"] = "builtin"
    horizon: int = 200
    field: FieldConfig = dataclasses.field(default_factory=FieldConfig)
    agent_radius: Range = (0.09, 0.15)
    agent_speed: Range = (0.15, 0.25)
    obstacle_radius: Range = (0.2, 0.5)
    target_radius: float = 0.25
    observation: ObservationConfig = dataclasses.field(default_factory=ObservationConfig)
    reward: RewardConfig = dataclasses.field(default_factory=RewardConfig)

    @property
    def n_entities(self) -> int:
        """Entities an agent can observe: opponents, teammates, targets."""
        return self.n_obstacles + self.n_agents - 1 + self.n_targets

    @property
    def entity_slots(self) -> int:
        """``entities`` mode's slots: ``observation.max_entities``, or every entity."""
        return self.observation.max_entities or self.n_entities

    def observation_layout(self) -> dict[str, Any]:
        """:meth:`ObservationConfig.layout` with the slots resolved for this domain: what
        a model records of the domain it was trained on."""
        layout = self.observation.layout()
        if self.observation.mode == "entities":
            layout["max_entities"] = self.entity_slots
        return layout

    @property
    def motion_mix(self) -> dict[str, float]:
        """The obstacle motions and their fractions, in :data:`OBSTACLE_MOTIONS` order."""
        mix = {self.obstacle_motion: 1.0} if isinstance(self.obstacle_motion, str) else self.obstacle_motion
        return {m: float(mix[m]) for m in OBSTACLE_MOTIONS if mix.get(m, 0) > 0}

    @property
    def motion_label(self) -> str:
        """``obstacle_motion`` as one CSV-friendly string: ``chase``, or ``chase:0.5,patrol:0.5``."""
        if isinstance(self.obstacle_motion, str):
            return self.obstacle_motion
        return ",".join(f"{m}:{f:g}" for m, f in self.motion_mix.items())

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
    "observation.max_entities": (1, True),
    "observation.sensing_radius": (0, False),
    "observation.noise_std": (0, True),
    "observation.dropout": (0, True),
    "obstacle_speed": (0, False),
    "obstacle_delay": (0, True),
    "obstacle_turn_rate": (0, False),
    "obstacle_noise": (0, True),
    "obstacle_lead_steps": (0, True),
    "obstacle_patrol_points": (1, True),
    "reward.alpha": (0, True),
    "reward.beta1": (0, True),
    "reward.beta2": (0, True),
    "reward.target_bonus": (0, True),
    "reward.collision_penalty": (0, True),
    "reward.progress_weight": (0, True),
    "reward.pursuit_contact": (0, True),
    "reward.pursuit_progress": (0, True),
}


#: Copies of a world's arrays alive at once in a step (the state, its successor, scratch).
WORLD_COPIES = 4


def world_bytes(config: DomainConfig) -> dict[str, int]:
    """About how many bytes one world of the domain holds, by the keys that size it.

    ``obstacle_delay``: every agent's past positions; ``obstacle_patrol_points``: every
    opponent's loop; ``entities``: the agents' distances to every entity and their
    observations (``n_agents`` x ``n_obstacles + n_agents - 1 + n_targets``). Each counts
    :data:`WORLD_COPIES` copies of 8-byte numbers, plus a fixed part.
    """
    A, O, E = config.n_agents, config.n_obstacles, config.n_entities
    slots = config.entity_slots if config.observation.mode == "entities" else config.observation.n_closest
    parts = {
        "obstacle_delay": (config.obstacle_delay + 1) * A * 2,
        "obstacle_patrol_points": O * config.obstacle_patrol_points * 2,
        "entities": A * (E * 4 + slots * 13) + O * 16 + config.n_targets * 4,
    }
    return {key: WORLD_COPIES * 8 * n + (4096 if key == "entities" else 0) for key, n in parts.items()}


def check_worlds_fit(config: DomainConfig, n_worlds: int, source: str | None = None, hint: str = "") -> None:
    """Refuse ``n_worlds`` worlds of the domain that would not fit in memory.

    :param source: the domain's file, which the message names with the key that sizes the
        world most (default: the domain's name)
    :raises MemoryNeedError: they would not fit
    """
    parts = world_bytes(config)
    key = max(parts, key=parts.__getitem__)
    value = {"entities": config.n_entities}.get(key, getattr(config, key, None))
    where = f"{source}: {key}" if source else f"domain {config.name!r} ({key} {value})"
    what = "one world" if n_worlds == 1 else f"a batch of {n_worlds:,} worlds"
    default_hint = f"make {key} smaller" + ("" if n_worlds == 1 else " or use fewer worlds")
    try:
        check_memory(n_worlds * sum(parts.values()), f"{where}: {what} of this domain", hint or default_hint)
    except MemoryNeedError as exc:
        raise DomainError(str(exc)) from None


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
    _check_motion(config.obstacle_motion, source)
    if config.obstacle_control == "external" and "static" in config.motion_mix:
        raise DomainError(
            f"{source}: obstacle_control: external opponents must move; obstacle_motion has static ones"
        )
    if config.observation.max_entities is not None and config.observation.mode != "entities":
        raise DomainError(
            f"{source}: observation.max_entities: only the entities mode has entity slots; "
            f"mode is {config.observation.mode!r} (set mode: entities, or drop max_entities)"
        )
    if config.reward.progress != "target" and config.reward.mode != "score":
        raise DomainError(
            f"{source}: reward.progress: only the score reward measures progress; mode is "
            f"{config.reward.mode!r} (set mode: score, or drop progress)"
        )
    if config.observation.dropout >= 1:
        raise DomainError(f"{source}: observation.dropout: must be < 1, got {config.observation.dropout}")
    if config.obstacle_turn_rate is not None and config.obstacle_turn_rate > 180:
        turn = config.obstacle_turn_rate
        raise DomainError(f"{source}: obstacle_turn_rate: must be <= 180 degrees, got {turn}")
    check_worlds_fit(config, 1, source)
    return config


def _check_motion(motion: str | dict[str, Any], source: str) -> None:
    """A motion name, or a mapping of motion names to fractions that sum to 1."""
    expected = ", ".join(OBSTACLE_MOTIONS)
    if isinstance(motion, str):
        if motion not in OBSTACLE_MOTIONS:
            raise DomainError(f"{source}: obstacle_motion: must be one of {expected}, got {motion!r}")
        return
    if not motion:
        raise DomainError(f"{source}: obstacle_motion: an empty mapping; name at least one of {expected}")
    for name, fraction in motion.items():
        if name not in OBSTACLE_MOTIONS:
            raise DomainError(f"{source}: obstacle_motion.{name}: unknown motion (expected {expected})")
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0 <= fraction <= 1:
            raise DomainError(
                f"{source}: obstacle_motion.{name}: must be a fraction in [0, 1], got {fraction!r}"
            )
    total = sum(motion.values())
    if abs(total - 1) > 1e-6:
        raise DomainError(f"{source}: obstacle_motion: the fractions must sum to 1, got {total:g}")


def domain_to_dict(config: DomainConfig) -> dict[str, Any]:
    """The config as plain YAML-ready data (ranges as lists)."""
    return plain(config)


def _builtin_path(name: str) -> Any:
    return resources.files("sb3_robosoccer.configs").joinpath("domains", f"{name}.yaml")


#: Every form a public entry point takes for a domain.
DomainLike = str | Path | DomainConfig | Mapping[str, Any]


def domain_config(domain: DomainLike) -> DomainConfig:
    """The domain as a :class:`DomainConfig`: a config as it is, anything else (a name, a
    YAML path, a registered env id, a mapping) resolved by :func:`load_domain`.

    What every public entry point (``World``, the envs, planners, ``evaluate``,
    ``make_policy``, the CLI's ``--domain``, ...) calls on its ``domain`` argument: a domain
    is resolved once, where it enters, and passed down typed, so the calls below an entry
    point resolve nothing.
    """
    return domain if isinstance(domain, DomainConfig) else load_domain(domain)


def load_domain(domain: DomainLike) -> DomainConfig:
    """Resolve a domain given by name, by YAML path, by registered env id, as a mapping or
    as a config.

    :param domain: ``"simple"``, ``"dynamic"``, ``"large"`` (any of
        :data:`BUILTIN_DOMAINS`), a path to a YAML file of the same schema, a registered env
        id (:data:`ENV_IDS`: ``"RoboSoccerLarge-v0"``, also as
        ``"sb3_robosoccer:RoboSoccerLarge-v0"``: its built-in domain), a mapping of the
        schema, or a :class:`DomainConfig` (returned as is)
    :raises DomainError: the domain is unknown (the message lists the names and the ids),
        the file is missing or malformed, or a value is invalid; the message names the
        file and the key
    """
    if isinstance(domain, DomainConfig):
        return domain
    if isinstance(domain, Mapping):
        return parse_domain(domain)
    if isinstance(domain, str):
        domain = ENV_IDS.get(domain.removeprefix("sb3_robosoccer:"), domain)
    if isinstance(domain, str) and domain in BUILTIN_DOMAINS:
        path, text = f"{domain}.yaml", _builtin_path(domain).read_text(encoding="utf-8")
        stem = domain
    else:
        path, text = Path(domain), None
        if path.suffix.lower() not in (".yaml", ".yml") and not path.exists():
            raise DomainError(
                f"unknown domain {str(domain)!r}: expected one of {', '.join(BUILTIN_DOMAINS)} "
                f"or a path to a YAML file, or a registered env id ({', '.join(ENV_IDS)})"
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
