"""``robosoccer render``, ``eval`` and ``compare-baseline``: a policy on a domain's problems."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from sb3_robosoccer.cli.app import CliError, app, fail, output_folder, reports_errors
from sb3_robosoccer.cli.options import (
    PROBLEM_SEED_MAX,
    DomainOpt,
    EntitySlots,
    EntitySlotsOpt,
    ForceOpt,
    ModelOpt,
    PlannerOptionOpt,
    PlannerSeedOpt,
    PlanningMsOpt,
    PolicyKind,
    PolicyOpt,
    ProblemsOpt,
    SeedsOpt,
    VecNormalizeOpt,
    progress_bar,
)
from sb3_robosoccer.common.fileio import check_folder
from sb3_robosoccer.evaluation.report import EVAL_FILES, Report, report_files, timing_lines, tracker_line
from sb3_robosoccer.sim.domains import DomainConfig, load_domain

__all__ = ["choose_policy", "compare_baseline", "eval_", "render"]


def choose_policy(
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

    team, config, _ = choose_policy(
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


@contextmanager
def evaluation_progress(enabled: bool) -> Iterator[Callable[[int, int], None]]:
    """The runner's progress callback, drawn as a bar; torch on one thread meanwhile."""
    import torch

    # One thread: a batched small-MLP forward is several times faster than on two (docs/performance.md).
    torch.set_num_threads(int(os.environ.get("ROBOSOCCER_TORCH_THREADS", "1")))
    with progress_bar(enabled, "eval") as bar:
        task = bar.add_task("eval", total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)


def show(report: Report, title: str, chosen: Any) -> None:
    """Print a report's table, its decision times, and the tracker line of a model that has one."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for column in report.columns():
        left = column in ("metric", "better")
        table.add_column(column, justify="left" if left else "right")
    for row in report.rows():
        table.add_row(*row)
    Console().print(table)
    for line in timing_lines(report.timing):
        typer.echo(line)
    line = tracker_line(chosen)
    if line is not None:
        typer.echo(line)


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
    from sb3_robosoccer.evaluation.report import evaluation_report

    if stochastic and policy is not PolicyKind.model and policy is not PolicyKind.untrained:
        raise CliError("--stochastic goes with --policy model or untrained")
    out = out or Path("results") / "eval" / domain.name
    with output_folder(out, report_files(trajectories), known=EVAL_FILES, force=force) as folder:
        chosen = choose_policy(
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
        with evaluation_progress(progress) as report_progress:
            report = evaluation_report(chosen, seeds, problems, trajectories, report_progress)
        report.write(folder.stage)
        folder.commit()
    show(report, f"{chosen[0].name} on {domain.name}: {len(seeds)} seeds x {problems} problems", chosen[0])
    typer.echo(f"wrote {', '.join(str(out / n) for n in report.files)}")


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
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.report import comparison_report

    if policy is PolicyKind.baseline:
        raise CliError("--policy baseline: the baseline is what the policy is compared with; choose another")
    out = out or Path("results") / "compare" / domain.name
    with output_folder(out, report_files(paired=True), known=EVAL_FILES, force=force) as folder:
        trained = choose_policy(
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
        with evaluation_progress(progress) as report_progress:
            report = comparison_report(trained, baseline, seeds, problems, report_progress)
        report.write(folder.stage)
        folder.commit()
    name = report.policy
    title = f"{name} vs baseline on {domain.name}: {len(seeds)} seeds x {problems} problems, paired"
    show(report, title, trained[0])
    typer.echo(f"wrote {', '.join(str(out / n) for n in report.files)}")
