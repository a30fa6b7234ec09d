"""The documentation site builds with warnings as errors, and covers the public names."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx", reason="the docs extra is not installed: pip install -e '.[docs]'")
    pytest.importorskip("furo", reason="the docs extra is not installed: pip install -e '.[docs]'")
    pytest.importorskip("myst_parser", reason="the docs extra is not installed: pip install -e '.[docs]'")
    done = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", "-d", str(tmp_path / "doctrees"),
         str(DOCS), str(tmp_path / "html")],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-4000:]
    html = (tmp_path / "html" / "api.html").read_text(encoding="utf-8")
    import sb3_robosoccer

    names = [n for n in sb3_robosoccer.__all__ if n != "__version__"]
    missing = [
        n for n in names if not re.search(rf'id="(module-)?sb3_robosoccer\.[\w.]*\b{re.escape(n)}"', html)
    ]
    assert not missing, f"not in the API reference: {missing}"
    cli = (tmp_path / "html" / "cli.html").read_text(encoding="utf-8")
    import typer

    from sb3_robosoccer.cli import app

    group = typer.main.get_command(app)
    commands = [f"robosoccer-{name}" for name in group.commands]
    commands += [f"robosoccer-model-{name}" for name in group.commands["model"].commands]
    assert [c for c in commands if f'id="{c}"' not in cli] == []


SUBPACKAGES = [
    "sim",
    "envs",
    "policies",
    "reinforce",
    "dagger",
    "planners",
    "agents",
    "training",
    "evaluation",
]


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_every_subpackage_is_in_the_api_reference(name):
    api = (DOCS / "api.md").read_text(encoding="utf-8")
    assert f".. automodule:: sb3_robosoccer.{name}\n" in api
    assert importlib.import_module(f"sb3_robosoccer.{name}").__all__


def test_every_page_is_in_the_toctree():
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    pages = {p.stem for p in DOCS.glob("*.md")} - {"index"}
    assert pages == {p for p in pages if re.search(rf"^{re.escape(p)}$", index, flags=re.M)}


def test_no_page_speaks_of_the_development_history():
    words = re.compile(r"\bsession\b|\bissue \d|development machine|\bhelper\b", flags=re.I)
    for page in [ROOT / "README.md", *DOCS.glob("*.md")]:
        found = words.findall(page.read_text(encoding="utf-8"))
        assert not found, f"{page.name}: {found}"
