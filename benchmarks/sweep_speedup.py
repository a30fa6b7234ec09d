"""Wall time of a sweep serially against a local Ray with two workers (docs/performance.md).

    python benchmarks/sweep_speedup.py [--sweep benchmarks/sweep_4trials.yaml] [--repeats 3]

runs ``robosoccer sweep SWEEP --backend serial`` and ``robosoccer sweep SWEEP
--max-concurrent 2`` (a local Ray on this machine's cores) as fresh processes, in turns,
each into a new folder, and times the whole command (imports, Ray's start, every trial).
Prints the times, the 1-minute load average after each pair (the work of others on a
shared machine takes cores from the two workers first), their medians and the speedup,
and checks that both give the same numbers in ``trials.csv``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent


def run(sweep: Path, out: Path, *flags: str) -> float:
    cli = "import sys; from sb3_robosoccer.cli import app; sys.argv[0] = 'robosoccer'; app()"
    command = [sys.executable, "-c", cli, "sweep", str(sweep), "--out", str(out), *flags]
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path, default=HERE / "sweep_4trials.yaml")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    times: dict[str, list[float]] = {"serial": [], "ray": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            times["serial"].append(run(args.sweep, Path(tmp) / f"serial{i}", "--backend", "serial"))
            times["ray"].append(
                run(args.sweep, Path(tmp) / f"ray{i}", "--backend", "ray", "--max-concurrent", "2")
            )
            load = os.getloadavg()[0]  # other work on the machine takes cores from the workers
            print(
                f"repeat {i + 1}: serial {times['serial'][-1]:.1f} s, ray {times['ray'][-1]:.1f} s "
                f"(load average {load:.1f})",
                flush=True,
            )
        metrics = [
            c for c in pd.read_csv(Path(tmp) / "serial0" / "trials.csv").columns if c.endswith("_score")
        ]
        same = all(
            pd.read_csv(Path(tmp) / f"{b}{i}" / "trials.csv")[metrics].equals(
                pd.read_csv(Path(tmp) / "serial0" / "trials.csv")[metrics]
            )
            for b in ("serial", "ray")
            for i in range(args.repeats)
        )
    serial, ray = statistics.median(times["serial"]), statistics.median(times["ray"])
    print(f"machine: {os.cpu_count()} cores; median serial {serial:.1f} s, ray (2 workers) {ray:.1f} s")
    print(f"speedup {serial / ray:.2f}x; same numbers serially and on Ray: {same}")


if __name__ == "__main__":
    main()
