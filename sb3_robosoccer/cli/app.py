"""The ``robosoccer`` command line: parsing and printing only, the work is in the library.

Errors a user can cause (a bad flag, an unknown domain, a broken YAML file) end with one
line on stderr, ``error: ...``, and exit status 2 (usage: a bad flag or value, with the
hint to ``--help``) or 1 (anything else), never a traceback. ``ROBOSOCCER_DEBUG=1`` shows
the traceback instead.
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
from typer.core import TyperGroup

try:  # Typer >= 0.2x carries its own copy of click
    from typer._click import exceptions as click_exceptions
    from typer._click.globals import get_current_context
except ImportError:  # pragma: no cover - older Typer runs on click itself
    from click import exceptions as click_exceptions
    from click.globals import get_current_context

from sb3_robosoccer.agents.adapters import ENTITY_SLOTS
from sb3_robosoccer.common.fileio import check_folder
from sb3_robosoccer.common.outputs import FolderBusyError, OutputFolder
from sb3_robosoccer.evaluation.factory import POLICY_KINDS
from sb3_robosoccer.planners import MissingExtraError
from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS, DomainConfig, DomainError, load_domain
from sb3_robosoccer.version import __version__

__all__ = ["app"]


class OneLineErrors(TyperGroup):
    """Click's usage errors as one line, ``error: ... (try 'robosoccer CMD --help')``.

    Click prints three lines (usage, hint, error) for a bad flag or value; the project
    promises one. Everything else (``--help``, ``--version``, the commands' own exits) is
    click's and Typer's standalone behaviour.
    """

    def main(self, args: Any = None, prog_name: str | None = None, *pos: Any, **kwargs: Any) -> Any:
        standalone = kwargs.pop("standalone_mode", True)
        try:
            code = super().main(args, prog_name, *pos, standalone_mode=False, **kwargs)
        except click_exceptions.NoArgsIsHelpError as exc:  # bare ``robosoccer``: the help
            if not standalone:
                raise
            exc.show()
            sys.exit(exc.exit_code)
        except click_exceptions.ClickException as exc:
            if not standalone:
                raise
            message = " ".join(exc.format_message().split())
            ctx = getattr(exc, "ctx", None)
            if ctx is not None and ctx.command.get_help_option(ctx) is not None:
                message += f" (try '{ctx.command_path} --help')"
            typer.echo(f"error: {message}", err=True)
            sys.exit(exc.exit_code)
        except typer.Abort:  # (Typer >= 0.2x: its own class; before: click's)
            if not standalone:
                raise
            typer.echo("aborted", err=True)
            sys.exit(1)
        if not standalone:
            return code
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(
    name="robosoccer",
    cls=OneLineErrors,
    help="Robosoccer motion planning: the batched benchmark world and its tools.",
    no_args_is_help=True,
    add_completion=False,
    # Plain click formatting: usage errors stay short lines, not boxed panels.
    rich_markup_mode=None,
    pretty_exceptions_enable=False,
)

F = TypeVar("F", bound=Callable[..., Any])

#: Problem seeds and indices are held as int64 in the world's state.
PROBLEM_SEED_MAX = 2**63 - 1
#: Training seeds reach numpy's legacy seeding (SB3's ``set_random_seed``): 32 bits.
TRAIN_SEED_MAX = 2**32 - 1
#: The planners mix their seed in 64 bits.
PLANNER_SEED_MAX = 2**64 - 1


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
            FolderBusyError,
            MissingExtraError,
            ValueError,
        ) as exc:
            if os.environ.get("ROBOSOCCER_DEBUG"):
                raise
            fail(str(exc))
        except OSError as exc:  # a folder that cannot be made, a disk that is full
            if os.environ.get("ROBOSOCCER_DEBUG"):
                raise
            where = f"{exc.filename}: " if exc.filename else ""
            fail(f"{where}{exc.strerror or exc}")
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def _say(line: str) -> None:
    typer.echo(line, err=True)


def invocation() -> tuple[str, dict[str, Any]]:
    """The running command's name and its arguments (for the output folder's manifest)."""
    ctx = get_current_context(silent=True)
    if ctx is None:  # pragma: no cover - called outside a command
        return "robosoccer", {}
    return str(ctx.info_name), dict(ctx.params)


def output_folder(out: Path, files: list[str], **options: Any) -> OutputFolder:
    """The running command's output folder (:class:`~sb3_robosoccer.common.outputs.OutputFolder`)."""
    command, args = invocation()
    return OutputFolder(out, command, args, files=files, say=_say, **options)


#: What the evaluation commands write (eval, compare-baseline): one set replaces another whole.
EVAL_FILES = ["episodes.csv", "paired.csv", "summary.csv", "timing.csv", "trajectories.csv"]


def domain_option(value: str) -> DomainConfig:
    """Typer parser for ``--domain``: a built-in name, a path to a YAML file or a registered
    env id (:func:`~sb3_robosoccer.sim.domains.load_domain`)."""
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
        metavar="|".join(BUILTIN_DOMAINS) + "|PATH|ENV_ID",
        help="A built-in domain, the path to a domain YAML file or a registered env id (RoboSoccerLarge-v0).",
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


#: What drives the agents, the choices of the policy factory
#: (:data:`~sb3_robosoccer.evaluation.factory.POLICY_KINDS`): a model (``--model`` or the
#: embedded one), the straight-line baseline, an untrained net, a classical planner
#: (``orca``; ``rrtstar`` and ``rrtconnect`` need the ``classical`` extra), or the MPC
#: reference (``mpc``, which rolls out the world's own model) and its one-step cut (``greedy``).
PolicyKind = Enum("PolicyKind", {kind: kind for kind in POLICY_KINDS}, type=str)


PolicyOpt = Annotated[
    PolicyKind,
    typer.Option(
        help="What drives the agents (rrtstar, rrtconnect: the classical extra; mpc: an oracle "
        "reference that knows the opponents' rules; greedy: its one-step cut)."
    ),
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
    int,
    typer.Option(
        "--planner-seed",
        min=0,
        max=PLANNER_SEED_MAX,
        help="rrtstar/rrtconnect/mpc: seed mixed into every plan.",
    ),
]
PlannerOptionOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--planner-option",
        metavar="KEY=VALUE",
        help="A planner's constructor option, repeatable (mpc: candidates, horizon, hold, commit, "
        "rollout, cem_iterations, elite_fraction, gamma, terminal_weight; see the planner's docstring).",
    ),
]
ModelOpt = Annotated[
    Path | None,
    typer.Option(help="A model file (robosoccer train, SB3, rl-zoo3; default: the embedded model)."),
]
VecNormalizeOpt = Annotated[
    Path | None,
    typer.Option(
        "--vecnormalize",
        help="The model's VecNormalize statistics (default: vecnormalize.pkl saved with the model, if any).",
    ),
]


#: What an ``entities`` model sees (:data:`sb3_robosoccer.agents.adapters.ENTITY_SLOTS`).
EntitySlots = Enum("EntitySlots", {slots: slots for slots in ENTITY_SLOTS}, type=str)


EntitySlotsOpt = Annotated[
    EntitySlots,
    typer.Option(
        "--entity-slots",
        help="What an entities model sees: auto (every entity where its policy scores any number of "
        "slots, as the embedded model; its training slots otherwise), model (its training slots, "
        "the closest entities), all.",
    ),
]


def _choose_policy(
    policy: PolicyKind,
    model: Path | None,
    domain: DomainConfig,
    planning_ms: float | None,
    planner_seed: int,
    planner_option: list[str] | None = None,
    deterministic: bool = True,
    vecnormalize: Path | None = None,
    entity_slots: EntitySlots = EntitySlots.auto,
) -> tuple:
    """make_policy, after the checks of the flags that go with one policy only."""
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.planners import PLANNERS, SEEDED_PLANNERS, planner_options

    if model is not None and policy is not PolicyKind.model:
        raise CliError("--model goes with --policy model (the default); drop one of them")
    if vecnormalize is not None and (policy is not PolicyKind.model or model is None):
        raise CliError("--vecnormalize goes with --model")
    if entity_slots is not EntitySlots.auto and policy is not PolicyKind.model:
        raise CliError("--entity-slots goes with --policy model (the default)")
    planning = policy in (PolicyKind.rrtstar, PolicyKind.rrtconnect)
    if planning_ms is not None and not planning:
        raise CliError("--planning-ms goes with --policy rrtstar or rrtconnect")
    if planner_seed and policy.value not in SEEDED_PLANNERS:
        raise CliError("--planner-seed goes with --policy rrtstar, rrtconnect or mpc")
    if planner_option and policy.value not in PLANNERS:
        raise CliError(f"--planner-option goes with --policy {', '.join(PLANNERS[:-1])} or {PLANNERS[-1]}")
    try:
        options = planner_options(policy.value, planner_option) if planner_option else None
        chosen = make_policy(
            policy.value,
            model,
            domain,
            deterministic=deterministic,
            planning_ms=planning_ms,
            planner_seed=planner_seed,
            planner_options=options,
            vecnormalize=vecnormalize,
            entity_slots=entity_slots.value,
        )
    except ValueError as exc:
        if not planner_option:
            raise
        # a bad planner option is a bad flag value: a usage error (status 2, with the hint)
        raise typer.BadParameter(str(exc), param_hint="'--planner-option'") from None
    if chosen[2].get("vecnormalize"):
        typer.echo(f"observations normalized with {chosen[2]['vecnormalize']} (VecNormalize)", err=True)
    return chosen


RENDER_SUFFIXES = {".png": "plot", ".gif": "animation"}


@app.command(short_help="Draw one episode as a PNG plot or a GIF animation.")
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
    domain: DomainOpt = "large",  # type: ignore[assignment]  # parsed into a DomainConfig
    problem_seed: Annotated[
        int,
        typer.Option(
            "--problem-seed", min=0, max=PROBLEM_SEED_MAX, help="The problem's seed (one of eval's --seeds)."
        ),
    ] = 10,
    problem: Annotated[
        int, typer.Option(min=0, max=PROBLEM_SEED_MAX, help="The problem's index within the seed.")
    ] = 0,
    old_seed: Annotated[
        int | None,
        typer.Option("--seed", min=0, max=PROBLEM_SEED_MAX, hidden=True, help="Old name of --problem-seed."),
    ] = None,
    policy: PolicyOpt = PolicyKind.model,
    model: ModelOpt = None,
    vecnormalize: VecNormalizeOpt = None,
    planning_ms: PlanningMsOpt = None,
    planner_seed: PlannerSeedOpt = 0,
    planner_option: PlannerOptionOpt = None,
    entity_slots: EntitySlotsOpt = EntitySlots.auto,
    fps: Annotated[int, typer.Option(min=1, help="GIF only: frames per second (10 is real time).")] = 10,
    max_frames: Annotated[
        int | None,
        typer.Option(min=2, help="GIF only: subsample to at most this many frames (default: every step)."),
    ] = None,
) -> None:
    """Run a policy on one problem and draw the episode as a PNG plot or a GIF animation."""
    if out.is_dir():
        fail(
            f"--out: {out} is a folder: name a file in it, ending in .png (plot) or .gif (animation)", code=2
        )
    kind = RENDER_SUFFIXES.get(out.suffix.lower())
    if kind is None:
        fail(
            f"--out: cannot write {out.suffix or 'a file without suffix'!r}: "
            "use .png (episode plot) or .gif (animation)",
            code=2,
        )
    seed = problem_seed
    if old_seed is not None:
        if problem_seed != 10:
            fail("--seed is the old name of --problem-seed: give one of them", code=2)
        typer.echo("warning: render --seed is now --problem-seed (the old name still works)", err=True)
        seed = old_seed
    check_folder(out.parent)
    from sb3_robosoccer.sim.episode import record_episode
    from sb3_robosoccer.viz import rendering

    team, config, _ = _choose_policy(
        policy,
        model,
        load_domain(domain),
        planning_ms,
        planner_seed,
        planner_option,
        vecnormalize=vecnormalize,
        entity_slots=entity_slots,
    )
    episode = record_episode(config, seed, problem, team)
    # One file beside whatever else is in its folder: locked and staged, no manifest.
    with output_folder(out.parent, [out.name], manifest=False) as folder:
        try:
            if kind == "plot":
                rendering.plot_episode(episode, folder.stage(out.name))
                frames = ""
            else:
                n = rendering.animate_episode(episode, folder.stage(out.name), fps=fps, max_frames=max_frames)
                frames = f", {n} frames"
        except OSError as exc:
            raise CliError(f"cannot write {out}: {exc.strerror or exc}") from None
        folder.commit()
    total = episode.n_agents * episode.n_targets
    typer.echo(
        f"wrote {out} ({kind}{frames}): {config.name} seed {seed} problem {problem}, {team.name}, "
        f"{episode.n_steps} steps, {episode.targets_reached}/{total} targets reached, "
        f"{episode.collisions} collisions"
    )


def _train_config_path(value: str) -> Path:
    """A shipped config name (``paper``, ``default``, ``ppo``) or a path."""
    from sb3_robosoccer.training.run import builtin_train_config, builtin_train_configs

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
    """Train a policy (BatchMeanREINFORCE or PPO) from a YAML config into a run folder."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from sb3_robosoccer.training.run import TrainingInterrupted, load_train_config
    from sb3_robosoccer.training.run import train as run_training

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
            say=_say,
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


class SeedList(list):
    """A list of seeds, parsed from one ``10,11,12`` option value (not a repeated option)."""


def _seed_list(value: str | SeedList, maximum: int) -> SeedList:
    if isinstance(value, SeedList):
        return value
    try:
        seeds = [int(part) for part in value.split(",")]
    except ValueError:
        raise typer.BadParameter(f"expected comma-separated non-negative integers, got {value!r}") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise typer.BadParameter(f"expected distinct non-negative integers, got {value!r}")
    too_big = [s for s in seeds if s > maximum]
    if too_big:
        raise typer.BadParameter(f"{too_big[0]} is out of range: seeds go from 0 to {maximum}")
    return SeedList(seeds)


def _seeds(value: str | SeedList) -> SeedList:
    """Typer parser for ``--seeds 10,11,12`` (problem seeds)."""
    return _seed_list(value, PROBLEM_SEED_MAX)


def _training_seeds(value: str | SeedList) -> SeedList:
    """Typer parser for ``--training-seeds 10,11,12``."""
    return _seed_list(value, TRAIN_SEED_MAX)


SeedsOpt = Annotated[
    SeedList,
    typer.Option(
        "--seeds",
        "--problem-seeds",
        parser=_seeds,
        metavar="S1,S2,...",
        help="Problem seeds (the paper: 10,11,12).",
    ),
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

    from sb3_robosoccer.evaluation.runner import run_policies

    # One thread: a batched small-MLP forward is several times faster than on two (docs/performance.md).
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


@app.command("eval", short_help="Evaluate a policy on a domain's test problems.")
@reports_errors
def eval_(
    domain: DomainOpt = "large",  # type: ignore[assignment]
    model: ModelOpt = None,
    policy: PolicyOpt = PolicyKind.model,
    vecnormalize: VecNormalizeOpt = None,
    planning_ms: PlanningMsOpt = None,
    planner_seed: PlannerSeedOpt = 0,
    planner_option: PlannerOptionOpt = None,
    entity_slots: EntitySlotsOpt = EntitySlots.auto,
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

    from sb3_robosoccer.evaluation.results import episodes_for_csv, summarize, timing_table, write_csv

    if stochastic and policy is not PolicyKind.model and policy is not PolicyKind.untrained:
        raise CliError("--stochastic goes with --policy model or untrained")
    out = out or Path("results") / "eval" / domain.name
    names = ["episodes.csv", "summary.csv", "timing.csv"] + (["trajectories.csv"] if trajectories else [])
    with output_folder(out, names, known=EVAL_FILES, force=force) as folder:
        chosen = _choose_policy(
            policy,
            model,
            domain,
            planning_ms,
            planner_seed,
            planner_option,
            deterministic=not stochastic,
            vecnormalize=vecnormalize,
            entity_slots=entity_slots,
        )
        episodes, paths = _run_with_progress([chosen], seeds, problems, trajectories, progress)
        summary = summarize(episodes)
        timing = timing_table(episodes)
        write_csv(episodes_for_csv(episodes), folder.stage("episodes.csv"))
        write_csv(summary, folder.stage("summary.csv"))
        write_csv(timing, folder.stage("timing.csv"))
        if paths is not None:
            write_csv(paths, folder.stage("trajectories.csv"))
        folder.commit()
    overall = summary[summary.seed.isna()]
    table = Table(title=f"{chosen[0].name} on {domain.name}: {len(seeds)} seeds x {problems} problems")
    for column in ("metric", "mean", "std", "95% CI"):
        table.add_column(column, justify="left" if column == "metric" else "right")
    for row in overall.itertuples():
        table.add_row(
            row.metric, _fmt(row.mean), _fmt(row.std), f"{_fmt(row.ci95_low)} .. {_fmt(row.ci95_high)}"
        )
    Console().print(table)
    _echo_timing(timing)
    _echo_tracker(chosen[0])
    typer.echo(f"wrote {', '.join(str(out / n) for n in names)}")


def _echo_tracker(policy: Any) -> None:
    """Say so when a model sees through its tracker (a partially observed domain)."""
    tracker = getattr(policy, "tracker", None)
    if tracker is not None:
        typer.echo(
            f"{policy.name} sees through its tracker on this partially observed domain "
            f"(gain {tracker.gain:g}, coast {tracker.coast} steps: sb3_robosoccer.sim.tracking)"
        )


def _echo_timing(timing: Any) -> None:
    for row in timing.itertuples():
        typer.echo(
            f"decision time, {row.policy}: {row.decision_ms_per_agent_step:.4g} ms per agent-step "
            f"({row.policy_calls} batched calls over {row.agent_steps} agent-steps)"
        )


@app.command("compare-baseline", short_help="A policy and the baseline on the same problems.")
@reports_errors
def compare_baseline(
    domain: DomainOpt = "large",  # type: ignore[assignment]
    model: ModelOpt = None,
    policy: PolicyOpt = PolicyKind.model,
    vecnormalize: VecNormalizeOpt = None,
    planning_ms: PlanningMsOpt = None,
    planner_seed: PlannerSeedOpt = 0,
    planner_option: PlannerOptionOpt = None,
    entity_slots: EntitySlotsOpt = EntitySlots.auto,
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

    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.results import (
        HIGHER_IS_BETTER,
        episodes_for_csv,
        paired_differences,
        summarize,
        timing_table,
        write_csv,
    )

    if policy is PolicyKind.baseline:
        raise CliError("--policy baseline: the baseline is what the policy is compared with; choose another")
    out = out or Path("results") / "compare" / domain.name
    names = ["episodes.csv", "paired.csv", "summary.csv", "timing.csv"]
    with output_folder(out, names, known=EVAL_FILES, force=force) as folder:
        trained = _choose_policy(
            policy,
            model,
            domain,
            planning_ms,
            planner_seed,
            planner_option,
            vecnormalize=vecnormalize,
            entity_slots=entity_slots,
        )
        baseline = make_policy("baseline", None, domain)
        episodes, _ = _run_with_progress([trained, baseline], seeds, problems, False, progress)
        name = trained[0].name
        paired = paired_differences(episodes, name, "baseline")
        diff_summary = summarize(paired.assign(policy=f"{name} - baseline"))
        summary = summarize(episodes)
        timing = timing_table(episodes)
        write_csv(episodes_for_csv(episodes), folder.stage("episodes.csv"))
        write_csv(paired, folder.stage("paired.csv"))
        write_csv(pd.concat([summary, diff_summary], ignore_index=True), folder.stage("summary.csv"))
        write_csv(timing, folder.stage("timing.csv"))
        folder.commit()
    table = Table(
        title=f"{name} vs baseline on {domain.name}: {len(seeds)} seeds x {problems} problems, paired"
    )
    for column in ("metric", name, "baseline", "difference (95% CI)", "better"):
        table.add_column(column, justify="left" if column in ("metric", "better") else "right")
    overall = summary[summary.seed.isna()].set_index(["policy", "metric"])
    for row in diff_summary[diff_summary.seed.isna()].itertuples():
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
    _echo_timing(timing)
    _echo_tracker(trained[0])
    typer.echo(f"wrote {', '.join(str(out / n) for n in names)}")


def _domain_list(value: str) -> list[str]:
    names = [v.strip() for v in value.split(",") if v.strip()]
    for name in names:
        domain_option(name)  # validates: a built-in name, a YAML path or an env id
    if not names:
        raise typer.BadParameter("expected comma-separated domains")
    return names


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
    names = _domain_list(domains)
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
        SeedList, typer.Option(parser=_training_seeds, metavar="S1,S2,...", help="Training seeds.")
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
    config_path = _train_config_path(config)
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


@app.command(short_help="Measure throughput, scaling, planners and memory.")
@reports_errors
def bench(
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the CSVs and plots.")] = Path(
        "results/bench"
    ),
    sections: Annotated[
        str,
        typer.Option(
            help="Comma-separated: env, scaling, motions, planners (minutes), headroom (half an hour), "
            "training (minutes, every core), protocol (minutes)."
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

    from sb3_robosoccer.experiments.bench import SECTIONS, run_bench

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
    command = "robosoccer bench " + shlex.join(sys.argv[2:]) if len(sys.argv) > 1 else "robosoccer bench"
    # The sections of several runs add up in one folder: each run replaces the files it writes.
    with output_folder(out, [], accumulate=True, hint="choose another --out") as folder:
        staged = run_bench(
            folder.staged,
            chosen,
            sizes,
            names,
            repeats,
            work,
            planner_problems,
            headroom_problems,
            None if headroom_domains == "all" else _domain_list(headroom_domains),
            command=command,
            progress=lambda msg: typer.echo(msg, err=True),
        )
        folder.commit()
    typer.echo("wrote " + ", ".join(str(out / p.name) for p in staged.values()))


class CountList(list):
    """Counts parsed from one ``1,2,3`` option value (not a repeated option)."""


def _counts(value: str | CountList) -> CountList:
    """Typer parser for ``--agents 1,2,3`` and ``--opponents 5,10``: distinct counts >= 1."""
    if isinstance(value, CountList):
        return value
    try:
        counts = [int(part) for part in value.split(",")]
    except ValueError:
        raise typer.BadParameter(f"expected comma-separated positive integers, got {value!r}") from None
    if min(counts) < 1 or len(set(counts)) != len(counts):
        raise typer.BadParameter(f"expected distinct positive integers, got {value!r}")
    return CountList(counts)


@app.command("scaling", short_help="Train small, test big: a grid of agent x opponent counts.")
@reports_errors
def scaling_(
    policy: Annotated[
        list[PolicyKind] | None,
        typer.Option(
            "--policy",
            help="A policy to evaluate, repeatable (default: model); the baseline always runs, "
            "as the reference.",
        ),
    ] = None,
    model: Annotated[
        list[Path] | None,
        typer.Option(
            "--model", help="A model file for --policy model, repeatable (default: the embedded model)."
        ),
    ] = None,
    base: Annotated[
        DomainConfig,
        typer.Option(
            "--base",
            parser=domain_option,
            metavar="|".join(BUILTIN_DOMAINS) + "|PATH|ENV_ID",
            help="The domain the grid's cells are built from (all but the counts).",
        ),
    ] = "agile",  # type: ignore[assignment]
    agents: Annotated[
        CountList, typer.Option(parser=_counts, metavar="N1,N2,...", help="Agent counts.")
    ] = "1,2,3,5,8,11",  # type: ignore[assignment]
    opponents: Annotated[
        CountList, typer.Option(parser=_counts, metavar="N1,N2,...", help="Opponent counts.")
    ] = "5,10,20,30,50",  # type: ignore[assignment]
    extra: Annotated[
        str, typer.Option(help="Comma-separated domains evaluated as cells of their own, or 'none'.")
    ] = "crowd",
    entity_slots: EntitySlotsOpt = EntitySlots.auto,
    seeds: SeedsOpt = "10",  # type: ignore[assignment]
    problems: ProblemsOpt = 30,
    jobs: Annotated[int, typer.Option(min=1, help="Worker processes (results do not depend on it).")] = 1,
    out: Annotated[Path, typer.Option("--out", "-o", help="Folder for the CSVs, maps and Markdown.")] = Path(
        "results/scaling"
    ),
    force: ForceOpt = False,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Evaluate policies trained small on a grid of agent x opponent counts (and the crowd
    domain), on the same problems per cell; write scaling.csv, heat maps and scaling.md."""
    from rich.console import Console
    from rich.table import Table

    from sb3_robosoccer.experiments.scaling import (
        cell_text,
        run_scaling,
        scaling_files,
        scaling_policies,
        write_scaling,
    )

    kinds = [p.value for p in (policy or [PolicyKind.model])]
    if model and "model" not in kinds:
        raise CliError("--model goes with --policy model (the default); drop one of them")
    extras = [] if extra.strip() == "none" else _domain_list(extra)
    if entity_slots is not EntitySlots.auto and "model" not in kinds:
        raise CliError("--entity-slots goes with --policy model (the default)")
    specs = scaling_policies(kinds, model or [], entity_slots.value)
    with output_folder(out, scaling_files(specs), force=force) as folder:
        with _progress_bar(progress, "scaling") as bar:
            task = bar.add_task("scaling", total=None)
            table, episodes = run_scaling(
                specs,
                base,
                agents,
                opponents,
                extras,
                seeds,
                problems,
                jobs=jobs,
                progress=lambda done, total, _: bar.update(task, completed=done, total=total),
            )
        names = write_scaling(table, episodes, folder.staged, seeds, problems)
        folder.commit()
    files = {name: out / name for name in names}
    console = Console()
    for label in dict.fromkeys(table.policy):
        part = table[table.policy == label]
        grid = part[part.in_grid]
        columns = sorted(set(grid.opponents))
        shown = Table(title=f"{label}: score (minus baseline), {len(seeds)} seed(s) x {problems} problems")
        shown.add_column("agents \\ opponents", justify="right")
        for c in columns:
            shown.add_column(str(c), justify="right")
        for a in sorted(set(grid.agents)):
            by = grid[grid.agents == a].set_index("opponents")
            shown.add_row(str(a), *(cell_text(by.loc[c]) for c in columns))
        for row in part[~part.in_grid].itertuples():
            shown.add_row(f"{row.domain} ({row.agents} x {row.opponents})", cell_text(row))
        console.print(shown)
    skipped = table[(table.status == "skipped") & (table.policy == "baseline")]
    for row in skipped.itertuples():
        typer.echo(f"skipped {row.domain}: {row.reason}", err=True)
    typer.echo(f"wrote {', '.join(str(p) for p in files.values())}")


class SweepBackend(str, Enum):
    """Where a sweep's trials run: Ray if installed (auto), Ray, or serially in this process."""

    auto = "auto"
    ray = "ray"
    serial = "serial"


def _sweep_backend(backend: SweepBackend, address: str | None, count: str) -> str:
    """The backend to use; says in one line when auto falls back to serial."""
    from sb3_robosoccer.experiments.tasks import ray_available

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


@app.command(short_help="Train and evaluate a config x grid x seeds (on Ray).")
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

    from sb3_robosoccer.experiments.sweep import SweepInterrupted, expand_trials, load_sweep, run_sweep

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
            manifest_args=invocation()[1],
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


if __name__ == "__main__":  # python -m sb3_robosoccer.cli.app (and sb3_robosoccer.cli: __main__.py)
    app(prog_name="robosoccer")
