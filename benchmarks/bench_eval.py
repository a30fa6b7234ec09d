"""Time decentralized evaluation: one domain's 300 problems (3 seeds x 100) per policy.

    taskset -c 0 python benchmarks/bench_eval.py --out results/bench/eval.csv

Times ``sb3_robosoccer.evaluation.runner.evaluate`` (problem generation, the batched world,
observations and the batched policy call of every step) for the embedded model and the
baseline on every domain; the median of ``--repeats`` runs after a warm-up run.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import pandas as pd  # noqa: E402
import torch as th  # noqa: E402

from sb3_robosoccer.evaluation.factory import make_policy  # noqa: E402
from sb3_robosoccer.evaluation.results import write_csv  # noqa: E402
from sb3_robosoccer.evaluation.runner import evaluate  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--problems", type=int, default=100)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    rows = []
    for domain in ("simple", "dynamic", "large"):
        for kind in ("model", "baseline"):
            policy, config, _ = make_policy(kind, None, domain)
            times = []
            for r in range(args.repeats + 1):
                start = time.perf_counter()
                frame = evaluate(policy, config, (10, 11, 12), args.problems)
                if r:
                    times.append(time.perf_counter() - start)
            rows.append(
                dict(
                    domain=domain,
                    policy=policy.name,
                    problems=len(frame),
                    median_s=statistics.median(times),
                    min_s=min(times),
                    decision_ms=float(frame.decision_ms.iloc[0]),
                )
            )
            print(rows[-1], flush=True)
    table = pd.DataFrame(rows)
    print(table.to_string(index=False))
    if args.out:
        write_csv(table, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
