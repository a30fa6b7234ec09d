"""Time ORCA's decision per agent-step: the compiled kernels against the numpy version.

Run on one core, as docs/performance.md reports it:

    taskset -c 0 python benchmarks/bench_orca.py --domains simple,large --worlds 10,100,1000 --repeats 21

For each domain and batch size, ``--states`` consecutive states of an ORCA episode
(seed 10, problems 0..B-1, after ``--skip`` steps, so that velocities are estimated,
chasers have moved and some agents are done) are recorded with their estimated
velocities; each timed run decides on all of them, once with the compiled path
(:class:`~sb3_robosoccer.planners.orca.ORCAPolicy`, its memory excluded) and once with
the numpy implementation it replaced (``tests/orca_numpy.py``), which must give the
same actions; and once with the whole ``ORCAPolicy.__call__`` (the velocity memory
included, what ``eval``'s ``decision_ms`` times). The time per agent-step counts the
agents in play only. Medians of ``--repeats`` runs after a warm-up run (the first call
compiles, or loads the cache); the three take turns within each repeat.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from sb3_robosoccer import World  # noqa: E402
from sb3_robosoccer.common.fileio import atomic_path  # noqa: E402
from sb3_robosoccer.experiments.bench import machine_line  # noqa: E402
from sb3_robosoccer.planners.orca import ORCAPolicy  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from orca_numpy import reference_actions  # noqa: E402  (the test oracle, tests/orca_numpy.py)


def record(domain: str, n_worlds: int, skip: int, states: int) -> tuple[ORCAPolicy, list[tuple]]:
    """(policy, [(state, agent_vel, obstacle_vel), ...]) along an ORCA episode."""
    world = World(domain)
    world.reset(10, np.arange(n_worlds))
    policy = ORCAPolicy(domain)
    out = []
    for step in range(skip + states):
        state = world.state.copy()
        agent_vel, obstacle_vel = policy.velocities(state)
        if step >= skip:
            out.append((state, agent_vel, obstacle_vel))
        world.step(policy._actions(state, agent_vel, obstacle_vel))
    return policy, out


def time_paths(paths: dict[str, Callable[..., np.ndarray]], states: list[tuple], repeats: int) -> dict:
    """{name: (median, min) seconds of deciding once on every recorded state}.

    The paths take turns within each repeat (on a shared machine, the load then falls on
    all of them alike); one warm-up pass each first.
    """
    runs: dict[str, list[float]] = {name: [] for name in paths}
    for r in range(repeats + 1):
        for name, act in paths.items():
            start = time.perf_counter()
            for x in states:
                act(*x)
            if r:
                runs[name].append(time.perf_counter() - start)
    return {name: (statistics.median(t), min(t)) for name, t in runs.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domains", default="simple,large")
    parser.add_argument("--worlds", default="10,100,1000")
    parser.add_argument("--skip", type=int, default=10, help="steps before the recorded states")
    parser.add_argument("--states", type=int, default=10, help="recorded states per timed run")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", type=Path, default=None, help="CSV file for the medians")
    args = parser.parse_args(argv)

    rows = []
    for domain in args.domains.split(","):
        for n_worlds in (int(x) for x in args.worlds.split(",")):
            policy, states = record(domain, n_worlds, args.skip, args.states)
            agent_steps = sum(int((~s.done).sum()) for s, _, _ in states)
            for s, av, ov in states:
                same = np.array_equal(policy._actions(s, av, ov), reference_actions(policy, s, av, ov))
                if not same:
                    raise AssertionError(f"{domain}, {n_worlds} worlds: the two paths disagree")
            row = dict(domain=domain, n_worlds=n_worlds, agent_steps_per_run=agent_steps)
            paths = {
                "compiled": policy._actions,
                "numpy": lambda *x, policy=policy: reference_actions(policy, *x),
                # The whole call, with the velocity memory (what eval's decision_ms times).
                "call": lambda state, *_, policy=policy: policy(None, state),
            }
            for name, (median, best) in time_paths(paths, states, args.repeats).items():
                row[f"{name}_us_per_agent_step"] = median / agent_steps * 1e6
                row[f"{name}_min_us_per_agent_step"] = best / agent_steps * 1e6
            row["speedup"] = row["numpy_us_per_agent_step"] / row["compiled_us_per_agent_step"]
            rows.append(row)
    table = pd.DataFrame(rows)
    print(machine_line(f"median of {args.repeats} runs over {args.states} states each"))
    print(table.to_string(index=False, float_format=lambda x: f"{x:.3g}"))
    if args.out:
        with atomic_path(args.out) as tmp:
            table.to_csv(tmp, index=False)
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
