"""The embedded heading policy's batched inference at one block size, for A/B runs.

    for i in 1 2 3 4; do for k in 2816 5632; do
        taskset -c 0 python studies/heading_blocks.py --entities $k
    done; done

``predict`` on ``benchmarks/bench_extractors.py``'s batch (1024 agents of the crowd domain, 44 slots),
the embedded model's network and acting, with
:data:`~sb3_robosoccer.policies.choice.INFERENCE_ENTITIES` set to ``--entities`` (5632:
the earlier 128 rows a block). One size per process: alternating sizes in one process
lets the allocator's cache of the other size's blocks bias the result. Prints the
median and the minimum over ``--repeats`` calls, in us per agent.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_extractors import observations  # noqa: E402

from sb3_robosoccer.agents.models import load_default_model
from sb3_robosoccer.dagger import DAgger  # noqa: E402
from sb3_robosoccer.envs import make_vec_env  # noqa: E402
from sb3_robosoccer.policies import choice  # noqa: E402
from sb3_robosoccer.sim.domains import load_domain


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--entities", type=int, default=choice.INFERENCE_ENTITIES)
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()
    th.set_num_threads(1)
    env = make_vec_env(load_domain("crowd").replace(observation={"mode": "entities"}), n_envs=1, seed=0)
    kwargs = dict(load_default_model().policy_kwargs)
    model = DAgger("HeadingChoicePolicy", env, expert="greedy", policy_kwargs=kwargs, device="cpu", seed=0)
    obs = observations("entities")
    choice.INFERENCE_ENTITIES = args.entities
    model.predict(obs, deterministic=True)
    runs = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        model.predict(obs, deterministic=True)
        runs.append((time.perf_counter() - start) / len(obs) * 1e6)
    print(f"entities {args.entities}: {statistics.median(runs):.2f} us per agent (min {min(runs):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
