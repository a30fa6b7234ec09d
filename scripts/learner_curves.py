"""Learning curves of a training run: the share of the MPC's gain over the straight line
that each checkpoint captures, per domain, against training time.

For every checkpoint of RUN (``robosoccer train``'s ``checkpoints/``) and every domain,
the checkpoint, the straight line and the MPC play the same problems (tuning seeds by
default: never the test seeds 10-12 while tuning); the share is
``(model - straight line) / (MPC - straight line)`` of the mean scores. The training
time of a checkpoint is the run's ``time/time_elapsed`` at that update (``progress.csv``).

    python scripts/learner_curves.py RUN [--domains simple,dynamic,large,agile,crowd,agile_partial]
        [--seeds 0] [--problems 20] [--every 1] [--out results/learner/curves] [--replot]

Writes OUT.csv (one row per checkpoint and domain) and OUT.png, each whole.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import torch as th  # noqa: E402

from sb3_robosoccer.common.fileio import atomic_path  # noqa: E402
from sb3_robosoccer.evaluation.factory import make_policy  # noqa: E402
from sb3_robosoccer.evaluation.runner import evaluate  # noqa: E402
from sb3_robosoccer.training.checkpoints import list_checkpoints  # noqa: E402

DOMAINS = "simple,dynamic,large,agile,crowd,agile_partial"


def mean_score(kind: str, model: str | None, domain: str, seeds: list[int], problems: int) -> float:
    policy, config, _ = make_policy(kind, model, domain)
    return float(evaluate(policy, config, seeds=seeds, problems=problems).score.mean())


def elapsed_minutes(run: Path) -> dict[int, float]:
    """Training minutes at each logged update (``progress.csv``), 0 at step 0."""
    progress = pd.read_csv(run / "progress.csv")
    minutes = dict(zip(progress["time/iterations"], progress["time/time_elapsed"] / 60, strict=True))
    return {0: 0.0} | {int(k): float(v) for k, v in minutes.items()}


def curves(run: Path, domains: list[str], seeds: list[int], problems: int, every: int = 1) -> pd.DataFrame:
    minutes = elapsed_minutes(run)
    references = {
        d: (mean_score("baseline", None, d, seeds, problems), mean_score("mpc", None, d, seeds, problems))
        for d in domains
    }
    rows = []
    checkpoints = list_checkpoints(run)
    for step, path in checkpoints[::-every][::-1]:  # every n-th, ending with the last
        for domain in domains:
            base, mpc = references[domain]
            score = mean_score("model", str(path), domain, seeds, problems)
            rows.append(dict(run=run.name, step=step, minutes=minutes.get(step, float("nan")), domain=domain,
                             seeds=",".join(map(str, seeds)), problems=problems,
                             score=score, baseline=base, mpc=mpc,
                             mpc_gain_captured=(score - base) / (mpc - base)))  # fmt: skip
            print(
                f"step {step:>6} {domain:<14} score {score:8.2f}  share {rows[-1]['mpc_gain_captured']:+.2f}"
            )
    return pd.DataFrame(rows)


def plot(table: pd.DataFrame, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for domain, rows in table.groupby("domain", sort=False):
        ax.plot(rows.minutes, 100 * rows.mpc_gain_captured, marker="o", ms=3, label=domain)
    ax.axhline(0, color="grey", lw=0.8)
    low = max(-50.0, 100 * float(table.mpc_gain_captured.min()))
    ax.set_ylim(low - 5, 100)  # an untrained checkpoint can lose thousands of percent: off the axis
    ax.set_xlabel("training time (minutes)")
    ax.set_ylabel("share of the MPC's gain (%)")
    seeds = ",".join(str(s) for s in sorted(set(table.attrs.get("seeds", []))))
    ax.set_title(
        f"{table.run.iloc[0]}: checkpoints on seeds {seeds}, {table.attrs.get('problems')} problems each"
    )
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(out) as path:
        fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--domains", default=DOMAINS)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--problems", type=int, default=20)
    parser.add_argument("--every", type=int, default=1, help="every n-th checkpoint, ending with the last")
    parser.add_argument("--out", type=Path, default=Path("results/learner/curves"))
    parser.add_argument("--replot", action="store_true", help="redraw OUT.png from OUT.csv, nothing run")
    args = parser.parse_args()
    if args.replot:
        table = pd.read_csv(args.out.with_suffix(".csv"))
        table.attrs.update(
            seeds=[int(s) for s in str(table.seeds.iloc[0]).split(",")], problems=table.problems[0]
        )
        plot(table, args.out.with_suffix(".png"))
        return
    th.set_num_threads(1)
    seeds = [int(s) for s in args.seeds.split(",")]
    if set(seeds) & {10, 11, 12}:
        print("note: seeds 10-12 are the test seeds; tune on others")
    table = curves(args.run, args.domains.split(","), seeds, args.problems, args.every)
    table.attrs.update(seeds=seeds, problems=args.problems)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out.with_suffix(".csv")) as path:
        table.to_csv(path, index=False)
    plot(table, args.out.with_suffix(".png"))
    print(f"wrote {args.out.with_suffix('.csv')}, {args.out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
