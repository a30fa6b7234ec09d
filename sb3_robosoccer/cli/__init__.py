"""The ``robosoccer`` command line: a thin Typer app, and one module per command group."""

# Each module registers its commands on app when imported, in the order of the help.
# isort: off
from sb3_robosoccer.cli import train, evaluate, experiments, quality, model  # noqa: F401

# isort: on
from sb3_robosoccer.cli.app import app

__all__ = ["app"]
