"""Train small, test big: policies evaluated on a grid of agent and opponent counts.

A policy trained on a small domain is run, decentrally as in every evaluation, on the
domains of a grid built from one base domain (``agile`` by default): every count of
agents (1 to 11) times every count of opponents (5 to 50), all else the base domain's
(targets, motions, radii, field, horizon); plus extra built-in domains as cells of their
own (``crowd`` by default: 5 agents, 10 targets, 30 opponents). Every policy runs on the
same problems of every cell, so a cell's paired difference against the straight-line
baseline compares like with like.

A model sees what it was trained on (:func:`~sb3_robosoccer.agents.adapters.domain_for_model`):
an ``entities`` model whose policy scores any number of slots (the HeadingChoicePolicy)
sees every entity of the cell, another ``entities`` model keeps its slot count (on a
bigger domain the closest entities fill them; ``entity_slots="model"`` asks for that for
every model), a ``paper`` or ``relative`` model its N closest. The table records both what
exists (``entities_per_agent``: opponents, teammates, targets) and what the policy sees
(``observation_slots``).

**Crowded cells.** Problem generation places targets and agents clear of the opponents
by rejection sampling and gives up on a domain that is too crowded for its field
(:class:`~sb3_robosoccer.sim.domains.DomainError`, "could not place ..."). The grid keeps the
base domain's radii in every cell, so that cells differ only in their counts; a cell
whose problems cannot all be generated is **skipped**: it keeps its rows in the table
(``status`` ``skipped``, the generator's message in ``reason``, no numbers) and shows as
a grey, hatched cell in the maps. (With the ``agile`` base, seed 10 and 30 problems,
every cell of the default grid up to 11 agents x 50 opponents generates.)

**Seeds.** The default, 30 problems of seed 10 per cell, is small because the grid is
big; seed 10 is one of the paper's test seeds, so this is an evaluation of finished
policies, not a place to tune them.

Cells x policies are independent tasks: with ``jobs > 1`` they run in a pool of worker
processes, each on one core with one thread. Results are the same for any number of
jobs (one torch thread in the calling process too, while it evaluates).

``robosoccer scaling`` runs it and writes, to ``results/scaling`` by default,
``scaling.csv`` (:func:`scaling_table`), ``scaling_episodes.csv`` (one row per problem,
policy and cell), ``heatmap_<policy>.png``, ``difference_<policy>.png`` (every policy but
the baseline) and ``scaling.md`` (:func:`write_scaling`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sb3_robosoccer.sim.domains import DomainConfig, DomainError, load_domain

__all__ = [
    "DEFAULT_AGENTS",
    "DEFAULT_EXTRA",
    "DEFAULT_OPPONENTS",
    "REFERENCE",
    "SCALING_MAX_CELLS",
    "PolicySpec",
    "ScalingCell",
    "TABLE_COLUMNS",
    "cell_text",
    "plot_difference",
    "plot_heatmap",
    "run_scaling",
    "scaling_files",
    "scaling_grid",
    "scaling_markdown",
    "scaling_policies",
    "scaling_table",
    "write_scaling",
]

#: The grid's agent counts and opponent counts by default.
DEFAULT_AGENTS: tuple[int, ...] = (1, 2, 3, 5, 8, 11)
DEFAULT_OPPONENTS: tuple[int, ...] = (5, 10, 20, 30, 50)
#: Built-in domains evaluated as cells of their own, beside the grid.
DEFAULT_EXTRA: tuple[str, ...] = ("crowd",)
#: The policy every other is compared with, per problem.
REFERENCE = "baseline"


@dataclass(frozen=True)
class ScalingCell:
    """One domain of the scaling run.

    :param domain: the domain
    :param in_grid: a cell of the agents x opponents grid (``False``: an extra domain)
    :param skipped: why its problems cannot be generated (``""``: they can)
    """

    domain: DomainConfig
    in_grid: bool = True
    skipped: str = ""

    @property
    def agents(self) -> int:
        return self.domain.n_agents

    @property
    def opponents(self) -> int:
        return self.domain.n_obstacles


@dataclass(frozen=True)
class PolicySpec:
    """A policy of the run: a ``robosoccer eval --policy`` kind and, for a model, its file.

    :param kind: one of :data:`~sb3_robosoccer.evaluation.factory.POLICY_KINDS`
    :param model: ``kind == "model"``: the model file (``None``: the embedded model)
    :param label: its name in the table and in file names (unique in a run)
    :param entity_slots: what an ``entities`` model sees
        (:data:`~sb3_robosoccer.agents.adapters.ENTITY_SLOTS`)
    """

    kind: str
    model: Path | None = None
    label: str = ""
    entity_slots: str = "auto"


#: The most cells (agent counts x opponent counts) a scaling grid may have, refused up front.
SCALING_MAX_CELLS = 1_000


def _counts(values: Sequence[int], what: str) -> list[int]:
    counts = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{what}: expected positive integers, got {v!r}")
        counts.append(int(v))
    if not counts:
        raise ValueError(f"{what}: expected at least one count")
    if len(set(counts)) != len(counts):
        raise ValueError(f"{what}: the counts must be distinct, got {counts}")
    return sorted(counts)


def _generation_error(config: DomainConfig, seeds: Sequence[int], problems: int) -> str:
    """The generator's message when some problem of the cell cannot be placed, else ``""``."""
    from sb3_robosoccer.sim.problems import generate_problems

    seed = np.repeat(np.asarray(seeds, dtype=np.int64), problems)
    index = np.tile(np.arange(problems, dtype=np.int64), len(seeds))
    try:
        generate_problems(config, seed, index)
    except DomainError as exc:
        return str(exc)
    return ""


def scaling_grid(
    base_domain: str | Path | DomainConfig = "agile",
    agents: Sequence[int] = DEFAULT_AGENTS,
    opponents: Sequence[int] = DEFAULT_OPPONENTS,
    extra: Sequence[str | Path | DomainConfig] = DEFAULT_EXTRA,
    seeds: Sequence[int] | None = None,
    problems: int = 30,
) -> list[ScalingCell]:
    """The cells: the grid's domains (agents ascending, then opponents), then ``extra``.

    A grid domain is the base domain with ``n_agents`` and ``n_obstacles`` changed and
    named ``<base>_a<agents>_o<opponents>`` (``agile_a3_o20``). With ``seeds``, every
    cell whose ``problems`` problems of those seeds cannot be generated is marked
    skipped (:class:`ScalingCell`).

    :raises DomainError: an unknown base or extra domain, or a name too long
    :raises ValueError: an empty list of counts, a count below 1, a repeated count, more
        than :data:`SCALING_MAX_CELLS` cells in the grid
    """
    agents, opponents = _counts(agents, "agents"), _counts(opponents, "opponents")
    if len(agents) * len(opponents) > SCALING_MAX_CELLS:
        raise ValueError(
            f"agents x opponents: {len(agents)} x {len(opponents)} = {len(agents) * len(opponents):,} "
            f"cells, more than the {SCALING_MAX_CELLS:,} a scaling grid may have; give fewer counts"
        )
    base = load_domain(base_domain)
    cells = [_grid_cell(base, a, o) for a in agents for o in opponents]
    cells += [ScalingCell(load_domain(d), in_grid=False) for d in extra]
    names = [c.domain.name for c in cells]
    if len(set(names)) != len(names):
        raise ValueError(f"two cells share a domain name: {', '.join(names)}")
    if seeds is not None:
        cells = [
            dataclasses.replace(c, skipped=c.skipped or _generation_error(c.domain, seeds, problems))
            for c in cells
        ]
    return cells


def _grid_cell(base: DomainConfig, agents: int, opponents: int) -> ScalingCell:
    """The grid's cell of these counts; one whose domain is refused (a world too large for
    the memory) keeps its counts and is skipped with the reason, as one whose problems
    cannot be placed."""
    name = f"{base.name}_a{agents}_o{opponents}"
    try:
        return ScalingCell(base.replace(n_agents=agents, n_obstacles=opponents, name=name))
    except DomainError as exc:
        unbuilt = dataclasses.replace(base, n_agents=agents, n_obstacles=opponents, name=name)
        return ScalingCell(unbuilt, skipped=str(exc))


def _file_label(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", text).strip("_") or "policy"


def scaling_policies(
    kinds: Sequence[str] = ("model",), models: Sequence[str | Path] = (), entity_slots: str = "auto"
) -> list[PolicySpec]:
    """The run's policies: the baseline first (always: the reference), then ``kinds`` in
    order, ``"model"`` standing for every file of ``models`` (or the embedded model), each
    model seeing ``entity_slots`` (:func:`~sb3_robosoccer.agents.adapters.domain_for_model`).

    Labels: the kind (``orca``, ``mpc``); ``default_model`` for the embedded model; a
    model file's stem (``_2``, ``_3`` appended to a label already taken).

    :raises ValueError: an unknown kind, or model files without the kind ``model``
    """
    from sb3_robosoccer.agents.adapters import ENTITY_SLOTS
    from sb3_robosoccer.evaluation.factory import POLICY_KINDS

    if entity_slots not in ENTITY_SLOTS:
        raise ValueError(f"entity_slots must be one of {', '.join(ENTITY_SLOTS)}, got {entity_slots!r}")
    kinds = list(dict.fromkeys(kinds))
    unknown = [k for k in kinds if k not in POLICY_KINDS]
    if unknown:
        raise ValueError(f"unknown policy {unknown[0]!r}: expected one of {', '.join(POLICY_KINDS)}")
    if models and "model" not in kinds:
        raise ValueError("model files go with the policy kind 'model'")
    specs: list[PolicySpec] = [PolicySpec(REFERENCE, label=REFERENCE)]
    for kind in kinds:
        if kind == REFERENCE:
            continue
        if kind != "model":
            specs.append(PolicySpec(kind, label=kind))
        elif not models:
            specs.append(PolicySpec("model", label="default_model", entity_slots=entity_slots))
        else:
            specs += [
                PolicySpec("model", Path(m), _file_label(Path(m).stem), entity_slots=entity_slots)
                for m in models
            ]
    taken: set[str] = set()
    unique = []
    for spec in specs:
        label, k = spec.label, 1
        while label in taken:
            k += 1
            label = f"{spec.label}_{k}"
        taken.add(label)
        unique.append(dataclasses.replace(spec, label=label))
    return unique


@contextlib.contextmanager
def _one_torch_thread() -> Iterator[None]:
    """One torch thread while evaluating here, as in the pool's workers (same numbers)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _cell(spec: PolicySpec, cell: ScalingCell, seeds: Sequence[int], problems: int) -> pd.DataFrame:
    """One policy on the problems of one cell: the eval episodes, labelled."""
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import evaluate

    policy, config, files = make_policy(spec.kind, spec.model, cell.domain, entity_slots=spec.entity_slots)
    start = time.perf_counter()
    episodes = evaluate(policy, config, seeds=seeds, problems=problems)
    episodes["policy"] = spec.label
    episodes.insert(4, "kind", spec.kind)
    episodes.insert(5, "model_file", files["model_file"])
    episodes.insert(6, "model_sha256", files["model_sha256"])
    episodes["in_grid"] = cell.in_grid
    episodes["entities_per_agent"] = config.n_entities
    model = spec.kind in ("model", "untrained")
    slots = config.entity_slots if config.observation.mode == "entities" else config.observation.n_closest
    episodes["observation_slots"] = slots if model else pd.NA
    episodes["wall_s"] = time.perf_counter() - start
    return episodes


def run_scaling(
    policies: Sequence[PolicySpec],
    base_domain: str | Path | DomainConfig = "agile",
    agents: Sequence[int] = DEFAULT_AGENTS,
    opponents: Sequence[int] = DEFAULT_OPPONENTS,
    extra: Sequence[str | Path | DomainConfig] = DEFAULT_EXTRA,
    seeds: Sequence[int] = (10,),
    problems: int = 30,
    jobs: int = 1,
    progress: Callable[[int, int, str], None] | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every policy on the same problems of every cell of :func:`scaling_grid`.

    The policies are built on the first cell before anything runs, so a missing model file or a model
    whose observations fit no domain fails at once.

    :param policies: from :func:`scaling_policies`; must include the baseline
    :param jobs: worker processes (1: in this process); the results do not depend on it
    :param progress: called with (tasks done, tasks in all, a message) after each task
    :return: (:func:`scaling_table`, the episodes of every task that ran)
    :raises ValueError: no baseline, duplicate labels, bad counts, seeds or problems
    :raises DomainError: an unknown domain
    :raises ModelFileError: a model file is missing or corrupt
    """
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import check_seeds

    labels = [p.label for p in policies]
    if REFERENCE not in labels:
        raise ValueError(f"the policies must include the {REFERENCE!r}: every cell is compared with it")
    if len(set(labels)) != len(labels):
        raise ValueError(f"policy labels must be unique, got {', '.join(labels)}")
    if problems < 1:
        raise ValueError(f"problems must be >= 1, got {problems}")
    if not seeds:
        raise ValueError("expected at least one seed")
    check_seeds(seeds, problems)
    seeds = [int(s) for s in seeds]
    cells = scaling_grid(base_domain, agents, opponents, extra, seeds=seeds, problems=problems)
    for spec in policies:  # fail early: a bad file, a model that fits no domain
        make_policy(spec.kind, spec.model, cells[0].domain, entity_slots=spec.entity_slots)
    tasks = [(spec, cell) for cell in cells if not cell.skipped for spec in policies]
    frames: list[pd.DataFrame] = []

    def report(k: int, spec: PolicySpec, cell: ScalingCell, frame: pd.DataFrame) -> None:
        if progress is not None:
            wall = frame.wall_s.iloc[0]
            progress(k + 1, len(tasks), f"scaling: {cell.domain.name} {spec.label}: {wall:.1f} s")

    jobs = max(1, min(int(jobs), len(tasks) or 1))
    if jobs == 1:
        with _one_torch_thread():
            for k, (spec, cell) in enumerate(tasks):
                frames.append(_cell(spec, cell, seeds, problems))
                report(k, spec, cell, frames[-1])
    else:  # pinned worker processes, through the one task runner (sb3_robosoccer.experiments.tasks)
        from sb3_robosoccer.experiments.tasks import run_tasks

        args = [(spec, cell, seeds, problems) for spec, cell in tasks]
        results = run_tasks(_cell, args, "process", jobs=jobs)
        for k, ((spec, cell), result) in enumerate(zip(tasks, results, strict=True)):
            if not result.ok:
                raise RuntimeError(f"scaling: {cell.domain.name} {spec.label}: {result.error}")
            frames.append(result.value)
            report(k, spec, cell, frames[-1])
    episodes = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    return scaling_table(episodes, cells, policies, base_name=load_domain(base_domain).name), episodes


#: The columns of :func:`scaling_table`, in order.
TABLE_COLUMNS: tuple[str, ...] = (
    "policy",
    "kind",
    "model_file",
    "domain",
    "base",
    "in_grid",
    "agents",
    "opponents",
    "targets",
    "entities_per_agent",
    "observation_mode",
    "observation_slots",
    "status",
    "reason",
    "problems",
    *(f"{m}{s}" for m in ("score", "collisions", "targets_reached") for s in ("", "_ci95_low", "_ci95_high")),
    "score_minus_baseline",
    "diff_ci95_low",
    "diff_ci95_high",
    "decision_ms",
    "wall_s",
)


def scaling_table(
    episodes: pd.DataFrame, cells: Sequence[ScalingCell], policies: Sequence[PolicySpec], base_name: str = ""
) -> pd.DataFrame:
    """One row per policy and cell (policies in order, then cells in order).

    Means with 95% t-intervals over the problems of score, collisions and targets
    reached; ``score_minus_baseline`` with ``diff_ci95_low`` and ``diff_ci95_high``, the
    paired difference per problem (empty for the baseline itself); ``observation_mode``
    and ``observation_slots`` what a model sees (empty for the baseline and planners,
    which read the state); ``decision_ms`` per agent-step in play. A skipped cell keeps
    its rows, with ``status`` ``skipped``, the reason, and no numbers.
    """
    from sb3_robosoccer.evaluation.results import metric_intervals, paired_interval

    rows = []
    groups = dict(iter(episodes.groupby(["policy", "domain"], sort=False))) if len(episodes) else {}
    for spec in policies:
        for cell in cells:
            d = cell.domain
            row: dict[str, Any] = dict.fromkeys(TABLE_COLUMNS, math.nan)
            row |= {
                "policy": spec.label,
                "kind": spec.kind,
                "model_file": "",
                "domain": d.name,
                "base": base_name if cell.in_grid else d.name,
                "in_grid": cell.in_grid,
                "agents": d.n_agents,
                "opponents": d.n_obstacles,
                "targets": d.n_targets,
                "entities_per_agent": d.n_entities,
                "observation_mode": "",
                "status": "skipped" if cell.skipped else "ok",
                "reason": cell.skipped,
                "problems": 0,
            }
            group = groups.get((spec.label, d.name))
            if group is not None:
                first = group.iloc[0]
                model = spec.kind in ("model", "untrained")
                row |= {
                    "model_file": first.model_file,
                    "observation_mode": first.observation_mode if model else "",
                    "observation_slots": first.observation_slots if model else math.nan,
                    "problems": len(group),
                    "decision_ms": float(first.decision_ms),
                    "wall_s": float(first.wall_s),
                }
                row |= metric_intervals(group)
                if spec.label != REFERENCE:
                    row |= paired_interval(episodes[episodes.domain == d.name], spec.label, REFERENCE)
            rows.append(row)
    table = pd.DataFrame(rows, columns=list(TABLE_COLUMNS))
    table["observation_slots"] = table["observation_slots"].astype("Int64")
    return table


def _significant(row: Any) -> bool:
    low, high = row.diff_ci95_low, row.diff_ci95_high
    return bool(low == low and high == high and (low > 0 or high < 0))


def _grid(table: pd.DataFrame, policy: str, column: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(the grid cells as agents x opponents of ``column``, the extra cells' rows)."""
    part = table[table.policy == policy]
    grid = part[part.in_grid].pivot(index="agents", columns="opponents", values=column)
    return grid.sort_index().sort_index(axis=1), part[~part.in_grid]


def _draw(
    table: pd.DataFrame, policy: str, column: str, path: Path, title: str, cmap: str, norm: Any, fmt: str
) -> Path:
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from sb3_robosoccer.common.fileio import atomic_path

    grid, extra = _grid(table, policy, column)
    part = table[table.policy == policy].set_index("domain")
    names = table[(table.policy == policy) & table.in_grid].pivot(
        index="agents", columns="opponents", values="domain"
    )
    names = names.sort_index().sort_index(axis=1)
    n_rows, n_cols = grid.shape
    ratios = [max(n_cols, 1)] + [1] * len(extra)
    fig = Figure(figsize=(1.2 + 0.9 * (n_cols + len(extra)), 1.6 + 0.6 * max(n_rows, 1)), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 1 + len(extra), width_ratios=ratios, squeeze=False)[0]
    colour = colormaps[cmap].with_extremes(bad="#d9d9d9")  # skipped cells: grey
    image = None

    def cells(ax: Any, values: np.ndarray, domains: np.ndarray) -> None:
        nonlocal image
        image = ax.imshow(np.ma.masked_invalid(values.astype(float)), cmap=colour, norm=norm, origin="lower")
        for (i, j), value in np.ndenumerate(values):
            row = part.loc[domains[i, j]]
            if row.status == "skipped":
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="///", color="#808080"))
                ax.text(j, i, "skipped", ha="center", va="center", fontsize=7)
                continue
            text = fmt.format(value)
            if column == "score_minus_baseline" and _significant(row):
                text += "*"
                ax.add_patch(Rectangle((j - 0.45, i - 0.45), 0.9, 0.9, fill=False, lw=1.5, color="black"))
            r, g, b, _ = colour(norm(value))
            ink = "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"  # readable on any fill
            ax.text(j, i, text, ha="center", va="center", fontsize=7, color=ink)

    ax = axes[0]
    if n_rows and n_cols:
        cells(ax, grid.to_numpy(), names.to_numpy())
        ax.set_xticks(range(n_cols), [str(c) for c in grid.columns])
        ax.set_yticks(range(n_rows), [str(r) for r in grid.index])
    ax.set_xlabel("opponents")
    ax.set_ylabel("agents")
    for ax, row in zip(axes[1:], extra.itertuples(), strict=True):
        cells(ax, np.array([[getattr(row, column)]]), np.array([[row.domain]]))
        ax.set_xticks([0], [str(row.opponents)])
        ax.set_yticks([0], [str(row.agents)])
        ax.set_title(f"{row.domain}\n({row.targets} targets)", fontsize=8)
        ax.set_xlabel("opponents", fontsize=7)
        ax.set_ylabel("agents", fontsize=7, labelpad=0)
    if image is not None:
        fig.colorbar(image, ax=list(axes), shrink=0.8)
    fig.suptitle(title, fontsize=9)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    return path


def plot_heatmap(table: pd.DataFrame, policy: str, path: str | Path) -> Path:
    """The policy's mean score per cell, agents x opponents, extras beside (atomic write)."""
    from matplotlib.colors import Normalize

    scores = table.loc[table.policy == policy, "score"].astype(float)
    lo, hi = (scores.min(), scores.max()) if scores.notna().any() else (0.0, 1.0)
    norm = Normalize(lo, hi if hi > lo else lo + 1)
    base = table[table.in_grid & (table.policy == policy)].base.iloc[0] if table.in_grid.any() else ""
    title = f"{policy}: mean score per problem (10 x targets - collisions); grid: {base} with other counts"
    return _draw(table, policy, "score", Path(path), title, "viridis", norm, "{:.1f}")


def plot_difference(table: pd.DataFrame, policy: str, path: str | Path) -> Path:
    """The policy's score minus the baseline's per cell, paired, on a diverging scale
    centred at 0; a cell whose 95% interval excludes 0 is framed and starred (atomic)."""
    from matplotlib.colors import Normalize

    diffs = table.loc[table.policy == policy, "score_minus_baseline"].astype(float).abs()
    m = float(diffs.max()) if diffs.notna().any() and diffs.max() > 0 else 1.0
    title = f"{policy} - straight line: paired score difference (* and frame: 95% CI excludes 0)"
    return _draw(
        table, policy, "score_minus_baseline", Path(path), title, "RdBu", Normalize(-m, m), "{:+.1f}"
    )


def _ci(mean: float, low: float, high: float, sign: str = "") -> str:
    if mean != mean:
        return ""
    half = (high - low) / 2
    return f"{mean:{sign}.1f} ± {half:.1f}" if half == half else f"{mean:{sign}.1f}"


def scaling_markdown(table: pd.DataFrame, seeds: Sequence[int] = (), problems: int | None = None) -> str:
    """Markdown: per policy, the grid of mean scores (and the paired difference against
    the baseline, ``*`` where its 95% interval excludes 0), then the extra cells."""
    lines = ["# Train small, test big", ""]
    if seeds and problems:
        lines += [f"Problems per cell: {problems} of seed(s) {', '.join(map(str, seeds))}.", ""]
    lines += [
        "Each entry: mean score ± the half-width of its 95% interval; in brackets the paired "
        "difference against the straight-line baseline (`*`: its 95% interval excludes 0).",
        "",
    ]
    for policy in dict.fromkeys(table.policy):
        part = table[table.policy == policy]
        first = part.iloc[0]
        seen = ""
        if first.observation_mode:
            slots = sorted(set(part.observation_slots.dropna().astype(int)))
            shown = "?" if not slots else str(slots[0]) if len(slots) == 1 else f"{slots[0]}-{slots[-1]}"
            every = (part.observation_slots == part.entities_per_agent).all() and len(slots) > 1
            seen = (
                f" ({first.observation_mode} observations, {shown} slots{': every entity' if every else ''})"
            )
        lines += [f"## {policy}{seen}", ""]
        grid = part[part.in_grid]
        opponents = sorted(set(grid.opponents))
        lines.append("| agents \\ opponents | " + " | ".join(map(str, opponents)) + " |")
        lines.append("|---:|" + "---:|" * len(opponents))
        for agents in sorted(set(grid.agents)):
            by = grid[grid.agents == agents].set_index("opponents")
            lines.append(f"| {agents} | " + " | ".join(cell_text(by.loc[o]) for o in opponents) + " |")
        extra = part[~part.in_grid]
        if len(extra):
            lines += ["", "| domain | agents | opponents | targets | score |", "|---|---:|---:|---:|---:|"]
            for r in extra.itertuples():
                lines.append(f"| {r.domain} | {r.agents} | {r.opponents} | {r.targets} | {cell_text(r)} |")
        lines.append("")
    return "\n".join(lines)


def cell_text(row: Any) -> str:
    """A row of :func:`scaling_table` as ``score ± half-width (difference ± half-width*)``."""
    if row.status == "skipped":
        return "skipped"
    text = _ci(row.score, row.score_ci95_low, row.score_ci95_high)
    if row.policy != REFERENCE:
        diff = _ci(row.score_minus_baseline, row.diff_ci95_low, row.diff_ci95_high, "+")
        text += f" ({diff}{'*' if _significant(row) else ''})"
    return text


def scaling_files(policies: Sequence[PolicySpec]) -> list[str]:
    """The names :func:`write_scaling` writes for these policies."""
    names = ["scaling.csv", "scaling_episodes.csv", "scaling.md"]
    names += [f"heatmap_{p.label}.png" for p in policies]
    names += [f"difference_{p.label}.png" for p in policies if p.label != REFERENCE]
    return names


def write_scaling(
    table: pd.DataFrame,
    episodes: pd.DataFrame,
    out: str | Path,
    seeds: Sequence[int] = (),
    problems: int | None = None,
) -> dict[str, Path]:
    """Write the CSVs, the maps and the Markdown into ``out`` (each file atomically).

    :return: the written paths by file name
    """
    from sb3_robosoccer.common.fileio import atomic_path
    from sb3_robosoccer.evaluation.results import episodes_for_csv, write_csv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "scaling.csv": write_csv(table, out / "scaling.csv"),
        "scaling_episodes.csv": write_csv(episodes_for_csv(episodes), out / "scaling_episodes.csv"),
    }
    with atomic_path(out / "scaling.md") as tmp:
        tmp.write_text(scaling_markdown(table, seeds, problems), encoding="utf-8")
    files["scaling.md"] = out / "scaling.md"
    for policy in dict.fromkeys(table.policy):
        files[f"heatmap_{policy}.png"] = plot_heatmap(table, policy, out / f"heatmap_{policy}.png")
        if policy != REFERENCE:
            name = f"difference_{policy}.png"
            files[name] = plot_difference(table, policy, out / name)
    return files
