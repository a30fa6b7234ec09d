"""The Python examples of the README and of the documentation pages run as written.

A fenced block whose info string is ``python`` runs; ``python skip`` marks an
illustration only, which is reported as a visible skip.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```python([^\n]*)\n(.*?)^```", flags=re.S | re.M)


def _blocks() -> list:
    params = []
    for page in PAGES:
        for i, match in enumerate(FENCE.finditer(page.read_text(encoding="utf-8"))):
            info, code = match.group(1).strip(), match.group(2)
            params.append(pytest.param(page, info, code, id=f"{page.relative_to(ROOT)}:block{i}"))
    return params


BLOCKS = _blocks()


def test_every_page_is_searched():
    assert {p.name for p in PAGES} >= {"README.md", "getting-started.md", "world.md", "learners.md"}
    assert sum(page.name == "README.md" for page, _, _ in (b.values for b in BLOCKS)) >= 2


@pytest.mark.parametrize(("page", "info", "code"), BLOCKS)
def test_python_block_runs(page, info, code, tmp_path, monkeypatch):
    if info == "skip":
        pytest.skip(f"an illustration only (```python skip in {page.name})")
    assert info == "", f"unknown fence info {info!r} in {page.name}: use ```python or ```python skip"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my_domain.yaml").write_text("n_obstacles: 12\n")
    exec(compile(code, str(page), "exec"), {"__name__": "__docs__"})
