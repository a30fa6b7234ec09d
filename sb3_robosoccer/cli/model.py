"""``robosoccer model``: commands on model files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sb3_robosoccer.cli.app import CliError, app, reports_errors

__all__ = ["model_app"]

model_app = typer.Typer(
    help="Commands on model files.",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)
app.add_typer(model_app, name="model")


def _tracking_option(value: str | None) -> str | None:
    """Typer callback for ``--tracking``: checks the value, which the command parses."""
    from sb3_robosoccer.agents.acting import parse_tracking_option

    if value is not None:
        try:
            parse_tracking_option(value)
        except ValueError as exc:
            raise typer.BadParameter(str(exc)) from None
    return value


@model_app.command("act", short_help="Write a copy of a heading model that acts with a shield or tracker.")
@reports_errors
def act(
    model: Annotated[str, typer.Argument(help="A model file, or 'default' (the embedded one).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The model file to write.")],
    shield: Annotated[
        float | None,
        typer.Option(
            help="Act with the one-step shield at this margin (field-scaled units); "
            "default: keep the model's shield and penalty."
        ),
    ] = None,
    shield_penalty: Annotated[
        float | None,
        typer.Option(
            "--shield-penalty",
            help="With --shield: lower unsafe moves' scores by this (default: forbid them).",
        ),
    ] = None,
    tracking: Annotated[
        str | None,
        typer.Option(
            callback=_tracking_option,
            metavar='""|gain=G,coast=C|off',
            help='Act with the tracker of partially observed entities: "" (the defaults), '
            '"gain=G,coast=C", or off (none); default: keep the model\'s.',
        ),
    ] = None,
) -> None:
    """Save a copy of a HeadingChoicePolicy model with how it acts set: its one-step
    shield and its tracker. The weights and observation settings are unchanged, so every
    command that takes a model file acts as set here."""
    from sb3_robosoccer.agents.acting import KEEP, parse_tracking_option, write_acting_copy

    if shield is None and shield_penalty is not None:
        raise CliError("--shield-penalty goes with --shield")
    if shield is None and tracking is None:
        raise CliError("nothing to change: give --shield, --tracking or both")
    saved = write_acting_copy(
        model,
        out,
        shield=KEEP if shield is None else shield,
        shield_penalty=shield_penalty,
        tracking=KEEP if tracking is None else parse_tracking_option(tracking),
    )
    policy = saved.policy
    name = "default" if model == "default" else Path(model).name
    typer.echo(
        f"wrote {out}: {name}, shield {policy.shield}, penalty {policy.shield_penalty}, "
        f"tracking {getattr(saved, 'robosoccer_tracking', None)}"
    )
