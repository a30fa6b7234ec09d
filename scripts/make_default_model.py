"""Regenerate the embedded default model (sb3_robosoccer/data/default_model.zip and .json).

    python scripts/make_default_model.py [--config heading_reinforce --seed 1] \\
        [--from-run runs/heading_reinforce_seed1] [--shield 0 --shield-penalty 30] [--tracking ""]

runs ``robosoccer train --config CONFIG --seed SEED --out runs/CONFIG_seedSEED --force``,
then saves the model into the package, without the run's last rollout state, and records
the command, the package version, the wall time, the algorithm, the policy, the
observation settings and the sha256. The defaults are the embedded model's own config
and seed (the command recorded in the JSON file). ``--from-run`` takes the model of a
finished run folder instead of training again, after checking that the run's config is
that command's config up to the wall-time limit, and that it finished every training
step (training is deterministic, and a resumed run continues bit for bit: the command
gives the same weights); the wall time is then the run's, summed over its resumes.
``--shield`` (and ``--shield-penalty``) save the trained weights acting with the heading
policy's one-step shield, and ``--tracking`` (``""``: the defaults, or
``"gain=0.2,coast=3"``) with the tracker of partially observed entities
(:mod:`sb3_robosoccer.sim.tracking`), both recorded in the JSON file as ``acting``.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import platform
import shlex
import subprocess
import sys
import time
from datetime import date
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def run_wall_time(elapsed: Any) -> float:
    """A run's training wall time from progress.csv's ``time/time_elapsed``, which starts
    again from 0 when a run is resumed: the sum of each segment's last value."""
    values = [float(v) for v in elapsed]
    return sum(a for a, b in zip(values, values[1:], strict=False) if b < a) + values[-1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--config", default="heading_reinforce", help="a built-in train config or a YAML file"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--from-run", type=Path, default=None, help="a finished run of that config and seed")
    parser.add_argument("--shield", type=float, default=None, help="act with the shield, this margin")
    parser.add_argument("--shield-penalty", type=float, default=None, help="its penalty (default: forbid)")
    parser.add_argument("--tracking", default=None, help='act with the tracker: "" or "gain=G,coast=C"')
    args = parser.parse_args()
    import pandas as pd

    import sb3_robosoccer
    from sb3_robosoccer.agents.acting import KEEP, act_with
    from sb3_robosoccer.agents.models import ROLLOUT_STATE, load_model
    from sb3_robosoccer.common.fileio import atomic_path
    from sb3_robosoccer.sim.tracking import parse_tracking
    from sb3_robosoccer.training.config import builtin_train_config, builtin_train_configs, load_train_config

    out = f"runs/{Path(args.config).stem}_seed{args.seed}"
    command = f"robosoccer train --config {args.config} --seed {args.seed} --out {out} --force --no-progress"
    if args.from_run is None:
        start = time.perf_counter()
        subprocess.run(shlex.split(command), cwd=ROOT, check=True)
        wall = time.perf_counter() - start
        source = ROOT / out / "model.zip"
    else:
        path = builtin_train_config(args.config) if args.config in builtin_train_configs() else args.config
        wanted = load_train_config(path, [f"seed={args.seed}"])
        ran = load_train_config(args.from_run / "config.yaml")
        # The wall-time limit decides only when a run stops, not its weights: a run that
        # finished every training step under another limit (or resumed past it) is the same.
        if dataclasses.replace(ran, max_wall_time_s=wanted.max_wall_time_s) != wanted:
            print(f"error: {args.from_run} was not trained with {args.config} and seed {args.seed}")
            return 1
        progress = pd.read_csv(args.from_run / "progress.csv")
        if int(progress["time/iterations"].max()) < wanted.training_steps:
            print(f"error: {args.from_run} stopped before its {wanted.training_steps} training steps")
            return 1
        wall = run_wall_time(progress["time/time_elapsed"])
        source = args.from_run / "model.zip"
    target = ROOT / "sb3_robosoccer" / "data" / "default_model.zip"
    shield = {"shield": args.shield, "shield_penalty": args.shield_penalty}
    try:
        tracking = None if args.tracking is None else parse_tracking(args.tracking)
    except ValueError as error:
        print(f"error: --tracking: {error}")
        return 2
    acting = {**(shield if args.shield is not None else {}), **({"tracking": tracking} if tracking else {})}
    with atomic_path(target) as tmp:
        trained = load_model(source)
        if acting:  # the trained weights, acting with the shield, the tracker (robosoccer model act)
            trained = act_with(
                trained,
                shield=KEEP if args.shield is None else args.shield,
                shield_penalty=args.shield_penalty,
                tracking=KEEP if tracking is None else tracking,
                source=str(source),
            )
        # Not the run's last rollout state (2,048 worlds' observations, 6 MB): only a
        # resumed run needs it, and the package's model is acted with or fine-tuned from.
        trained.save(tmp, exclude=ROLLOUT_STATE)
    model = load_model(target)
    info = {
        "command": command,
        "package_version": sb3_robosoccer.__version__,
        "date": date.today().isoformat(),
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "wall_time_s": round(wall, 1),
        "algorithm": type(model).__name__,
        "policy": type(model.policy).__name__,
        **({"acting": acting} if acting else {}),
        "observation": model.robosoccer_observation,
        "observation_shape": list(model.observation_space.shape),
        "num_timesteps": int(model.num_timesteps),
        "sha256": hashlib.sha256(target.read_bytes()).hexdigest(),
    }
    with atomic_path(target.with_suffix(".json")) as tmp:
        tmp.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(info, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
