"""The ``robosoccer`` command line: parsing and printing only, the work is in the library.

Errors a user can cause (a bad flag, an unknown domain, a broken YAML file) end with one
line on stderr, ``error: ...``, and exit status 2 (usage) or 1 (anything else), never a
traceback. ``ROBOSOCCER_DEBUG=1`` shows the traceback instead.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from sb3_robosoccer.domains import BUILTIN_DOMAINS, DomainConfig, DomainError, load_domain
from sb3_robosoccer.planners import MissingExtraError
from sb3_robosoccer.version import __version__

__all__ = ["app"]

app = typer.Typer(
    name="robosoccer",
    help="Robosoccer motion planning: the batched benchmark world and its tools.",
    no_args_is_help=True,
    add_completion=False,
    # Plain click formatting: usage errors stay short lines, not boxed panels.
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])


class CliError(Exception):
    """An error to report as one line and exit status 1."""


def fail(message: str, code: int = 1) -> None:
    """Print ``error: message`` on stderr and exit with ``code``."""
    first = str(message).strip().splitlines()[0] if str(message).strip() else "failed"
    typer.echo(f"error: {first}", err=True)
    raise typer.Exit(code)


def reports_errors(func: F) -> F:
    """Turn the library's expected errors into one line and a non-zero exit."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except (
            CliError,
            DomainError,
            MissingExtraError,
            ValueError,
            FileNotFoundError,
            PermissionError,
        ) as exc:
            if os.environ.get("ROBOSOCCER_DEBUG"):
                raise
            fail(str(exc))
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def domain_option(value: str) -> DomainConfig:
    """Typer parser for ``--domain``: a built-in name or a path to a YAML file."""
    try:
        return load_domain(value)
    except DomainError as exc:
        raise typer.BadParameter(str(exc)) from None


DomainOpt = Annotated[
    DomainConfig,
    typer.Option(
        "--domain",
        "-d",
        parser=domain_option,
        metavar="|".join(BUILTIN_DOMAINS) + "|PATH",
        help="A built-in domain or the path to a domain YAML file.",
    ),
]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"robosoccer {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit."),
    ] = False,
) -> None:
    """Robosoccer motion planning: the batched benchmark world and its tools."""


def run() -> None:  # pragma: no cover - console entry point alternative
    sys.exit(app())


class PolicyKind(str, Enum):
    """What drives the agents: a model (``--model`` or the embedded one), the straight-line
    baseline, an untrained net, or a classical planner (``orca``; ``rrtstar`` and
    ``rrtconnect`` need the ``classical`` extra)."""

    model = "model"
    baseline = "baseline"
    untrained = "untrained"
    orca = "orca"
    rrtstar = "rrtstar"
    rrtconnect = "rrtconnect"


PolicyOpt = Annotated[
    PolicyKind, typer.Option(help="What drives the agents (rrtstar, rrtconnect: the classical extra).")
]
PlanningMsOpt = Annotated[
    float | None,
    typer.Option(
        "--planning-ms",
        min=0.001,
        help="rrtstar/rrtconnect: planning time per decision, ms (default: stop at the first solution).",
    ),
]
PlannerSeedOpt = Annotated[
    int, typer.Option("--planner-seed", min=0, help="rrtstar/rrtconnect: seed mixed into every plan.")
]
ModelOpt = Annotated[
    Path | None, typer.Option(help="A model file from robosoccer train (default: the embedded model).")
]


def _choose_policy(
    policy: PolicyKind,
    model: Path | None,
    domain: DomainConfig,
    planning_ms: float | None,
    planner_seed: int,
    deterministic: bool = True,
) -> tuple:
    """make_policy, after the checks of the flags that go with one policy only."""
    from sb3_robosoccer.evaluation import make_policy

    if model is not None and policy is not PolicyKind.model:
        raise CliError("--model goes with --policy model (the default); drop one of them")
    planning = policy in (PolicyKind.rrtstar, PolicyKind.rrtconnect)
    if planning_ms is not None and not planning:
        raise CliError("--planning-ms goes with --policy rrtstar or rrtconnect")
    if planner_seed and not planning:
        raise CliError("--planner-seed goes with --policy rrtstar or rrtconnect")
    return make_policy(
        policy.value,
        model,
        domain,
        deterministic=deterministic,
        planning_ms=planning_ms,
        planner_seed=planner_seed,
    )


RENDER_SUFFIXES = {".png": "plot", ".gif": "animation"}


@app.command()
@reports_errors
def render(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            "-o",
            help="File to write: .png for a plot of the whole episode, .gif for an animation.",
        ),
    ],
    domain: DomainOpt = "simple",  # type: ignore[assignment]  # parsed into a DomainConfig
    seed: Annotated[int, typer.Option(min=0, help="The problem's seed.")] = 10,
    problem: Annotated[int, typer.Option(min=0, help="The problem's index within the seed.")] = 0,
    policy: PolicyOpt = PolicyKind.baseline,
    model: ModelOpt = None,
    planning_ms: PlanningMsOpt = None,
    planner_seed: PlannerSeedOpt = 0,
    fps: Annotated[int, typer.Option(min=1, help="GIF only: frames per second (10 is real time).")] = 10,
    max_frames: Annotated[
        int | None,
        typer.Option(min=2, help="GIF only: subsample to at most this many frames (default: every step)."),
    ] = None,
) -> None:
    """Run a policy on one problem and draw the episode as a PNG plot or a GIF animation."""
    kind = RENDER_SUFFIXES.get(out.suffix.lower())
    if kind is None:
        fail(
            f"--out: cannot write {out.suffix or 'a file without suffix'!r}: "
            "use .png (episode plot) or .gif (animation)",
            code=2,
        )
    if out.is_dir():
        raise CliError(f"--out: {out} is a directory")
    from sb3_robosoccer import rendering
    from sb3_robosoccer.episode import record_episode
    from sb3_robosoccer.evaluation import StatePolicy

    team, config, _ = _choose_policy(policy, model, load_domain(domain), planning_ms, planner_seed)
    episode = record_episode(config, seed, problem, StatePolicy(team, config))
    try:
        if kind == "plot":
            rendering.plot_episode(episode, out)
            frames = ""
        else:
            n = rendering.animate_episode(episode, out, fps=fps, max_frames=max_frames)
            frames = f", {n} frames"
    except OSError as exc:
        raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
    total = episode.n_agents * episode.n_targets
    typer.echo(
        f"wrote {out} ({kind}{frames}): {config.name} seed {seed} problem {problem}, {team.name}, "
        f"{episode.n_steps} steps, {episode.targets_reached}/{total} targets reached, "
        f"{episode.collisions} collisions"
    )


def _train_config_path(value: str) -> Path:
    """A shipped config name (``paper``, ``default``, ``ppo``) or a path."""
    from sb3_robosoccer.training import builtin_train_config

    path = Path(value)
    if not path.exists() and path.suffix == "" and builtin_train_config(value).is_file():
        return builtin_train_config(value)
    return path


@app.command()
@reports_errors
def train(
    config: Annotated[
        str,
        typer.Option(
            "--config", "-c", help="Training config: paper, default, ppo, or the path of a YAML file."
        ),
    ] = "default",
    seed: Annotated[int | None, typer.Option(min=0, help="Override the config's seed.")] = None,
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
    """Train a policy (BatchMeanREINFORCE or PPO) from a YAML config into a run folder."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from sb3_robosoccer.training import TrainingInterrupted, load_train_config
    from sb3_robosoccer.training import train as run_training

    if resume is not None:
        run_dir, cfg = resume, None
        if set_ or seed is not None or steps is not None:
            raise CliError("--resume continues a run as configured: drop --set, --seed and --steps")
    else:
        overrides = list(set_ or [])
        if seed is not None:
            overrides.append(f"seed={seed}")
        if steps is not None:
            overrides.append(f"training_steps={steps}")
        path = _train_config_path(config)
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
        text = " ".join(f"{k} {v:.3g}" for k, v in stats.items())
        bar.update(task, completed=step, total=target, stats=text)

    try:
        with bar:
            result = run_training(cfg, run_dir, resume=resume is not None, force=force, progress=report)
    except TrainingInterrupted as exc:
        typer.echo(
            f"interrupted: checkpoint saved to {exc.checkpoint}; continue with: "
            f"robosoccer train --resume {run_dir}",
            err=True,
        )
        raise typer.Exit(130) from None
    typer.echo(
        f"trained {result.training_steps} steps ({result.num_timesteps} env steps) in "
        f"{result.wall_time_s:.1f} s: {result.model_path}"
    )


class SeedList(list):
    """A list of seeds, parsed from one ``10,11,12`` option value (not a repeated option)."""


def _seeds(value: str | SeedList) -> SeedList:
    """Typer parser for ``--seeds 10,11,12``."""
    if isinstance(value, SeedList):
        return value
    try:
        seeds = [int(part) for part in value.split(",")]
    except ValueError:
        raise typer.BadParameter(f"expected comma-separated non-negative integers, got {value!r}") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise typer.BadParameter(f"expected distinct non-negative integers, got {value!r}")
    return SeedList(seeds)


SeedsOpt = Annotated[
    SeedList,
    typer.Option("--seeds", parser=_seeds, metavar="S1,S2,...", help="Problem seeds (the paper: 10,11,12)."),
]
ProblemsOpt = Annotated[int, typer.Option(min=1, help="Problems per seed.")]
ForceOpt = Annotated[bool, typer.Option(help="Overwrite results already in --out.")]


def _progress_bar(enabled: bool, label: str) -> Any:
    from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn(f"[bold]{label}[/bold]"),
        BarColumn(),
        TaskProgressColumn(),
        TimeElapsedColumn(),
        disable=not enabled,
        transient=True,
    )


def _run_with_progress(policies: list, seeds: list[int], problems: int, trajectories: bool, enabled: bool):
    import torch

    from sb3_robosoccer.evaluation import run_policies

    # One thread: a batched small-MLP forward is several times faster than on two here.
    torch.set_num_threads(int(os.environ.get("ROBOSOCCER_TORCH_THREADS", "1")))
    with _progress_bar(enabled, "eval") as bar:
        task = bar.add_task("eval", total=None)
        return run_policies(
            policies,
            seeds,
            problems,
            trajectories=trajectories,
            progress=lambda done, total: bar.update(task, completed=done, total=total),
        )


def _fmt(value: float) -> str:
    return "" if value != value else f"{value:.3g}"  # NaN -> empty


@app.command("eval")
@reports_errors
def eval_(
    domain: DomainOpt = "large",  # type: ignore[assignment]
    model: ModelOpt = None,
    policy: PolicyOpt = PolicyKind.model,
    planning_ms: PlanningMsOpt = None,
    planner_seed: PlannerSeedOpt = 0,
    seeds: SeedsOpt = "10,11,12",  # type: ignore[assignment]
    problems: ProblemsOpt = 100,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Folder (default: results/eval/DOMAIN).")
    ] = None,
    stochastic: Annotated[bool, typer.Option(help="Sample actions instead of taking the mean.")] = False,
    trajectories: Annotated[
        bool, typer.Option(help="Also write trajectories.csv: every position at every step.")
    ] = False,
    force: ForceOpt = False,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Evaluate a policy decentrally on a domain's problems; write episodes.csv and summary.csv."""
    from rich.console import Console
    from rich.table import Table

    from sb3_robosoccer.results import check_out_dir, summarize, write_csv

    if stochastic and policy is not PolicyKind.model and policy is not PolicyKind.untrained:
        raise CliError("--stochastic goes with --policy model or untrained")
    out = out or Path("results") / "eval" / domain.name
    names = ["episodes.csv", "summary.csv"] + (["trajectories.csv"] if trajectories else [])
    check_out_dir(out, names, force)
    chosen = _choose_policy(policy, model, domain, planning_ms, planner_seed, deterministic=not stochastic)
    episodes, paths = _run_with_progress([chosen], seeds, problems, trajectories, progress)
    summary = summarize(episodes)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(episodes, out / "episodes.csv")
    write_csv(summary, out / "summary.csv")
    if paths is not None:
        write_csv(paths, out / "trajectories.csv")
    overall = summary[summary.seed == "all"]
    table = Table(title=f"{chosen[0].name} on {domain.name}: {len(seeds)} seeds x {problems} problems")
    for column in ("metric", "mean", "std", "95% CI"):
        table.add_column(column, justify="left" if column == "metric" else "right")
    for row in overall.itertuples():
        table.add_row(
            row.metric, _fmt(row.mean), _fmt(row.std), f"{_fmt(row.ci95_low)} .. {_fmt(row.ci95_high)}"
        )
    Console().print(table)
    typer.echo(f"wrote {', '.join(str(out / n) for n in names)}")


@app.command("compare-baseline")
@reports_errors
def compare_baseline(
    domain: DomainOpt = "large",  # type: ignore[assignment]
    model: ModelOpt = None,
    policy: PolicyOpt = PolicyKind.model,
    planning_ms: PlanningMsOpt = None,
    planner_seed: PlannerSeedOpt = 0,
    seeds: SeedsOpt = "10,11,12",  # type: ignore[assignment]
    problems: ProblemsOpt = 100,
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Folder (default: results/compare/DOMAIN).")
    ] = None,
    force: ForceOpt = False,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Run a policy (by default a model) and the baseline on the same problems; write both, paired."""
    import pandas as pd
    from rich.console import Console
    from rich.table import Table

    from sb3_robosoccer.evaluation import make_policy
    from sb3_robosoccer.results import (
        HIGHER_IS_BETTER,
        check_out_dir,
        paired_differences,
        summarize,
        write_csv,
    )

    if policy is PolicyKind.baseline:
        raise CliError("--policy baseline: the baseline is what the policy is compared with; choose another")
    out = out or Path("results") / "compare" / domain.name
    names = ["episodes.csv", "paired.csv", "summary.csv"]
    check_out_dir(out, names, force)
    trained = _choose_policy(policy, model, domain, planning_ms, planner_seed)
    baseline = make_policy("baseline", None, domain)
    episodes, _ = _run_with_progress([trained, baseline], seeds, problems, False, progress)
    name = trained[0].name
    paired = paired_differences(episodes, name, "baseline")
    diff_summary = summarize(paired.assign(policy=f"{name} - baseline"))
    summary = summarize(episodes)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(episodes, out / "episodes.csv")
    write_csv(paired, out / "paired.csv")
    write_csv(pd.concat([summary, diff_summary], ignore_index=True), out / "summary.csv")
    table = Table(
        title=f"{name} vs baseline on {domain.name}: {len(seeds)} seeds x {problems} problems, paired"
    )
    for column in ("metric", name, "baseline", "difference (95% CI)", "better"):
        table.add_column(column, justify="left" if column in ("metric", "better") else "right")
    overall = summary[summary.seed == "all"].set_index(["policy", "metric"])
    for row in diff_summary[diff_summary.seed == "all"].itertuples():
        if row.ci95_low > 0 or row.ci95_high < 0:
            better = name if (row.mean > 0) == HIGHER_IS_BETTER[row.metric] else "baseline"
        else:
            better = "no clear difference"
        table.add_row(
            row.metric,
            _fmt(overall.loc[(name, row.metric), "mean"]),
            _fmt(overall.loc[("baseline", row.metric), "mean"]),
            f"{_fmt(row.mean)} ({_fmt(row.ci95_low)} .. {_fmt(row.ci95_high)})",
            better,
        )
    Console().print(table)
    typer.echo(f"wrote {', '.join(str(out / n) for n in names)}")


def _domain_list(value: str) -> list[str]:
    names = [v.strip() for v in value.split(",") if v.strip()]
    for name in names:
        domain_option(name)  # validates: a built-in name or a YAML path
    if not names:
        raise typer.BadParameter("expected comma-separated domains")
    return names


@app.command()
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

    from sb3_robosoccer import plotting
    from sb3_robosoccer.protocol import checkpoint_curves
    from sb3_robosoccer.results import check_out_dir, write_csv

    torch.set_num_threads(int(os.environ.get("ROBOSOCCER_TORCH_THREADS", "1")))
    names = _domain_list(domains)
    out = out or run_dirs[0] / "curves"
    files = ["curves.csv", *[f"curves_{Path(d).stem}.png" for d in names]]
    check_out_dir(out, files, force)
    table = checkpoint_curves(
        run_dirs, names, seeds, problems, progress=lambda msg: typer.echo(msg, err=True)
    )
    out.mkdir(parents=True, exist_ok=True)
    write_csv(table, out / "curves.csv")
    for name in names:
        plotting.plot_curves(table, load_domain(name).name, out / f"curves_{Path(name).stem}.png")
    typer.echo(f"wrote {', '.join(str(out / f) for f in files)}")


@app.command()
@reports_errors
def reproduce(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for runs, CSVs and figures.")] = Path(
        "results/paper"
    ),
    config: Annotated[str, typer.Option(help="Training config (the paper's by default).")] = "paper",
    training_seeds: Annotated[
        SeedList, typer.Option(parser=_seeds, metavar="S1,S2,...", help="Training seeds.")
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

    from sb3_robosoccer.protocol import reproduce as run_protocol
    from sb3_robosoccer.results import check_out_dir

    if backend not in ("serial", "ray"):
        fail(f"--backend: expected serial or ray, got {backend!r}", code=2)
    if address is not None and backend != "ray":
        raise CliError("--address goes with --backend ray")
    torch.set_num_threads(int(os.environ.get("ROBOSOCCER_TORCH_THREADS", "1")))
    check_out_dir(out, ["curves.csv", "episodes.csv", "summary.csv"], force)
    start = time.perf_counter()
    files = run_protocol(
        out,
        config=_train_config_path(config),
        training_seeds=training_seeds,
        seeds=seeds,
        problems=problems,
        force=force,
        progress=lambda msg: typer.echo(msg, err=True),
        backend=backend,
        address=address,
    )
    typer.echo(
        f"reproduced in {time.perf_counter() - start:.0f} s: " + ", ".join(str(p) for p in files.values())
    )


@app.command()
@reports_errors
def bench(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the CSVs and plots.")] = Path(
        "results/bench"
    ),
    sections: Annotated[
        str,
        typer.Option(
            help="Comma-separated: env, scaling, motions, planners (minutes), headroom (half an hour), "
            "protocol (minutes)."
        ),
    ] = "env,scaling",
    batch_sizes: Annotated[
        str, typer.Option(help="Envs per vector for the env section.")
    ] = "1,8,64,1024,4096",
    domains: Annotated[
        str, typer.Option(help="Domains for the env and planners sections.")
    ] = "simple,dynamic,large",
    repeats: Annotated[int, typer.Option(min=1, help="Timed runs per cell (the median is reported).")] = 5,
    work: Annotated[int, typer.Option(min=1, help="Env-steps per timed run of the env section.")] = 20000,
    planner_problems: Annotated[
        int, typer.Option(min=1, help="Problems (of seed 10) per domain in the planners section.")
    ] = 10,
    headroom_problems: Annotated[
        int, typer.Option(min=1, help="Problems per test seed (10, 11, 12) in the headroom section.")
    ] = 100,
    headroom_domains: Annotated[
        str, typer.Option(help="Domains of the headroom section: comma-separated, or all built-in ones.")
    ] = "all",
) -> None:
    """Measure throughput (native VecEnv against DummyVecEnv), scaling, planners and memory, on one core."""
    import shlex

    from sb3_robosoccer.bench import SECTIONS, run_bench

    chosen = [s.strip() for s in sections.split(",") if s.strip()]
    unknown = [s for s in chosen if s not in SECTIONS]
    if unknown or not chosen:
        fail(f"--sections: unknown {', '.join(unknown) or '(none)'}; expected {', '.join(SECTIONS)}", code=2)
    try:
        sizes = [int(b) for b in batch_sizes.split(",")]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 1:
        fail(f"--batch-sizes: expected comma-separated positive integers, got {batch_sizes!r}", code=2)
    names = _domain_list(domains)
    files = run_bench(
        out,
        chosen,
        sizes,
        names,
        repeats,
        work,
        planner_problems,
        headroom_problems,
        None if headroom_domains == "all" else _domain_list(headroom_domains),
        command="robosoccer bench " + shlex.join(sys.argv[2:]) if len(sys.argv) > 1 else "robosoccer bench",
        progress=lambda msg: typer.echo(msg, err=True),
    )
    typer.echo("wrote " + ", ".join(str(p) for p in files.values()))


class SweepBackend(str, Enum):
    """Where a sweep's trials run: Ray if installed (auto), Ray, or serially in this process."""

    auto = "auto"
    ray = "ray"
    serial = "serial"


def _sweep_backend(backend: SweepBackend, address: str | None, count: str) -> str:
    """The backend to use; says in one line when auto falls back to serial."""
    from sb3_robosoccer.tasks import ray_available

    if backend is SweepBackend.serial:
        if address is not None:
            raise CliError("--address goes with --backend ray or auto")
        return "serial"
    if backend is SweepBackend.auto and address is None and not ray_available():
        typer.echo(
            f'Ray is not installed (pip install "sb3-robosoccer[distributed]"): running {count} '
            "serially in this process",
            err=True,
        )
        return "serial"
    return "ray"


AddressOpt = Annotated[
    str | None,
    typer.Option(
        help="A Ray cluster's address (HOST:PORT of `ray start --head`, or auto); default: a local Ray."
    ),
]


@app.command()
@reports_errors
def sweep(
    sweep_file: Annotated[
        Path, typer.Argument(metavar="SWEEP.yaml", help="The sweep: config, seeds, grid, eval.")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="The sweep's folder; a rerun into it resumes.")],
    address: AddressOpt = None,
    max_concurrent: Annotated[
        int | None, typer.Option(min=1, help="At most this many trials at once (default: as many as fit).")
    ] = None,
    backend: Annotated[
        SweepBackend, typer.Option(help="auto: Ray if installed, else serially in this process.")
    ] = SweepBackend.auto,
) -> None:
    """Train and evaluate a config x grid x seeds on Ray; write trials.csv, summary.csv, sweep.png."""
    from rich.console import Console
    from rich.table import Table

    from sb3_robosoccer.sweep import SweepInterrupted, expand_trials, load_sweep, run_sweep

    spec = load_sweep(sweep_file)
    n = len(expand_trials(spec))
    chosen = _sweep_backend(backend, address, f"{n} trial{'s' * (n != 1)}")
    try:
        result = run_sweep(
            spec,
            out,
            backend=chosen,
            address=address,
            max_concurrent=max_concurrent,
            progress=lambda msg: typer.echo(msg, err=True),
        )
    except SweepInterrupted as exc:
        typer.echo(
            f"{exc}, recorded in {out / 'trials.csv'}; rerun the same command to continue",
            err=True,
        )
        raise typer.Exit(130) from None
    keys = list(spec.grid)
    table = Table(title=f"sweep {sweep_file.name}: score over {len(spec.seeds)} seeds")
    for column in [*keys, "domain", "n", "mean", "95% CI"]:
        table.add_column(column, justify="left" if column in (*keys, "domain") else "right")
    for row in result.summary[result.summary.metric == "score"].to_dict("records"):
        table.add_row(
            *(str(row[k]) for k in keys),
            row["domain"],
            str(row["n"]),
            _fmt(row["mean"]),
            f"{_fmt(row['ci95_low'])} .. {_fmt(row['ci95_high'])}",
        )
    Console().print(table)
    typer.echo(f"ran {result.ran} trials; wrote {', '.join(str(p) for p in result.files.values())}")
    if result.failed:
        fail(
            f"{result.failed} of {len(result.trials)} trials failed; their errors are in {out / 'trials.csv'}"
        )
