"""``robosoccer train``, ``curves`` and ``reproduce``: training runs and their learning curves."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from sb3_robosoccer.cli.app import CliError, app, fail, invocation, output_folder, reports_errors, say
from sb3_robosoccer.cli.options import (
    TRAIN_SEED_MAX,
    ForceOpt,
    ProblemsOpt,
    SeedList,
    SeedsOpt,
    domain_list,
    parse_training_seeds,
)
from sb3_robosoccer.sim.domains import load_domain

__all__ = ["curves", "reproduce", "train", "train_config_path"]


def train_config_path(value: str) -> Path:
    """A shipped config name (``paper``, ``default``, ``ppo``) or a path."""
    from sb3_robosoccer.training.config import builtin_train_config, builtin_train_configs

    path = Path(value)
    if not path.exists() and path.suffix == "":
        if builtin_train_config(value).is_file():
            return builtin_train_config(value)
        raise CliError(
            f"--config: {value!r} is no built-in config ({', '.join(builtin_train_configs())}) "
            "and no file; give one of those or the path of a YAML file"
        )
    return path


@app.command(short_help="Train a policy from a YAML config into a run folder.")
@reports_errors
def train(
    config: Annotated[
        str,
        typer.Option(
            "--config", "-c", help="Training config: paper, default, ppo, or the path of a YAML file."
        ),
    ] = "default",
    seed: Annotated[
        int | None, typer.Option(min=0, max=TRAIN_SEED_MAX, help="Override the config's seed.")
    ] = None,
    steps: Annotated[
        int | None, typer.Option(min=1, help="Override the number of training steps (updates).")
    ] = None,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Run folder (default: runs/CONFIG_seedSEED).")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a config key, e.g. --set hyperparams.learning_rate=1e-3."),
    ] = None,
    resume: Annotated[
        Path | None, typer.Option(help="Continue the run in this folder from its last checkpoint.")
    ] = None,
    force: Annotated[bool, typer.Option(help="Overwrite a finished run in the output folder.")] = False,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    verbose: Annotated[bool, typer.Option(help="Also print SB3's log tables.")] = False,
) -> None:
    """Train a policy (BatchMeanREINFORCE, PPO or DAgger) from a YAML config into a run
    folder; a rounds config (a ``rounds`` key) trains pursuers and planner in turn."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from sb3_robosoccer.common.config import read_yaml
    from sb3_robosoccer.experiments.rounds import is_rounds_config
    from sb3_robosoccer.training.config import load_train_config
    from sb3_robosoccer.training.run import TrainingInterrupted
    from sb3_robosoccer.training.run import train as run_training

    if resume is not None:
        run_dir, cfg = resume, None
        if set_ or seed is not None or steps is not None:
            raise CliError("--resume continues a run as configured: drop --set, --seed and --steps")
        if (resume / "rounds.yaml").is_file():
            _train_rounds(None, resume, resume=True, force=False)
            return
    else:
        path = train_config_path(config)
        if is_rounds_config(read_yaml(path)):
            if seed is not None or steps is not None:
                raise CliError(
                    "--seed and --steps: a rounds config has two trainings; "
                    "use --set planner.seed=... or --set pursuers.training_steps=..."
                )
            _train_rounds(path, out or Path("runs") / path.stem, resume=False, force=force, overrides=set_)
            return
        overrides = list(set_ or [])
        if seed is not None:
            overrides.append(f"seed={seed}")
        if steps is not None:
            overrides.append(f"training_steps={steps}")
        cfg = load_train_config(path, overrides)
        run_dir = out or Path("runs") / f"{path.stem}_seed{cfg.seed}"

    bar = Progress(
        TextColumn("[bold]train[/bold]"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("steps"),
        TimeElapsedColumn(),
        TextColumn("{task.fields[stats]}"),
        disable=not progress,
        transient=False,
    )
    task = bar.add_task("train", total=None, stats="")

    def report(step: int, target: int, stats: dict[str, float]) -> None:
        if not bar.live.is_started:  # shown from the first report: a run that fails to build shows none
            bar.start()
        text = " ".join(f"{k} {v:.3g}" for k, v in stats.items())
        bar.update(task, completed=step, total=target, stats=text)

    try:
        result = run_training(
            cfg,
            run_dir,
            resume=resume is not None,
            force=force,
            progress=report,
            verbose=verbose,
            manifest_args=invocation()[1],
            say=say,
        )
    except TrainingInterrupted as exc:
        typer.echo(
            f"interrupted: checkpoint saved to {exc.checkpoint}; continue with: "
            f"robosoccer train --resume {run_dir}",
            err=True,
        )
        raise typer.Exit(130) from None
    finally:
        if bar.live.is_started:
            bar.stop()
    typer.echo(
        f"trained {result.training_steps} steps ({result.num_timesteps} env steps) in "
        f"{result.wall_time_s:.1f} s: {result.model_path}"
    )


def _train_rounds(
    path: Path | None, out: Path, *, resume: bool, force: bool, overrides: list[str] | None = None
) -> None:
    """``robosoccer train`` of a rounds config (:mod:`sb3_robosoccer.experiments.rounds`)."""
    from sb3_robosoccer.experiments.rounds import load_rounds_config, run_rounds

    config = None if path is None else load_rounds_config(path, overrides or [])
    try:
        files = run_rounds(config, out, resume=resume, force=force, args=invocation()[1], progress=say)
    except KeyboardInterrupt:
        typer.echo(f"interrupted; continue with: robosoccer train --resume {out}", err=True)
        raise typer.Exit(130) from None
    typer.echo(f"wrote {', '.join(str(p) for p in files.values())}")


@app.command(short_help="Evaluate every checkpoint of runs; draw the curves.")
@reports_errors
def curves(
    run_dirs: Annotated[list[Path], typer.Argument(help="Run folders of robosoccer train (several: bands).")],
    domains: Annotated[str, typer.Option(help="Comma-separated domains.")] = "simple,dynamic,large",
    seeds: SeedsOpt = "10,11,12",  # type: ignore[assignment]
    problems: ProblemsOpt = 100,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Folder (default: RUN_DIR/curves).")] = None,
    force: ForceOpt = False,
) -> None:
    """Evaluate every checkpoint of training runs; draw the paper's Figures 2-4 per domain."""
    import torch

    from sb3_robosoccer.evaluation.results import write_csv
    from sb3_robosoccer.experiments.protocol import checkpoint_curves
    from sb3_robosoccer.viz import plotting

    torch.set_num_threads(int(os.environ.get("ROBOSOCCER_TORCH_THREADS", "1")))
    names = domain_list(domains)
    out = out or run_dirs[0] / "curves"
    files = ["curves.csv", *[f"curves_{Path(d).stem}.png" for d in names]]
    with output_folder(out, files, force=force) as folder:
        table = checkpoint_curves(
            run_dirs, names, seeds, problems, progress=lambda msg: typer.echo(msg, err=True)
        )
        write_csv(table, folder.stage("curves.csv"))
        for name in names:
            stem = Path(name).stem
            plotting.plot_curves(table, load_domain(name).name, folder.stage(f"curves_{stem}.png"))
        folder.commit()
    typer.echo(f"wrote {', '.join(str(out / f) for f in files)}")


@app.command(short_help="The paper's protocol end to end: train, evaluate, plot.")
@reports_errors
def reproduce(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for runs, CSVs and figures.")] = Path(
        "results/paper"
    ),
    config: Annotated[str, typer.Option(help="Training config (the paper's by default).")] = "paper",
    training_seeds: Annotated[
        SeedList, typer.Option(parser=parse_training_seeds, metavar="S1,S2,...", help="Training seeds.")
    ] = "10,11,12",  # type: ignore[assignment]
    seeds: SeedsOpt = "10,11,12",  # type: ignore[assignment]
    problems: ProblemsOpt = 100,
    force: ForceOpt = False,
    backend: Annotated[
        str, typer.Option(metavar="serial|ray", help="Train the seeds one after another, or as Ray tasks.")
    ] = "serial",
    address: Annotated[
        str | None, typer.Option(help="--backend ray: a Ray cluster's address (default: a local Ray).")
    ] = None,
) -> None:
    """The paper's protocol end to end: train 3 seeds, evaluate checkpoints on 3 domains, plot."""
    import time

    import torch

    from sb3_robosoccer.experiments.protocol import REPRODUCE_FILES
    from sb3_robosoccer.experiments.protocol import reproduce as run_protocol

    if backend not in ("serial", "ray"):
        fail(f"--backend: expected serial or ray, got {backend!r}", code=2)
    if address is not None and backend != "ray":
        raise CliError("--address goes with --backend ray")
    torch.set_num_threads(int(os.environ.get("ROBOSOCCER_TORCH_THREADS", "1")))
    config_path = train_config_path(config)
    start = time.perf_counter()
    # Resolved: Ray workers may run in another folder.
    options = {"in_place": ["runs"], "force": force}
    with output_folder(out.resolve(), REPRODUCE_FILES, **options) as folder:
        files = run_protocol(
            out,
            config=config_path,
            training_seeds=training_seeds,
            seeds=seeds,
            problems=problems,
            force=force,
            progress=lambda msg: typer.echo(msg, err=True),
            backend=backend,
            address=address,
            folder=folder,
        )
    typer.echo(
        f"reproduced in {time.perf_counter() - start:.0f} s: " + ", ".join(str(p) for p in files.values())
    )
