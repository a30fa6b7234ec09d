"""Work that would not fit is refused before it starts, in one line that names the key."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from sb3_robosoccer.cli import app
from sb3_robosoccer.common.memory import MemoryNeedError, check_memory
from sb3_robosoccer.planners.mpc import MPCPolicy
from sb3_robosoccer.sim.domains import DomainError, load_domain, parse_domain, world_bytes
from sb3_robosoccer.sim.problems import generate_problems
from sb3_robosoccer.sim.tracking import tracking_settings

CHILD = Path(__file__).with_name("bounded_child.py")
LIMIT = 4 * 2**30  # address space of the child: 4 GiB


@pytest.mark.parametrize(
    "key, value",
    [("obstacle_delay", 10**9), ("obstacle_patrol_points", 10**8), ("n_obstacles", 10**10)],
)
def test_a_domain_whose_one_world_cannot_fit_names_its_file_and_key(key, value):
    data = {key: value, "obstacle_motion": "patrol" if "patrol" in key else "chase"}
    with pytest.raises(
        DomainError, match=rf"^my\.yaml: {key if key != 'n_obstacles' else 'entities'}: one world"
    ):
        parse_domain(data, source="my.yaml")


def test_many_worlds_that_cannot_fit_are_refused_before_they_are_made():
    config = parse_domain({"obstacle_delay": 200_000, "obstacle_motion": "chase"})
    per_world = sum(world_bytes(config).values())
    assert per_world > 10e6  # 10,000 worlds: over 100 GB
    with pytest.raises(DomainError, match=r"^domain 'simple' \(obstacle_delay 200000\): a batch of 10,000"):
        generate_problems(config, [10] * 10_000, range(10_000))


def test_check_memory_says_how_much_would_be_needed():
    check_memory(1e9, "work", free=2 * 10**9)
    with pytest.raises(
        MemoryNeedError, match=r"^work needs about 3.0 GB of memory, but about 2.0 GB is available: less"
    ):
        check_memory(3e9, "work", "less", free=2 * 10**9)


def test_mpc_candidates_that_cannot_fit_are_refused_at_construction():
    with pytest.raises(
        ValueError, match=r"^mpc: candidates 1000000, horizon 20: planning for one world needs"
    ):
        MPCPolicy("dynamic", candidates=10**6)


def test_cli_planner_options_are_usage_errors_with_the_hint(tmp_path):
    for option in ("horizon=0", "nope=1", "candidates=1000000"):
        result = CliRunner().invoke(
            app,
            [
                "eval",
                "--policy",
                "mpc",
                "--planner-option",
                option,
                "--problems",
                "1",
                "--out",
                str(tmp_path),
            ],
        )
        assert result.exit_code == 2, result.output
        assert "--planner-option" in result.output and "(try 'robosoccer eval --help')" in result.output
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "settings, echoed",
    [
        (5, "got 5"),
        ({"gain": None}, "got None"),
        ({"coast": None}, "got None"),
        ({"coast": 1e30}, "got 1e+30"),
        ({"coast": "3"}, "got '3'"),
        ({"gain": "0.5"}, "got '0.5'"),
    ],
)
def test_tracker_settings_are_checked_and_echoed_as_written(settings, echoed):
    with pytest.raises(ValueError, match=echoed.replace("+", r"\+")):
        tracking_settings(settings)


def test_a_string_fraction_is_echoed_as_a_string():
    with pytest.raises(DomainError, match=r"got '0.5'$"):
        parse_domain({"obstacle_motion": {"chase": "0.5", "patrol": 0.5}})


def test_entity_slots_belong_to_the_entities_mode():
    with pytest.raises(DomainError, match="observation.max_entities: only the entities mode"):
        parse_domain({"observation": {"mode": "paper", "max_entities": 5}})
    assert parse_domain({"observation": {"mode": "entities", "max_entities": 5}}).entity_slots == 5


def small_or_huge(small: tuple[int, int], huge: tuple[int, int]) -> st.SearchStrategy[int]:
    return st.one_of(st.integers(*small), st.integers(*huge))


DOMAINS = st.fixed_dictionaries(
    {
        "n_agents": st.integers(1, 3),
        "n_targets": st.integers(1, 3),
        "n_obstacles": small_or_huge((0, 12), (10**8, 10**12)),
        "horizon": st.integers(1, 120),
        "obstacle_motion": st.sampled_from(["static", "chase", "intercept", "patrol"]),
        "obstacle_delay": small_or_huge((0, 20), (10**8, 10**15)),
        "obstacle_patrol_points": small_or_huge((1, 8), (10**8, 10**15)),
        "obstacle_lead_steps": st.floats(0, 1e12),
    }
)
CASES = st.one_of(
    st.fixed_dictionaries({"domain": DOMAINS, "policy": st.just("baseline")}),
    st.fixed_dictionaries(
        {
            "domain": DOMAINS,
            "policy": st.just("mpc"),
            "options": st.fixed_dictionaries(
                {
                    "candidates": small_or_huge((3, 12), (10**6, 10**12)),
                    "horizon": small_or_huge((1, 8), (10**7, 10**12)),
                }
            ),
        }
    ),
    st.fixed_dictionaries(
        {
            "domain": DOMAINS,
            "policy": st.just("greedy"),
            "options": st.fixed_dictionaries({"headings": small_or_huge((1, 16), (10**7, 10**12))}),
        }
    ),
)


@settings(max_examples=2, derandomize=True, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(CASES, min_size=12, max_size=12))
def test_drawn_domains_and_planner_options_finish_or_fail_in_one_line_within_4_gib(tmp_path_factory, cases):
    path = tmp_path_factory.mktemp("cases") / "cases.json"
    path.write_text(json.dumps(cases))
    child = subprocess.run(
        [sys.executable, str(CHILD), str(path), str(LIMIT)], capture_output=True, text=True, timeout=600
    )
    assert child.returncode == 0, child.stderr[-3000:]
    results = json.loads(child.stdout.strip().splitlines()[-1])
    crashes = [(case, r) for case, r in zip(cases, results, strict=True) if r.startswith("crash")]
    assert not crashes, crashes[0]
    assert any(r == "ok" for r in results) or all(r.startswith("error") for r in results)


def test_the_shipped_domains_still_load():
    for name in ("simple", "dynamic", "large", "agile", "crowd", "agile_partial"):
        load_domain(name)
