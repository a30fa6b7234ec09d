"""The ``robosoccer`` command line: parsing and printing only, the work is in the library.

Errors a user can cause (a bad flag, an unknown domain, a broken YAML file) end with one
line on stderr, ``error: ...``, and exit status 2 (usage) or 1 (anything else), never a
traceback.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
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
