"""The ``robosoccer`` app: the Typer application, its one-line errors and what every command shares.

The commands live in one module per group and register themselves on :data:`app`:
:mod:`~sb3_robosoccer.cli.evaluate` (``render``, ``eval``, ``compare-baseline``),
:mod:`~sb3_robosoccer.cli.train` (``train``, ``curves``, ``reproduce``),
:mod:`~sb3_robosoccer.cli.experiments` (``bench``, ``scaling``, ``sweep``),
:mod:`~sb3_robosoccer.cli.quality` and :mod:`~sb3_robosoccer.cli.model`. Their shared
options are in :mod:`~sb3_robosoccer.cli.options`. A command parses, calls the library and
prints; the work is in the library.

Errors a user can cause (a bad flag, an unknown domain, a broken YAML file) end with one
line on stderr, ``error: ...``, and exit status 2 (usage: a bad flag or value, with the
hint to ``--help``) or 1 (anything else), never a traceback. ``ROBOSOCCER_DEBUG=1`` shows
the traceback instead.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from typer.core import TyperGroup

try:  # Typer >= 0.2x carries its own copy of click
    from typer._click import exceptions as click_exceptions
    from typer._click.globals import get_current_context
except ImportError:  # pragma: no cover - older Typer runs on click itself
    from click import exceptions as click_exceptions
    from click.globals import get_current_context

from sb3_robosoccer.common.outputs import FolderBusyError, OutputFolder
from sb3_robosoccer.planners import MissingExtraError
from sb3_robosoccer.sim.domains import DomainError
from sb3_robosoccer.version import __version__

__all__ = ["CliError", "app", "fail", "invocation", "output_folder", "reports_errors", "say"]


class OneLineErrors(TyperGroup):
    """Click's usage errors as one line, ``error: ... (try 'robosoccer CMD --help')``.

    Click prints three lines (usage, hint, error) for a bad flag or value; the project
    promises one. Everything else (``--help``, ``--version``, the commands' own exits) is
    click's and Typer's standalone behaviour.
    """

    def main(self, args: Any = None, prog_name: str | None = None, *pos: Any, **kwargs: Any) -> Any:
        standalone = kwargs.pop("standalone_mode", True)
        try:
            code = super().main(args, prog_name, *pos, standalone_mode=False, **kwargs)
        except click_exceptions.NoArgsIsHelpError as exc:  # bare ``robosoccer``: the help
            if not standalone:
                raise
            exc.show()
            sys.exit(exc.exit_code)
        except click_exceptions.ClickException as exc:
            if not standalone:
                raise
            message = " ".join(exc.format_message().split())
            ctx = getattr(exc, "ctx", None)
            if ctx is not None and ctx.command.get_help_option(ctx) is not None:
                message += f" (try '{ctx.command_path} --help')"
            typer.echo(f"error: {message}", err=True)
            sys.exit(exc.exit_code)
        except typer.Abort:  # (Typer >= 0.2x: its own class; before: click's)
            if not standalone:
                raise
            typer.echo("aborted", err=True)
            sys.exit(1)
        if not standalone:
            return code
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    name="robosoccer",
    cls=OneLineErrors,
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
        except (
            CliError,
            DomainError,
            FolderBusyError,
            MissingExtraError,
            ValueError,
        ) as exc:
            if os.environ.get("ROBOSOCCER_DEBUG"):
                raise
            fail(str(exc))
        except OSError as exc:  # a folder that cannot be made, a disk that is full
            if os.environ.get("ROBOSOCCER_DEBUG"):
                raise
            where = f"{exc.filename}: " if exc.filename else ""
            fail(f"{where}{exc.strerror or exc}")
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def say(line: str) -> None:
    """Print a line on stderr (what a command says beside its results)."""
    typer.echo(line, err=True)


def invocation() -> tuple[str, dict[str, Any]]:
    """The running command's name and its arguments (for the output folder's manifest)."""
    ctx = get_current_context(silent=True)
    if ctx is None:  # pragma: no cover - called outside a command
        return "robosoccer", {}
    return str(ctx.info_name), dict(ctx.params)


def output_folder(out: Path, files: list[str], **options: Any) -> OutputFolder:
    """The running command's output folder (:class:`~sb3_robosoccer.common.outputs.OutputFolder`)."""
    command, args = invocation()
    return OutputFolder(out, command, args, files=files, say=say, **options)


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
