"""Options and parsers that several ``robosoccer`` commands share: domains, policies, seeds.

The choices come from the library's registries (the policy factory's
:data:`~sb3_robosoccer.evaluation.factory.POLICY_KINDS`, the model adapters'
:data:`~sb3_robosoccer.agents.adapters.ENTITY_SLOTS`, the built-in domains), never a list
written again here.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from sb3_robosoccer.agents.adapters import ENTITY_SLOTS
from sb3_robosoccer.evaluation.factory import POLICY_KINDS
from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS, DomainConfig, DomainError, load_domain

#: Problem seeds and indices are held as int64 in the world's state.
PROBLEM_SEED_MAX = 2**63 - 1
#: Training seeds reach numpy's legacy seeding (SB3's ``set_random_seed``): 32 bits.
TRAIN_SEED_MAX = 2**32 - 1
#: The planners mix their seed in 64 bits.
PLANNER_SEED_MAX = 2**64 - 1


def domain_option(value: str) -> DomainConfig:
    """Typer parser for ``--domain``: a built-in name, a path to a YAML file or a registered
    env id (:func:`~sb3_robosoccer.sim.domains.load_domain`)."""
    try:
        return load_domain(value)
    except DomainError as exc:
        raise typer.BadParameter(str(exc)) from None


DomainOpt = Annotated[
    DomainConfig,
    typer.Option(
        "--domain",
        "-d",
        parser=domain_option,
        metavar="|".join(BUILTIN_DOMAINS) + "|PATH|ENV_ID",
        help="A built-in domain, the path to a domain YAML file or a registered env id (RoboSoccerLarge-v0).",
    ),
]


#: What drives the agents, the choices of the policy factory
#: (:data:`~sb3_robosoccer.evaluation.factory.POLICY_KINDS`): a model (``--model`` or the
#: embedded one), the straight-line baseline, an untrained net, a classical planner
#: (``orca``; ``rrtstar`` and ``rrtconnect`` need the ``classical`` extra), or the MPC
#: reference (``mpc``, which rolls out the world's own model) and its one-step cut (``greedy``).
PolicyKind = Enum("PolicyKind", {kind: kind for kind in POLICY_KINDS}, type=str)


PolicyOpt = Annotated[
    PolicyKind,
    typer.Option(
        help="What drives the agents (rrtstar, rrtconnect: the classical extra; mpc: an oracle "
        "reference that knows the opponents' rules; greedy: its one-step cut)."
    ),
]
PlanningMsOpt = Annotated[
    float | None,
    typer.Option(
        "--planning-ms",
        min=0.001,
        help="rrtstar/rrtconnect: planning time per decision, ms (default: stop at the first solution).",
    ),
]
PlannerSeedOpt = Annotated[
    int,
    typer.Option(
        "--planner-seed",
        min=0,
        max=PLANNER_SEED_MAX,
        help="rrtstar/rrtconnect/mpc: seed mixed into every plan.",
    ),
]
PlannerOptionOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--planner-option",
        metavar="KEY=VALUE",
        help="A planner's constructor option, repeatable (mpc: candidates, horizon, hold, commit, "
        "rollout, cem_iterations, elite_fraction, gamma, terminal_weight; see the planner's docstring).",
    ),
]
ModelOpt = Annotated[
    Path | None,
    typer.Option(help="A model file (robosoccer train, SB3, rl-zoo3; default: the embedded model)."),
]
VecNormalizeOpt = Annotated[
    Path | None,
    typer.Option(
        "--vecnormalize",
        help="The model's VecNormalize statistics (default: vecnormalize.pkl saved with the model, if any).",
    ),
]


#: What an ``entities`` model sees (:data:`sb3_robosoccer.agents.adapters.ENTITY_SLOTS`).
EntitySlots = Enum("EntitySlots", {slots: slots for slots in ENTITY_SLOTS}, type=str)


EntitySlotsOpt = Annotated[
    EntitySlots,
    typer.Option(
        "--entity-slots",
        help="What an entities model sees: auto (every entity where its policy scores any number of "
        "slots, as the embedded model; its training slots otherwise), model (its training slots, "
        "the closest entities), all.",
    ),
]


class SeedList(list):
    """A list of seeds, parsed from one ``10,11,12`` option value (not a repeated option)."""


def parse_seed_list(value: str | SeedList, maximum: int) -> SeedList:
    """Parse ``10,11,12``: distinct integers from 0 to ``maximum``."""
    if isinstance(value, SeedList):
        return value
    try:
        seeds = [int(part) for part in value.split(",")]
    except ValueError:
        raise typer.BadParameter(f"expected comma-separated non-negative integers, got {value!r}") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise typer.BadParameter(f"expected distinct non-negative integers, got {value!r}")
    too_big = [s for s in seeds if s > maximum]
    if too_big:
        raise typer.BadParameter(f"{too_big[0]} is out of range: seeds go from 0 to {maximum}")
    return SeedList(seeds)


def parse_seeds(value: str | SeedList) -> SeedList:
    """Typer parser for ``--seeds 10,11,12`` (problem seeds)."""
    return parse_seed_list(value, PROBLEM_SEED_MAX)


def parse_training_seeds(value: str | SeedList) -> SeedList:
    """Typer parser for ``--training-seeds 10,11,12``."""
    return parse_seed_list(value, TRAIN_SEED_MAX)


SeedsOpt = Annotated[
    SeedList,
    typer.Option(
        "--seeds",
        "--problem-seeds",
        parser=parse_seeds,
        metavar="S1,S2,...",
        help="Problem seeds (the paper: 10,11,12).",
    ),
]
ProblemsOpt = Annotated[int, typer.Option(min=1, help="Problems per seed.")]
ForceOpt = Annotated[bool, typer.Option(help="Overwrite results already in --out.")]


def progress_bar(enabled: bool, label: str) -> Any:
    """A rich progress bar that goes away when done (``--no-progress``: none)."""
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn(f"[bold]{label}[/bold]"),
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        disable=not enabled,
        transient=True,
    )


def domain_list(value: str) -> list[str]:
    """Parse ``simple,dynamic,PATH``: each a built-in domain or a YAML file (checked here)."""
    names = [v.strip() for v in value.split(",") if v.strip()]
    for name in names:
        domain_option(name)  # validates: a built-in name, a YAML path or an env id
    if not names:
        raise typer.BadParameter("expected comma-separated domains")
    return names
