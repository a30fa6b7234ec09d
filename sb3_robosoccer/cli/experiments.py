"""``robosoccer bench``, ``scaling`` and ``sweep``: measurements and experiments over many runs."""

from __future__ import annotations

import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from sb3_robosoccer.cli.app import CliError, app, fail, invocation, output_folder, reports_errors
from sb3_robosoccer.cli.options import (
    EntitySlots,
    EntitySlotsOpt,
    ForceOpt,
    PolicyKind,
    ProblemsOpt,
    SeedsOpt,
    domain_list,
    domain_option,
    progress_bar,
)
from sb3_robosoccer.evaluation.report import fmt
from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS, DomainConfig

__all__ = ["bench", "scaling_", "sweep"]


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
    names = domain_list(domains)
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
            None if headroom_domains == "all" else domain_list(headroom_domains),
            command=command,
            progress=lambda msg: typer.echo(msg, err=True),
        )
        folder.commit()
    typer.echo("wrote " + ", ".join(str(out / p.name) for p in staged.values()))


class CountList(list):
    """Counts parsed from one ``1,2,3`` option value (not a repeated option)."""


def parse_counts(value: str | CountList) -> CountList:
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
        CountList, typer.Option(parser=parse_counts, metavar="N1,N2,...", help="Agent counts.")
    ] = "1,2,3,5,8,11",  # type: ignore[assignment]
    opponents: Annotated[
        CountList, typer.Option(parser=parse_counts, metavar="N1,N2,...", help="Opponent counts.")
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
    extras = [] if extra.strip() == "none" else domain_list(extra)
    if entity_slots is not EntitySlots.auto and "model" not in kinds:
        raise CliError("--entity-slots goes with --policy model (the default)")
    specs = scaling_policies(kinds, model or [], entity_slots.value)
    with output_folder(out, scaling_files(specs), force=force) as folder:
        with progress_bar(progress, "scaling") as bar:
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
    force: Annotated[
        bool, typer.Option(help="Replace another sweep (or other results) in --out instead of refusing.")
    ] = False,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Train and evaluate a config x grid x seeds on Ray; write trials.csv, summary.csv, sweep.png."""
    from rich.console import Console
    from rich.table import Table

    from sb3_robosoccer.experiments.sweep import (
        SweepInterrupted,
        count_trials,
        grid_column,
        load_sweep,
        run_sweep,
    )

    spec = load_sweep(sweep_file)
    n = count_trials(spec)
    chosen = _sweep_backend(backend, address, f"{n} trial{'s' * (n != 1)}")
    try:
        with progress_bar(progress, "sweep") as bar:
            task = bar.add_task("sweep", total=None)
            result = run_sweep(
                spec,
                out,
                backend=chosen,
                address=address,
                max_concurrent=max_concurrent,
                progress=lambda msg: typer.echo(msg, err=True),
                manifest_args=invocation()[1],
                force=force,
                source=sweep_file,
                counts=lambda what, done, total: bar.update(
                    task, description=what, completed=done, total=total
                ),
            )
    except SweepInterrupted as exc:
        typer.echo(
            f"{exc}, recorded in {out / 'trials.csv'}; rerun the same command to continue",
            err=True,
        )
        raise typer.Exit(130) from None
    keys = [grid_column(k) for k in spec.grid]
    table = Table(title=f"sweep {sweep_file.name}: score over {len(spec.seeds)} seeds")
    for column in [*keys, "domain", "n", "mean", "95% CI"]:
        table.add_column(column, justify="left" if column in (*keys, "domain") else "right")
    for row in result.summary[result.summary.metric == "score"].to_dict("records"):
        table.add_row(
            *(str(row[k]) for k in keys),
            row["domain"],
            str(row["n"]),
            fmt(row["mean"]),
            f"{fmt(row['ci95_low'])} .. {fmt(row['ci95_high'])}",
        )
    Console().print(table)
    typer.echo(f"ran {result.ran} trials; wrote {', '.join(str(p) for p in result.files.values())}")
    if result.failed:
        fail(
            f"{result.failed} of {len(result.trials)} trials failed; their errors are in {out / 'trials.csv'}"
        )
