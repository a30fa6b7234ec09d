"""Every table of numbers the README and the docs show comes from a CSV in results/."""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import results_tables  # noqa: E402

INCLUDE = re.compile(r"^```\{include\} (\S+)", flags=re.M)


def test_every_generated_table_matches_its_csv():
    assert results_tables.stale() == []


def test_every_included_results_table_is_generated():
    included = set()
    for page in (ROOT / "docs").glob("*.md"):
        for target in INCLUDE.findall(page.read_text(encoding="utf-8")):
            path = (page.parent / target).resolve()
            assert path.is_file(), f"{page.name} includes {target}, which does not exist"
            if ROOT / "results" in path.parents:
                included.add(path)
    assert included, "no page includes a results table"
    assert included <= set(results_tables.TABLES), sorted(map(str, included - set(results_tables.TABLES)))


def test_readme_table_is_the_headroom_file_verbatim():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    table = (ROOT / "results" / "headroom" / "headroom.md").read_text(encoding="utf-8")
    assert table in readme


def test_a_changed_csv_is_caught(tmp_path, monkeypatch):
    path = tmp_path / "summary.md"
    path.write_text("| stale |\n", encoding="utf-8")
    monkeypatch.setattr(
        results_tables, "TABLES", {path: lambda: "| fresh |\n", tmp_path / "gone.md": lambda: ""}
    )
    monkeypatch.setattr(results_tables, "ROOT", tmp_path)
    monkeypatch.setattr(results_tables, "COPIES", [])
    problems = results_tables.stale()
    assert problems == [
        "summary.md: differs from its CSV (run python scripts/results_tables.py)",
        "gone.md: missing",
    ]


def test_a_stale_copy_in_the_readme_is_caught(tmp_path, monkeypatch):
    table = tmp_path / "t.md"
    readme = tmp_path / "README.md"
    readme.write_text("x\n<!-- include: t.md -->\n| old |\n<!-- end include -->\ny\n", encoding="utf-8")
    monkeypatch.setattr(results_tables, "TABLES", {table: lambda: "| new |\n"})
    monkeypatch.setattr(results_tables, "ROOT", tmp_path)
    monkeypatch.setattr(results_tables, "COPIES", [readme])
    table.write_text("| new |\n", encoding="utf-8")
    assert results_tables.stale() == [
        "README.md: a copied table differs (run python scripts/results_tables.py)"
    ]
    assert results_tables.main([]) == 0
    assert (
        readme.read_text(encoding="utf-8") == "x\n<!-- include: t.md -->\n| new |\n<!-- end include -->\ny\n"
    )
    assert results_tables.stale() == []


def test_the_environment_table_has_the_domains_counts():
    import gymnasium as gym

    from sb3_robosoccer import load_domain

    pages = [ROOT / "README.md", ROOT / "docs" / "domains.md"]
    for page in pages:
        rows = re.findall(
            r"^\| `(RoboSoccer\w*-v0)`[^|]*\| (\w+) \| (\d+) \| (\d+) \| (\d+) \|",
            page.read_text("utf-8"),
            re.M,
        )
        assert len(rows) == 6, page.name
        for env_id, name, agents, targets, obstacles in rows:
            domain = load_domain(name)
            assert gym.spec(env_id).kwargs.get("domain", "simple") == name
            assert (domain.n_agents, domain.n_targets, domain.n_obstacles) == (
                int(agents),
                int(targets),
                int(obstacles),
            )
