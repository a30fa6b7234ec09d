"""What seeing every entity is worth: a model with its training slots against every entity.

For a model whose policy scores any number of entity slots (the embedded heading
policy), evaluates on the same problems the straight line, the model with the slots it
was trained with (``entity_slots="model"``: the closest entities fill them) and the
model with every entity of the domain (``"all"``); prints and writes, per domain, each
model variant minus the straight line and all minus model, paired, with 95% intervals.

    python studies/entity_slots.py --domains crowd,a5_o50,a11_o50 --seeds 0,1 --problems 50 \\
        --out runs/entity_slots.csv

A domain is a built-in name, a YAML path, or ``aA_oO``: the agile domain with A agents and
O opponents (a cell of ``robosoccer scaling``'s grid). Tune on seeds of your own; not a
test.
"""

from __future__ import annotations

import argparse
import re

import pandas as pd

from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import describe, paired_differences, write_csv
from sb3_robosoccer.evaluation.runner import evaluate
from sb3_robosoccer.sim.domains import DomainConfig, load_domain

CELL = re.compile(r"a(\d+)_o(\d+)")


def domain(name: str) -> DomainConfig:
    """A built-in domain, a YAML file, or an agile grid cell ``aA_oO``."""
    cell = CELL.fullmatch(name)
    if cell is None:
        return load_domain(name)
    agents, opponents = (int(g) for g in cell.groups())
    return load_domain("agile").replace(n_agents=agents, n_obstacles=opponents, name=f"agile_{name}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default=None, help="a model file (default: the embedded model)")
    parser.add_argument("--domains", default="crowd")
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--problems", type=int, default=50)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    rows = []
    for name in args.domains.split(","):
        config = domain(name)
        base, base_config, _ = make_policy("baseline", None, config)
        frames = [evaluate(base, base_config, seeds=seeds, problems=args.problems).assign(policy="baseline")]
        slots = {}
        for variant in ("model", "all"):
            policy, seen, _ = make_policy("model", args.model, config, entity_slots=variant)
            slots[variant] = seen.entity_slots
            frames.append(evaluate(policy, seen, seeds=seeds, problems=args.problems).assign(policy=variant))
        episodes = pd.concat(frames, ignore_index=True)
        for a, b in (("model", "baseline"), ("all", "baseline"), ("all", "model")):
            d = describe(paired_differences(episodes, a, b).score)
            rows.append(
                dict(
                    domain=config.name, entities=config.n_entities, slots_model=slots["model"],
                    slots_all=slots["all"], comparison=f"{a} - {b}", mean=round(d["mean"], 2),
                    ci95_low=round(d["ci95_low"], 2), ci95_high=round(d["ci95_high"], 2),
                )
            )  # fmt: skip
            interval = f"({d['ci95_low']:+.1f} .. {d['ci95_high']:+.1f})"
            print(f"{config.name:16s} {a:5s} - {b:8s} {d['mean']:+7.1f} {interval}")
    if args.out:
        write_csv(pd.DataFrame(rows), args.out)


if __name__ == "__main__":
    main()
