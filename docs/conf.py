"""Sphinx configuration of the documentation site (Sphinx + furo + MyST Markdown pages).

Build it with ``sphinx-build -W docs docs/_build/html`` (warnings are errors), from the
repository root with the ``docs`` extra installed. ``tests/test_docs.py`` builds it too.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))

from sb3_robosoccer.version import __version__  # noqa: E402

project = "sb3_robosoccer"
author = "sb3_robosoccer contributors"
copyright = "sb3_robosoccer contributors"
version = release = __version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon"]
source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated"]
autodoc_inherit_docstrings = False
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
html_theme = "furo"
html_title = f"sb3_robosoccer {release}"
pygments_style = "sphinx"

autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "show-inheritance": True}
napoleon_google_docstring = False
napoleon_numpy_docstring = False


def _write_cli_reference() -> None:
    """``_generated/cli.md``: every command's help, from the Typer app itself (so it matches ``--help``)."""
    import typer
    from typer.cli import get_docs_for_click

    from sb3_robosoccer.cli import app

    command = typer.main.get_command(app)
    text = get_docs_for_click(obj=command, ctx=typer.Context(command), name="robosoccer", indent=1)
    out = DOCS / "_generated" / "cli.md"
    out.parent.mkdir(exist_ok=True)
    if not out.exists() or out.read_text(encoding="utf-8") != text:
        out.write_text(text, encoding="utf-8")


_write_cli_reference()
