"""Regenerate the embedded default model (sb3_robosoccer/data/default_model.zip and .json).

    python scripts/make_default_model.py

runs the command recorded in the JSON file, ``robosoccer train --config default --seed 10
--out runs/default_seed10 --force``, then copies the model into the package and records
the command, the package version, the wall time, the observation settings and the sha256.
"""

from __future__ import annotations

import hashlib
import json
import platform
import shlex
import shutil
import subprocess
import sys
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "robosoccer train --config default --seed 10 --out runs/default_seed10 --force --no-progress"


def main() -> int:
    start = time.perf_counter()
    subprocess.run(shlex.split(COMMAND), cwd=ROOT, check=True)
    wall = time.perf_counter() - start
    import sb3_robosoccer
    from sb3_robosoccer.fileio import atomic_path
    from sb3_robosoccer.reinforce import BatchMeanREINFORCE

    source = ROOT / "runs" / "default_seed10" / "model.zip"
    target = ROOT / "sb3_robosoccer" / "data" / "default_model.zip"
    with atomic_path(target) as tmp:
        shutil.copyfile(source, tmp)
    model = BatchMeanREINFORCE.load(target, device="cpu")
    info = {
        "command": COMMAND,
        "package_version": sb3_robosoccer.__version__,
        "date": date.today().isoformat(),
        "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
        "wall_time_s": round(wall, 1),
        "algorithm": "BatchMeanREINFORCE",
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
