"""The ``robosoccer`` command line: a Typer app that parses, calls the library and prints."""

from sb3_robosoccer.cli import model, quality  # noqa: F401  (they register their commands on app)
from sb3_robosoccer.cli.app import app

__all__ = ["app"]
