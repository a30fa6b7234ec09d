"""The paper's protocol: learning curves over checkpoints, and the whole reproduction.

:func:`checkpoint_curves` evaluates every checkpoint of one or more training runs on
the given domains (decentralized, the same problems for every checkpoint) next to the
baseline, the data of the paper's Figures 2-4. :func:`reproduce` runs the paper's
protocol end to end: train the paper config on seeds 10, 11 and 12, evaluate the
checkpoints on the three domains with 100 problems per seed, write the CSVs, the
figures and a Figure-1-style trajectory picture.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_robosoccer.agents.adapters import ModelPolicy, domain_for_model
from sb3_robosoccer.agents.models import load_model
from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.common.outputs import OutputFolder
from sb3_robosoccer.evaluation.factory import make_policy
from sb3_robosoccer.evaluation.results import episodes_for_csv, summarize, timing_table, write_csv
from sb3_robosoccer.evaluation.runner import evaluate, run_policies
from sb3_robosoccer.sim.baselines import TargetToTargetPolicy
from sb3_robosoccer.training.checkpoints import list_checkpoints
from sb3_robosoccer.training.config import builtin_train_config, load_train_config

__all__ = ["CURVE_METRICS", "REPRODUCE_FILES", "checkpoint_curves", "reproduce"]

#: The paper's three metrics, per problem.
CURVE_METRICS = ("collisions", "targets_reached", "score")

Progress = Callable[[str], None]

#: What :func:`reproduce` writes beside its runs, for the three paper domains.
REPRODUCE_FILES = [
    "curves.csv",
    "figure2_simple.png",
    "figure3_dynamic.png",
    "figure4_large.png",
    "episodes.csv",
    "summary.csv",
    "timing.csv",
    "figure1_trajectory.png",
]


def checkpoint_curves(
    run_dirs: Sequence[str | Path],
    domains: Sequence[str] = ("simple", "dynamic", "large"),
    seeds: Sequence[int] = (10, 11, 12),
    problems: int = 100,
    progress: Progress | None = None,
) -> pd.DataFrame:
    """Mean metrics of every checkpoint of every run, and of the baseline, per domain.

    :return: long format: ``run, training_seed, training_step, domain, policy, metric,
        mean, n`` (the baseline has ``run`` and ``training_seed`` empty and one row per
        training step of the first run, so it draws as a line)
    :raises ConfigError: a run folder without checkpoints
    """
    rows: list[dict] = []
    steps_seen: list[int] = []
    for run_dir in map(Path, run_dirs):
        checkpoints = list_checkpoints(run_dir)
        if not checkpoints:
            raise ConfigError(f"{run_dir}: no checkpoints (is it a run folder of robosoccer train?)")
        config = load_train_config(run_dir / "config.yaml")
        for step, path in checkpoints:
            model = load_model(path)
            for domain in domains:
                frame = evaluate(
                    ModelPolicy(model, "trained"), domain_for_model(domain, model), seeds, problems
                )
                rows += _metric_rows(frame, str(run_dir), config.seed, step, domain, "trained")
            if progress is not None:
                progress(f"{run_dir.name} step {step}")
            steps_seen.append(step)
    for domain in domains:
        frame = evaluate(TargetToTargetPolicy(), domain, seeds, problems)
        for step in sorted(set(steps_seen)):
            rows += _metric_rows(frame, "", pd.NA, step, domain, "baseline")
    return pd.DataFrame(rows)


def _metric_rows(frame: pd.DataFrame, run: str, seed: Any, step: int, domain: str, policy: str) -> list[dict]:
    """One curve point per metric: the mean over the problems of ``frame``."""
    return [
        dict(
            run=run,
            training_seed=seed,
            training_step=step,
            domain=domain,
            policy=policy,
            metric=metric,
            mean=float(frame[metric].mean()),
            n=len(frame),
        )
        for metric in CURVE_METRICS
    ]


def reproduce(
    out: str | Path,
    config: str | Path = "paper",
    training_seeds: Sequence[int] = (10, 11, 12),
    seeds: Sequence[int] = (10, 11, 12),
    problems: int = 100,
    domains: Sequence[str] = ("simple", "dynamic", "large"),
    force: bool = False,
    progress: Progress | None = None,
    backend: str = "serial",
    address: str | None = None,
    folder: OutputFolder | None = None,
) -> dict[str, Path]:
    """The paper's protocol end to end; returns the files written, by name.

    The folder is written as a unit (:mod:`sb3_robosoccer.common.outputs`): the runs in
    place as they train (a rerun continues them), the tables and figures committed
    together at the end. ``folder`` is ``out`` opened by the caller (the CLI, which
    records its own arguments); by default this function opens it.

    The trainings run through :func:`sb3_robosoccer.experiments.tasks.run_tasks`: one after another
    in this process (``backend="serial"``), or as Ray tasks (``"ray"``, on the cluster at
    ``address`` or a local Ray); a finished run of the same config is kept, an
    unfinished one continues from its last checkpoint, ``force`` trains them anew.

    Writes ``OUT/runs/SEED/`` (the training runs), ``OUT/curves.csv`` and
    ``OUT/figure{2,3,4}_{domain}.png`` (learning curves against the baseline),
    ``OUT/episodes.csv``, ``OUT/summary.csv`` and ``OUT/timing.csv`` (the final models of
    every seed and the baseline on every domain), and ``OUT/figure1_trajectory.png`` (the final model of the
    first seed on problem 0 of seed 10 of the simple domain).
    """
    out = Path(out).resolve()  # Ray workers may run in another folder
    if folder is None:
        args = {"config": str(config), "training_seeds": list(training_seeds), "seeds": list(seeds)}
        args |= {"problems": problems, "domains": list(domains), "force": force}
        files = [*REPRODUCE_FILES[:1], *REPRODUCE_FILES[4:]]
        files += [f"figure{n}_{d}.png" for n, d in enumerate(domains, start=2)]
        options = {"in_place": ["runs"], "force": force, "say": progress}
        with OutputFolder(out, "reproduce", args, files=files, **options) as opened:
            return reproduce(
                out,
                config,
                training_seeds,
                seeds,
                problems,
                domains,
                force,
                progress,
                backend,
                address,
                folder=opened,
            )
    from sb3_robosoccer.experiments.sweep import train_run
    from sb3_robosoccer.experiments.tasks import run_tasks
    from sb3_robosoccer.sim.episode import record_episode
    from sb3_robosoccer.viz import plotting, rendering

    folder.start()
    path = Path(config) if Path(config).exists() else builtin_train_config(str(config))
    run_dirs = [out / "runs" / f"seed{seed}" for seed in training_seeds]
    # The trainings are independent: run_tasks runs them here one after another, or on Ray.
    configs = [load_train_config(path, [f"seed={seed}"]).resolved() for seed in training_seeds]

    def report(result: Any) -> None:
        seed = training_seeds[result.index]
        if result.ok and progress is not None:
            wall = result.value["train_s"]
            progress(f"trained seed {seed} in {wall:.1f} s" if wall == wall else f"kept seed {seed}")

    args = [(c, str(d), force) for c, d in zip(configs, run_dirs, strict=True)]
    for result in run_tasks(train_run, args, backend, address=address, on_result=report):  # type: ignore[arg-type]
        if not result.ok:
            raise ConfigError(f"training seed {training_seeds[result.index]} failed: {result.error}")
    curves = checkpoint_curves(run_dirs, domains, seeds, problems, progress)
    write_csv(curves, folder.stage("curves.csv"))
    names = {"curves": "curves.csv"}
    for number, domain in enumerate(domains, start=2):
        names[f"figure{number}"] = f"figure{number}_{domain}.png"
        plotting.plot_curves(curves, domain, folder.stage(names[f"figure{number}"]))
    finals = []
    for run_dir in run_dirs:
        for domain in domains:
            policy, domain_config, model_file = make_policy("model", run_dir / "model.zip", domain)
            policy.name = f"trained_{run_dir.name}"
            finals.append((policy, domain_config, model_file))
    for domain in domains:
        finals.append(make_policy("baseline", None, domain))
    episodes, _ = run_policies(finals, seeds, problems)
    names |= {"episodes": "episodes.csv", "summary": "summary.csv", "timing": "timing.csv"}
    write_csv(episodes_for_csv(episodes), folder.stage("episodes.csv"))
    write_csv(summarize(episodes), folder.stage("summary.csv"))
    write_csv(timing_table(episodes), folder.stage("timing.csv"))
    model = load_model(run_dirs[0] / "model.zip")
    simple = domain_for_model("simple", model)
    episode = record_episode(simple, 10, 0, ModelPolicy(model, config=simple))
    names["figure1"] = "figure1_trajectory.png"
    rendering.plot_episode(episode, folder.stage("figure1_trajectory.png"))
    folder.commit()
    return {key: out / name for key, name in names.items()}
