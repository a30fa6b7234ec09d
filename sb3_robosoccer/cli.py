"""The ``robosoccer`` command line: parsing and printing only, the work is in the library.

Errors a user can cause (a bad flag, an unknown domain, a broken YAML file) end with one
line on stderr, ``error: ...``, and exit status 2 (usage) or 1 (anything else), never a
traceback.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from sb3_robosoccer.domains import BUILTIN_DOMAINS, DomainConfig, DomainError, load_domain
from sb3_robosoccer.version import __version__

__all__ = ["app"]

app = typer.Typer(
    name="robosoccer",
    help="Robosoccer motion planning: the batched benchmark world and its tools.",
    no_args_is_help=True,
    add_completion=False,
    # Plain click formatting: usage errors stay short lines, not boxed panels.
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])


class CliError(Exception):
    """An error to report as one line and exit status 1."""


def fail(message: str, code: int = 1) -> None:
    """Print ``error: message`` on stderr and exit with ``code``."""
    first = str(message).strip().splitlines()[0] if str(message).strip() else "failed"
    typer.echo(f"error: {first}", err=True)
    raise typer.Exit(code)


def reports_errors(func: F) -> F:
    """Turn the library's expected errors into one line and a non-zero exit."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (CliError, DomainError, ValueError, FileNotFoundError, PermissionError) as exc:
            fail(str(exc))
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def domain_option(value: str) -> DomainConfig:
    """Typer parser for ``--domain``: a built-in name or a path to a YAML file."""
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
        metavar="|".join(BUILTIN_DOMAINS) + "|PATH",
        help="A built-in domain or the path to a domain YAML file.",
    ),
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"robosoccer {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit."),
    ] = False,
) -> None:
    """Robosoccer motion planning: the batched benchmark world and its tools."""


def run() -> None:  # pragma: no cover - console entry point alternative
    sys.exit(app())


class PolicyName(str, Enum):
    """Policies the ``render`` command can run (trained models come later)."""

    baseline = "baseline"


RENDER_SUFFIXES = {".png": "plot", ".gif": "animation"}


@app.command()
@reports_errors
def render(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="File to write: .png for a plot of the whole episode, .gif for an animation.",
        ),
    ],
    domain: DomainOpt = "simple",  # type: ignore[assignment]  # parsed into a DomainConfig
    seed: Annotated[int, typer.Option(min=0, help="The problem's seed.")] = 10,
    problem: Annotated[int, typer.Option(min=0, help="The problem's index within the seed.")] = 0,
    policy: Annotated[
        PolicyName, typer.Option(help="The policy that drives the agents.")
    ] = PolicyName.baseline,
    fps: Annotated[int, typer.Option(min=1, help="GIF only: frames per second (10 is real time).")] = 10,
    max_frames: Annotated[
        int | None,
        typer.Option(min=2, help="GIF only: subsample to at most this many frames (default: every step)."),
    ] = None,
) -> None:
    """Run a policy on one problem and draw the episode as a PNG plot or a GIF animation."""
    kind = RENDER_SUFFIXES.get(out.suffix.lower())
    if kind is None:
        fail(
            f"--out: cannot write {out.suffix or 'a file without suffix'!r}: "
            "use .png (episode plot) or .gif (animation)",
            code=2,
        )
    if out.is_dir():
        raise CliError(f"--out: {out} is a directory")
    from sb3_robosoccer import rendering
    from sb3_robosoccer.baselines import TargetToTargetPolicy
    from sb3_robosoccer.episode import record_episode

    config = load_domain(domain)
    agent = TargetToTargetPolicy(config)  # PolicyName.baseline, the only choice so far
    episode = record_episode(config, seed, problem, agent)
    try:
        if kind == "plot":
            rendering.plot_episode(episode, out)
            frames = ""
        else:
            n = rendering.animate_episode(episode, out, fps=fps, max_frames=max_frames)
            frames = f", {n} frames"
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
    total = episode.n_agents * episode.n_targets
    typer.echo(
        f"wrote {out} ({kind}{frames}): {config.name} seed {seed} problem {problem}, {policy.value}, "
        f"{episode.n_steps} steps, {episode.targets_reached}/{total} targets reached, "
        f"{episode.collisions} collisions"
    )
