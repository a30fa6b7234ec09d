"""The ``robosoccer`` command line: parsing and printing only, the work is in the library.

Errors a user can cause (a bad flag, an unknown domain, a broken YAML file) end with one
line on stderr, ``error: ...``, and exit status 2 (usage) or 1 (anything else), never a
traceback.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

from sb3_robosoccer.domains import BUILTIN_DOMAINS, DomainConfig, DomainError, load_domain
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
        except (CliError, DomainError, ValueError, FileNotFoundError, PermissionError) as exc:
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


class PolicyName(str, Enum):
    """Policies the ``render`` command can run (trained models come later)."""

    baseline = "baseline"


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
    policy: Annotated[
        PolicyName, typer.Option(help="The policy that drives the agents.")
    ] = PolicyName.baseline,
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
    from sb3_robosoccer.baselines import TargetToTargetPolicy
    from sb3_robosoccer.episode import record_episode

    config = load_domain(domain)
    agent = TargetToTargetPolicy(config)  # PolicyName.baseline, the only choice so far
    episode = record_episode(config, seed, problem, agent)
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
        f"wrote {out} ({kind}{frames}): {config.name} seed {seed} problem {problem}, {policy.value}, "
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
