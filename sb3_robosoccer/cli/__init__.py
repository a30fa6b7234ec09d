"""The ``robosoccer`` command line: a Typer app that parses, calls the library and prints."""

from sb3_robosoccer.cli.app import app

__all__ = ["app"]
