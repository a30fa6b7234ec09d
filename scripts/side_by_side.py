"""Two policies on the same problem, drawn side by side (whole episodes, as ``robosoccer render``).

    python scripts/side_by_side.py --domain agile --problem-seed 10 --problem 0 \\
        --left model:runs/x/model.zip --right mpc --out docs/_static/side_by_side.png

A side is ``model`` (the embedded model), ``model:PATH``, or another policy kind of
``robosoccer eval --policy`` (``baseline``, ``mpc``, ``greedy``, ...). The picture is
written whole (a temporary file, then renamed).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from sb3_robosoccer.common.fileio import atomic_path  # noqa: E402
from sb3_robosoccer.evaluation.factory import make_policy  # noqa: E402
from sb3_robosoccer.sim.episode import record_episode  # noqa: E402
from sb3_robosoccer.viz import rendering  # noqa: E402


def side(spec: str, domain: str, seed: int, problem: int):
    """(label, episode) of one side."""
    kind, _, path = spec.partition(":")
    team, config, _ = make_policy(kind, path or None, domain)
    label = Path(path).parent.name if path else ("embedded model" if kind == "model" else kind)
    return label, record_episode(config, seed, problem, team)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="agile")
    parser.add_argument("--problem-seed", type=int, default=10)
    parser.add_argument("--problem", type=int, default=0)
    parser.add_argument("--left", default="model")
    parser.add_argument("--right", default="mpc")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    sides = [side(s, args.domain, args.problem_seed, args.problem) for s in (args.left, args.right)]
    config = sides[0][1].config
    fig = Figure(figsize=(15.0, 5.6), dpi=110, layout="constrained")
    for i, (label, episode) in enumerate(sides):
        ax = fig.add_subplot(1, 2, i + 1)
        rendering.draw_field(ax, config)
        rendering.draw_scene(
            ax, episode, episode.n_steps, trails=True, start_markers=True, fade_reached=False
        )
        ax.set_xticks(np.arange(0, config.field.length + 1e-9, 1.0))
        ax.set_yticks(np.arange(0, config.field.width + 1e-9, 1.0))
        ax.set_title(f"{label}: {rendering._summary(episode)}", fontsize=9)
    with atomic_path(args.out) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight", pad_inches=0.1)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
