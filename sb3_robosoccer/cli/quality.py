"""``robosoccer quality``: learned policies against the quality targets, on every domain."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from sb3_robosoccer.cli.app import app, reports_errors
from sb3_robosoccer.cli.options import SeedsOpt, domain_list
from sb3_robosoccer.sim.domains import BUILTIN_DOMAINS

__all__ = ["quality"]


@app.command(short_help="Models against the quality targets on every domain.")
@reports_errors
def quality(
    model: Annotated[
        list[str],
        typer.Option(
            "--model",
            metavar="PATH|default",
            help="A model file, or 'default' (the embedded one); repeatable.",
        ),
    ],
    seeds: SeedsOpt = "10,11,12",  # type: ignore[assignment]
    problems: Annotated[int, typer.Option(min=1, help="Problems per seed.")] = 100,
    domains: Annotated[str, typer.Option(help="Comma-separated domains.")] = ",".join(BUILTIN_DOMAINS),
    headroom: Annotated[
        Path, typer.Option(help="The headroom table whose MPC means target (b) uses, if the file exists.")
    ] = Path("results/headroom/bench_headroom.csv"),
    out: Annotated[
        Path,
        typer.Option("--out", "-o", help="The rows' CSV; the episodes go beside it (NAME_episodes.csv)."),
    ] = Path("results/quality/quality.csv"),
    with_mpc: Annotated[
        bool,
        typer.Option(
            "--with-mpc",
            help="Run the MPC on these problems for (b) (tuning seeds: the headroom table has 10-12 only).",
        ),
    ] = False,
) -> None:
    """Run every model and the straight line on the same problems of every domain; write
    one row per model and domain: the paired difference against the straight line with
    its 95% interval, (a) on the paper domains whether it lies at or above 0, (b) beyond
    them the share of the MPC's gain captured, (c) each model against the first.

    Tune on seeds of your own (--seeds 0); the test seeds 10-12 report."""
    import pandas as pd

    from sb3_robosoccer.experiments.quality import quality_targets, write_quality

    names = domain_list(domains)
    table = pd.read_csv(headroom) if headroom.is_file() else None

    def echo(row: dict) -> None:
        typer.echo({k: (round(v, 2) if isinstance(v, float) else v) for k, v in row.items()})

    rows, episodes = quality_targets(model, names, seeds, problems, table, with_mpc, on_row=echo)
    written = write_quality(rows, episodes, out)
    typer.echo(f"wrote {', '.join(str(p) for p in written)}")
