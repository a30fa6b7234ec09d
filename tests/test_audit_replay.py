"""``benchmarks/audit_replay.py``: its verdicts, and two cheap rows replayed end to end."""

from __future__ import annotations

import csv
import importlib.util
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "audit_replay.py"


@pytest.fixture(scope="module")
def replay():
    spec = importlib.util.spec_from_file_location("audit_replay", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["audit_replay"] = module  # its dataclasses look their module up
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        del sys.modules["audit_replay"]


def test_the_verdicts_follow_the_expected_column(replay):
    Proc = replay.Proc
    one_line = Proc(
        2, "", "error: y/x.yaml: obstacle_delay: must be >= 0 (try 'robosoccer eval --help')\n", 1.0
    )
    assert replay.judge_error(one_line, None, None, hint=True)[0] == "clean"
    assert replay.judge_error(one_line, None, {"episodes.csv": "ab"})[0] == "defect"  # something written
    assert replay.judge_error(one_line, {"a": "1"}, {"a": "2"})[0] == "defect"  # a file changed
    assert replay.judge_error(one_line, None, None, rcs=(1,))[0] == "defect"
    assert replay.judge_error(one_line, None, None, needs=["seeds"])[0] == "defect"
    trace = Proc(1, "", "Traceback (most recent call last):\n  ...\nMemoryError\n", 1.0)
    assert replay.judge_error(trace, None, None) == ("defect", "traceback (rc 1): MemoryError")
    assert replay.judge_error(Proc(1, "", "error: a\nerror: b\n", 1.0), None, None)[0] == "defect"
    assert replay.judge_error(Proc(None, "", "", 150.0), None, None)[1] == "hung: killed after 150 s"
    assert replay.judge_error(Proc(0, "wrote x", "", 1.0), None, None)[0] == "defect"
    assert replay.judge_runs(Proc(0, "wrote x", "", 3.0))[0] == "clean"
    assert replay.judge_runs(Proc(1, "", "error: no\n", 3.0))[0] == "defect"


def test_every_audit_row_has_its_inputs(replay):
    counts: dict[int, int] = {}
    for case in replay.all_cases():
        counts[case.row] = counts.get(case.row, 0) + case.count - len(case.also)
        for row in case.also:
            counts[row] = counts.get(row, 0) + 1
    assert sorted(counts) == list(range(1, 67))
    assert (counts[1], counts[25], counts[44], counts[51], counts[54], counts[62]) == (8, 21, 23, 22, 25, 6)


def test_two_rows_replayed_through_the_script(replay, tmp_path, capsys):
    """Row 2 (a bad domain file, through the CLI) and row 53 (a library call, in a child)."""
    results = tmp_path / "results"
    assert replay.main(["--rows", "2,53", "--results", str(results), "--work", str(tmp_path / "w")]) == 0
    with open(results / "replay.csv", newline="") as f:
        rows = {int(r["row"]): r for r in csv.DictReader(f)}
    assert sorted(rows) == [2, 53]
    for r in rows.values():
        assert (r["tried"], r["clean"], r["defect"], r["skipped"]) == ("1", "1", "0", "0"), r
    assert "got '0.5'" in rows[2]["reason"]
    assert "--rows 2,53" in (results / "README.md").read_text()
    printed = capsys.readouterr().out
    assert "[  1/2]" in printed and "2 tried, 2 clean, 0 defects, 0 skipped" in printed
