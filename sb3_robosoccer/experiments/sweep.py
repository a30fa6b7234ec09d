"""Sweeps: a training config x a grid of ``--set`` values x seeds, trained and evaluated.

A sweep file (YAML, validated into :class:`SweepConfig`)::

    config: paper               # a shipped train config (paper, default, ppo) or a path
    set: {training_steps: 2000} # --set values of every trial (optional)
    seeds: [10, 11, 12]         # training seeds: every grid point is trained with each
    grid: {hyperparams.learning_rate: [8.0e-3, 1.0e-3]}   # --set key: values
    eval: {domains: [simple, dynamic], seeds: [10], problems: 100}
    retries: 2                  # further attempts of a trial that fails or whose worker dies
    cpus_per_trial: 1           # CPUs Ray reserves for each trial

A *trial* is one grid point with one seed: a run folder exactly as ``robosoccer train``
writes it, then the final model evaluated decentrally on the eval domains, seeds and
problems. The trials are independent; :func:`run_sweep` hands them to
:func:`sb3_robosoccer.experiments.tasks.run_tasks`, on Ray (the ``distributed`` extra) or one after
another in this process. The sweep folder ``OUT`` holds::

    sweep.yaml                   the sweep as run (the base config resolved): a rerun
                                 with another base, evaluation or grid is refused
    runs/NAME/                   the trial's run folder (robosoccer train's layout)
    trials/NAME/result.json      the trial's record: status, error, times, where it ran
                                 (host, Ray node id), metric means
    trials/NAME/episodes.csv     its evaluation, one row per problem and domain
    trials.csv                   one row per trial (rewritten as each trial ends)
    summary.csv                  per grid point over the seeds: n, mean, std, 95% CI
                                 (both name a grid key's column grid.KEY, apart from
                                 their own columns: grid.domain is a grid value,
                                 domain the evaluation's domain)
    sweep.png                    score per grid point (1-D grid: bars, 2-D: a heat map)
    manifest.json                the command, its arguments, its files (complete at the end)

The driver (this process) writes every file of ``trials/`` and the tables, atomically;
the workers write only the run folders (so on a cluster ``OUT`` should be a shared
folder, mounted at the same path on every node). A trial whose ``result.json`` says
``ok`` is never run again: a rerun of the same sweep into the same folder runs the
rest (failed trials included), and a trial cut off in training continues from its last
checkpoint (bit-exact, :func:`sb3_robosoccer.training.train`). Training and evaluation
are seeded and use one thread, so a trial gives the same numbers serially and on Ray.

A rerun may add grid values and seeds (the new trials run, ``sweep.yaml`` is updated and
says so); one that would leave out a trial of the folder (fewer values or seeds, another
grid key), or that has another base config or evaluation, is refused unless ``force``
replaces the folder's sweep. A sweep has at most :data:`SWEEP_MAX_TRIALS` trials.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import re
import socket
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from sb3_robosoccer.common.config import ConfigError, build_config, plain, read_yaml
from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.common.outputs import OutputFolder
from sb3_robosoccer.evaluation.runner import SEED_MAX, check_fits, check_seeds
from sb3_robosoccer.experiments.tasks import check_ray, ray_session, run_tasks
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, domain_to_dict, load_domain

__all__ = [
    "GRID_PREFIX",
    "SWEEP_MAX_TRIALS",
    "SWEEP_METRICS",
    "SweepConfig",
    "SweepEval",
    "SweepInterrupted",
    "SweepResult",
    "Trial",
    "count_trials",
    "expand_trials",
    "grid_column",
    "load_sweep",
    "plot_sweep",
    "run_sweep",
    "summarize_sweep",
    "train_run",
]

#: Per-domain metric means a trial records (means over its evaluation problems).
SWEEP_METRICS: tuple[str, ...] = ("score", "collisions", "targets_reached", "success", "path_length")

#: The most trials a sweep may have (grid points x seeds), refused up front.
SWEEP_MAX_TRIALS = 10_000
#: What a grid key's column in trials.csv and summary.csv starts with (``grid.domain``).
GRID_PREFIX = "grid."

Progress = Callable[[str], None]
#: Called with (what, done, in all): ``"expanding"`` as the trials are built, ``"trials"``
#: as they end.
Counts = Callable[[str, int, int], None]


def grid_column(key: str) -> str:
    """The column of a grid key in trials.csv and summary.csv: ``grid.KEY``, apart from the
    tables' own columns (``domain``, ``seed``, ``metric``, ...)."""
    return GRID_PREFIX + key


@dataclass(frozen=True)
class SweepEval:
    """How every trial's final model is evaluated (as ``robosoccer eval``).

    :param domains: built-in domain names or domain YAML paths
    :param seeds: problem seeds
    :param problems: problems per seed
    """

    domains: list[str] = dataclasses.field(default_factory=lambda: ["simple"])
    seeds: list[int] = dataclasses.field(default_factory=lambda: [10])
    problems: int = 100


@dataclass(frozen=True)
class SweepConfig:
    """A sweep (module docstring).

    :param config: the base training config: ``paper``, ``default``, ``ppo`` or a path
        (relative to the working folder, else to the sweep file)
    :param set: ``--set`` keys and values applied to the base config for every trial
    :param seeds: training seeds; every grid point is trained once with each
    :param grid: ``--set`` keys of the train config, each with a list of values; the
        trials are every combination (an empty grid: the base config alone)
    :param eval: the evaluation of every trial (:class:`SweepEval`)
    :param retries: further attempts of a trial that raised or whose worker died
    :param cpus_per_trial: CPUs Ray reserves for each trial
    """

    config: str = "default"
    set: dict[str, Any] = dataclasses.field(default_factory=dict)
    seeds: list[int] = dataclasses.field(default_factory=lambda: [10])
    grid: dict[str, Any] = dataclasses.field(default_factory=dict)
    eval: SweepEval = dataclasses.field(default_factory=SweepEval)
    retries: int = 2
    cpus_per_trial: float = 1.0


_MINIMA = {"eval.problems": (1, True), "retries": (0, True), "cpus_per_trial": (0, False)}


@dataclass(frozen=True)
class Trial:
    """One grid point with one seed.

    :param name: its folder name under ``runs/`` and ``trials/``
    :param values: the grid values, by key
    :param seed: the training seed
    :param overrides: the ``--set`` strings that make its config from the base
    :param config: its resolved train config (``config.yaml`` of its run folder)
    """

    name: str
    values: dict[str, Any]
    seed: int
    overrides: tuple[str, ...]
    config: dict[str, Any]


def _yaml_value(value: Any) -> str:
    """A value as ``--set`` text that parses back to it (JSON is YAML's flow syntax)."""
    return json.dumps(value)


def _cell(value: Any) -> str:
    """A grid value as one CSV cell, exactly as given (``1e-07``, not the CSV's ``0.000000``):
    strings as they are, anything else as JSON (numbers, ``true``, ``[64, 64]``)."""
    return value if isinstance(value, str) else json.dumps(value)


def _resolve_config_path(value: str, sweep_file: Path | None) -> Path:
    from sb3_robosoccer.training.config import builtin_train_config

    path = Path(value)
    if path.exists():
        return path
    if sweep_file is not None and not path.is_absolute() and (sweep_file.parent / path).exists():
        return sweep_file.parent / path
    if path.suffix == "" and builtin_train_config(value).is_file():
        return builtin_train_config(value)
    return path


#: The largest training seed (a train config's ``seed``).
TRAIN_SEED_MAX = 2**32 - 1


def _check_seeds(seeds: list[int], key: str, source: str, maximum: int) -> None:
    if not seeds:
        raise ConfigError(f"{source}: {key}: must list at least one seed")
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ConfigError(f"{source}: {key}: must be distinct integers >= 0, got {seeds}")
    too_big = [s for s in seeds if s > maximum]
    if too_big:
        raise ConfigError(f"{source}: {key}: {too_big[0]} is out of range: seeds go from 0 to {maximum}")


def _check_key(key: Any, where: str) -> None:
    if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*", key):
        raise ConfigError(f"{where}: expected a dotted config key such as hyperparams.learning_rate")
    if key == "seed":
        raise ConfigError(f"{where}: list training seeds under seeds:")


def _fixed_overrides(spec: SweepConfig) -> list[str]:
    """The ``--set`` strings of the sweep's ``set:``, applied to the base of every trial."""
    return [f"{key}={_yaml_value(value)}" for key, value in spec.set.items()]


def parse_sweep(data: Any, source: str, sweep_file: Path | None = None) -> SweepConfig:
    """Validate a mapping into a :class:`SweepConfig`; also checks that the base config
    and every grid value give a valid train config (one-line :class:`ConfigError`)."""
    from sb3_robosoccer.training.config import load_train_config

    spec: SweepConfig = build_config(SweepConfig, data, source, _MINIMA)
    _check_seeds(spec.seeds, "seeds", source, TRAIN_SEED_MAX)
    _check_seeds(spec.eval.seeds, "eval.seeds", source, SEED_MAX)
    try:
        check_seeds(spec.eval.seeds, spec.eval.problems)
    except ValueError as exc:
        raise ConfigError(f"{source}: eval.problems: {exc}") from None
    if not spec.eval.domains:
        raise ConfigError(f"{source}: eval.domains: must list at least one domain")
    for domain in spec.eval.domains:
        try:
            config = load_domain(domain)
        except DomainError as exc:
            raise ConfigError(f"{source}: eval.domains: {exc}") from None
        try:  # every trial's evaluation, before the first trial trains
            check_fits(config, len(spec.eval.seeds) * spec.eval.problems)
        except ValueError as exc:
            raise ConfigError(f"{source}: eval.problems: {exc}") from None
    path = _resolve_config_path(spec.config, sweep_file)
    try:
        load_train_config(path)
    except ConfigError as exc:
        raise ConfigError(f"{source}: config: {exc}") from None
    fixed = _fixed_overrides(spec)
    for key, values in spec.grid.items():
        where = f"{source}: grid.{key}"
        _check_key(key, where)
        if key in spec.set:
            raise ConfigError(f"{where}: is also under set:; give it in one place")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: must be a non-empty list of values, got {values!r}")
    _check_size(spec, source)
    for key, value in spec.set.items():
        _check_key(key, f"{source}: set.{key}")
        try:
            load_train_config(path, [f"{key}={_yaml_value(value)}"])
        except ConfigError as exc:
            raise ConfigError(f"{source}: set.{key}: {exc}") from None
    for key, values in spec.grid.items():
        where = f"{source}: grid.{key}"
        if len({json.dumps(v, sort_keys=True) for v in values}) != len(values):
            raise ConfigError(f"{where}: lists a value twice")
        for value in values:
            try:
                load_train_config(path, [*fixed, f"{key}={_yaml_value(value)}"])
            except ConfigError as exc:
                raise ConfigError(f"{where}: {value!r}: {exc}") from None
    return dataclasses.replace(spec, config=str(path))


def count_trials(spec: SweepConfig) -> int:
    """How many trials the sweep has: grid points x seeds (without building them)."""
    return math.prod(len(values) for values in spec.grid.values()) * len(spec.seeds)


def _check_size(spec: SweepConfig, source: str) -> None:
    count = count_trials(spec)
    if count <= SWEEP_MAX_TRIALS:
        return
    factors = [f"{len(values)} {key}" for key, values in spec.grid.items()]
    key = "grid" if spec.grid else "seeds"
    raise ConfigError(
        f"{source}: {key}: {count:,} trials ({' x '.join([*factors, f'{len(spec.seeds)} seeds'])}), "
        f"more than the {SWEEP_MAX_TRIALS:,} a sweep may have; split it into smaller sweeps"
    )


def load_sweep(path: str | Path) -> SweepConfig:
    """Read and validate a sweep file.

    :raises ConfigError: a missing or broken file, an unknown key, a bad value
    """
    path = Path(path)
    data = read_yaml(path)
    return parse_sweep({} if data is None else data, str(path), path)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.=+-]+", "-", text).strip("-")


def expand_trials(spec: SweepConfig, progress: Callable[[int, int], None] | None = None) -> list[Trial]:
    """Every grid point with every seed, in order (the grid's keys vary slowest, seeds fastest).

    :param progress: called with (trials built, trials in all) after each grid point
    """
    from sb3_robosoccer.training.config import load_train_config

    path = _resolve_config_path(spec.config, None)
    keys = list(spec.grid)
    total = count_trials(spec)
    trials = []
    for combo in itertools.product(*(spec.grid[k] for k in keys)):
        values = dict(zip(keys, combo, strict=True))
        grid = [f"{k}={_yaml_value(v)}" for k, v in values.items()]
        parts = [f"{k.rsplit('.', 1)[-1]}={_slug(json.dumps(v).strip(chr(34)))}" for k, v in values.items()]
        # The seed is a plain field (its range is checked): one config per grid point.
        point = load_train_config(path, (*_fixed_overrides(spec), *grid, f"seed={spec.seeds[0]}")).resolved()
        for seed in spec.seeds:
            overrides = (*_fixed_overrides(spec), *grid, f"seed={seed}")
            config = {**copy.deepcopy(point), "seed": seed}
            trials.append(Trial("_".join([*parts, f"seed{seed}"]), values, seed, overrides, config))
        if progress is not None:
            progress(len(trials), total)
    names = [t.name for t in trials]
    if len(set(names)) != len(names) or max(map(len, names)) > 100:
        # Readable names collide or grow too long: tell them apart by a digest of their values.
        import hashlib

        def digest(t: Trial) -> str:
            return hashlib.sha1(json.dumps([t.values, t.seed], sort_keys=True).encode()).hexdigest()[:8]

        trials = [dataclasses.replace(t, name=f"{t.name[:80]}_{digest(t)}") for t in trials]
    return trials


# -- one trial (runs in a worker) -----------------------------------------------------------
def _same_config(run_dir: Path, config: Any) -> bool:
    try:
        return read_yaml(run_dir / "config.yaml") == config.resolved()
    except ConfigError:
        return False


def train_run(config_data: Mapping[str, Any], run_dir: str | Path, force: bool = False) -> dict[str, Any]:
    """Train a resolved config into ``run_dir``, or finish or keep what is there.

    A finished run of the same config is kept (``trained`` is false), an unfinished one
    continues from its last checkpoint, anything else starts over when ``force``.
    A Ctrl-C in training is a ``KeyboardInterrupt`` (a checkpoint was written), so that
    :func:`~sb3_robosoccer.experiments.tasks.run_tasks` does not retry it.

    :raises ConfigError: ``run_dir`` holds a run of another config and ``force`` is false
    """
    from sb3_robosoccer.training.checkpoints import list_checkpoints
    from sb3_robosoccer.training.config import parse_train_config
    from sb3_robosoccer.training.run import TrainingInterrupted, train

    run_dir = Path(run_dir)
    config = parse_train_config(dict(config_data), str(run_dir / "config.yaml"))
    ours = (run_dir / "config.yaml").is_file() and _same_config(run_dir, config)
    if (run_dir / "config.yaml").is_file() and not ours and not force:
        raise ConfigError(f"{run_dir}: holds a run of another config; pass --force to overwrite it")
    if ours and not force and (run_dir / "model.zip").is_file():
        return {"trained": False, "train_s": math.nan}
    resume = ours and not force and bool(list_checkpoints(run_dir))
    try:
        result = train(None if resume else config, run_dir, resume=resume, force=True)
    except TrainingInterrupted:
        raise KeyboardInterrupt from None
    return {"trained": True, "train_s": result.wall_time_s, "resumed": resume}


def run_trial(
    config_data: dict[str, Any],
    run_dir: str,
    name: str,
    domains: Sequence[DomainConfig],
    seeds: Sequence[int],
    problems: int,
) -> dict[str, Any]:
    """Train one trial (or finish it) and evaluate its final model; what the driver records."""
    import torch

    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import run_policies

    trained = train_run(config_data, run_dir)
    torch.set_num_threads(1)  # evaluation: one thread, as robosoccer eval
    start = time.perf_counter()
    policies = []
    for domain in domains:
        policy, config, files = make_policy("model", Path(run_dir) / "model.zip", domain)
        policy.name = name
        policies.append((policy, config, files))
    episodes, _ = run_policies(policies, seeds, problems)
    return {
        "train_s": trained["train_s"],
        "eval_s": time.perf_counter() - start,
        "node": socket.gethostname(),
        "ray_node": _ray_node(),
        "episodes": episodes,
    }


def _ray_node() -> str:
    """The id of the Ray node this runs on (several nodes may share a host name), or ``""``."""
    import sys

    ray = sys.modules.get("ray")  # imported only where Ray runs the trial
    if ray is None or not ray.is_initialized():
        return ""
    return str(ray.get_runtime_context().get_node_id())


# -- the sweep (the driver) -------------------------------------------------------------------
class SweepInterrupted(Exception):
    """Ctrl-C: the trials that finished are recorded; a rerun continues with the rest."""

    def __init__(self, finished: int, total: int) -> None:
        super().__init__(f"interrupted: {finished} of {total} trials finished")
        self.finished, self.total = finished, total


@dataclass
class SweepResult:
    """What a sweep left in its folder.

    :param trials: the table of ``trials.csv``
    :param summary: the table of ``summary.csv``
    :param files: the files written, by name
    :param ran: trials run by this call (the rest were finished already)
    """

    trials: pd.DataFrame
    summary: pd.DataFrame
    files: dict[str, Path]
    ran: int

    @property
    def failed(self) -> int:
        return int((self.trials.status == "failed").sum())


def _sweep_record(spec: SweepConfig) -> dict[str, Any]:
    """What a rerun into the same folder must share: the base config and the evaluation."""
    from sb3_robosoccer.training.config import load_train_config

    record = {
        "base": load_train_config(_resolve_config_path(spec.config, None), _fixed_overrides(spec)).resolved(),
        "eval": {
            "domains": [domain_to_dict(load_domain(d)) for d in spec.eval.domains],
            "seeds": list(spec.eval.seeds),
            "problems": spec.eval.problems,
        },
    }
    return yaml.safe_load(yaml.safe_dump(record))  # as it reads back from the file


def _lost_trials(stored: Mapping[str, Any], spec: SweepConfig) -> str:
    """What of the folder's sweep (``sweep:`` of its sweep.yaml) ``spec`` leaves out, or ``""``."""
    grid, seeds = stored.get("grid"), stored.get("seeds")
    if not isinstance(grid, Mapping) or not isinstance(seeds, list):
        return "its sweep.yaml lists no grid and seeds"
    if set(grid) != set(spec.grid):
        were = ", ".join(grid) or "none"
        return f"grid keys {', '.join(spec.grid) or 'none'}; the folder's are {were}"

    def same(value: Any) -> str:
        return json.dumps(value, sort_keys=True)

    for key, values in grid.items():
        new = {same(v) for v in spec.grid[key]}
        gone = [v for v in (values if isinstance(values, list) else [values]) if same(v) not in new]
        if gone:
            return f"grid.{key} leaves out {_cell(gone[0])}, which the folder's sweep has"
    gone = [seed for seed in seeds if seed not in spec.seeds]
    if gone:
        return f"seeds leaves out {gone[0]}, which the folder's sweep has"
    return ""


def _check_sweep_folder(
    spec: SweepConfig, out: Path, folder: OutputFolder, trials: Sequence[Trial], say: Progress
) -> None:
    """Refuse a folder that holds another sweep or other files; record this sweep in it.

    With ``force`` (the folder's) the earlier sweep is replaced: its files go first.
    """
    record = _sweep_record(spec)
    stored_path = out / "sweep.yaml"
    refuse = "pass --force to replace it, or choose another --out (nothing was changed)"
    stored = None
    if folder.force:
        folder.start()  # removes the earlier set, sweep.yaml with it
    elif stored_path.is_file():
        stored = read_yaml(stored_path)
        if not isinstance(stored, Mapping) or not isinstance(stored.get("resolved"), Mapping):
            raise ConfigError(f"{stored_path}: not a sweep record of robosoccer sweep")
        differ = [k for k in ("base", "eval") if stored["resolved"].get(k) != record[k]]
        if differ:
            what = " and ".join({"base": "base config", "eval": "evaluation"}[k] for k in differ)
            raise ConfigError(f"{out}: holds a sweep with another {what}; {refuse}")
        lost = _lost_trials(stored.get("sweep") or {}, spec)
        names = {t.name for t in trials}
        on_disk = sorted(
            {p.name for sub in ("runs", "trials") if (out / sub).is_dir() for p in (out / sub).iterdir()}
            - names
        )
        if not lost and on_disk:
            lost = f"{len(on_disk)} trial(s) of the folder are not among its trials ({on_disk[0]})"
        if lost:
            raise ConfigError(f"{out}: holds a sweep with another grid: this sweep's {lost}; {refuse}")
    elif folder.user_entries():
        raise ConfigError(f"{out}: is not empty and holds no sweep.yaml; choose another --out")
    folder.start()
    data = {"sweep": plain(spec), "resolved": record}
    if stored is not None and yaml.safe_load(yaml.safe_dump(data)) == stored:
        return
    if stored is not None:
        before = count_trials(dataclasses.replace(spec, **{k: stored["sweep"][k] for k in ("grid", "seeds")}))
        grows = f"from {before} to {len(trials)} trials" if before != len(trials) else "its settings"
        say(f"{stored_path}: updated to this sweep ({grows}); the finished trials stay")
    with atomic_path(stored_path) as tmp:
        tmp.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def _read_result(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1, allow_nan=True) + "\n", encoding="utf-8")


def _trials_table(spec: SweepConfig, trials: Sequence[Trial], records: Mapping[str, dict]) -> pd.DataFrame:
    domains = [load_domain(d).name for d in spec.eval.domains]
    rows = []
    for trial in trials:
        record = records.get(trial.name, {})
        row: dict[str, Any] = {"trial": trial.name}
        row |= {grid_column(key): _cell(value) for key, value in trial.values.items()}
        row |= {
            "seed": trial.seed,
            "overrides": " ".join(f"--set {o}" for o in trial.overrides[len(spec.set) : -1]),
            "run_dir": f"runs/{trial.name}",
            "status": record.get("status", "pending"),
            "error": record.get("error") or "",
            "train_s": record.get("train_s", math.nan),
            "eval_s": record.get("eval_s", math.nan),
            "node": record.get("node", ""),
        }
        means = record.get("means", {})
        for domain in domains:
            for metric in SWEEP_METRICS:
                row[f"{domain}_{metric}"] = means.get(domain, {}).get(metric, math.nan)
        rows.append(row)
    frame = pd.DataFrame(rows)
    for column in ("train_s", "eval_s", *(c for c in frame.columns if c.endswith(SWEEP_METRICS))):
        frame[column] = frame[column].astype(float)
    return frame


def summarize_sweep(trials: pd.DataFrame, grid_keys: Sequence[str], domains: Sequence[str]) -> pd.DataFrame:
    """Per grid point, domain and metric: n, mean, std and 95% t-interval over the seeds
    (each seed's value is its trial's mean over the evaluation problems; failed and
    pending trials are left out, so ``n`` says how many seeds count).

    :param trials: the table of trials.csv (a grid key's column is :func:`grid_column`)
    :param grid_keys: the grid's keys (``domain``, ``hyperparams.learning_rate``)
    """
    from sb3_robosoccer.evaluation.results import describe

    rows = []
    keys = [grid_column(k) for k in grid_keys]
    groups = trials.groupby(keys, sort=False, dropna=False) if keys else [((), trials)]
    for point, group in groups:
        point = point if isinstance(point, tuple) else (point,)
        done = group[group.status == "ok"]
        for domain in domains:
            for metric in SWEEP_METRICS:
                stats = describe(done[f"{domain}_{metric}"])
                rows.append(
                    {**dict(zip(keys, point, strict=True)), "domain": domain, "metric": metric, **stats}
                )
    return pd.DataFrame(rows)


def _label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def plot_sweep(
    summary: pd.DataFrame, grid_keys: Sequence[str], path: str | Path, metric: str = "score"
) -> Path:
    """The metric per grid point and domain: bars with 95% intervals over the seeds for a
    1-D grid, a heat map of the means for a 2-D grid (atomic write); a panel per
    evaluation domain, titled ``eval: DOMAIN``, its axes the grid's keys.

    :param summary: the table of :func:`summarize_sweep`
    :param grid_keys: the grid's keys (their columns are :func:`grid_column`)
    :raises ValueError: the grid has no key or more than two
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(grid_keys)
    if len(names) not in (1, 2):
        raise ValueError(f"a sweep plot needs a 1-D or 2-D grid, got {len(names)} keys")
    keys = [grid_column(k) for k in names]
    data = summary[summary.metric == metric]
    domains = list(dict.fromkeys(data.domain))
    fig = Figure(figsize=(4.2 * len(domains), 3.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(1, len(domains)))
    for ax, domain in zip(axes, domains, strict=True):
        part = data[data.domain == domain]
        if len(keys) == 1:
            labels = [_label(v) for v in part[keys[0]]]
            x = np.arange(len(part))
            err = np.vstack([part["mean"] - part.ci95_low, part.ci95_high - part["mean"]])
            ax.bar(x, part["mean"], yerr=np.nan_to_num(err), capsize=3, color="tab:blue")
            ax.set_xticks(x, labels, rotation=30 if max(map(len, labels)) > 6 else 0)
            ax.set_xlabel(names[0])
            ax.set_ylabel(f"{metric} (mean over seeds, 95% CI)")
            ax.axhline(0, color="black", linewidth=0.6)
            ax.grid(axis="y", alpha=0.3)
        else:
            rows = list(dict.fromkeys(part[keys[0]]))
            cols = list(dict.fromkeys(part[keys[1]]))
            table = part.pivot_table(index=keys[0], columns=keys[1], values="mean", sort=False, dropna=False)
            grid = table.reindex(index=rows, columns=cols).to_numpy(dtype=float)
            image = ax.imshow(grid, cmap="viridis", aspect="auto")
            for (i, j), value in np.ndenumerate(grid):
                if value == value:
                    ax.text(j, i, f"{value:.3g}", ha="center", va="center", color="white", fontsize=8)
            ax.set_xticks(range(len(cols)), [_label(c) for c in cols])
            ax.set_yticks(range(len(rows)), [_label(r) for r in rows])
            ax.set_xlabel(names[1])
            ax.set_ylabel(names[0])
            fig.colorbar(image, ax=ax, label=f"{metric} (mean over seeds)")
        ax.set_title(f"eval: {domain}")
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    return path


def run_sweep(
    spec: SweepConfig,
    out: str | Path,
    backend: str = "serial",
    address: str | None = None,
    max_concurrent: int | None = None,
    progress: Progress | None = None,
    manifest_args: Mapping[str, Any] | None = None,
    *,
    force: bool = False,
    source: str | Path | None = None,
    counts: Counts | None = None,
) -> SweepResult:
    """Run the sweep's trials that are not finished, record each as it ends, write the tables.

    The sweep holds the lock of ``out`` while it runs (:mod:`sb3_robosoccer.common.outputs`);
    its files are written in place as trials end, so a rerun continues where it stopped.
    On Ray, the cluster is joined (or a local Ray started) and its nodes' CPUs checked
    before anything is written.

    :param backend: ``"serial"`` (in this process) or ``"ray"`` (see :mod:`sb3_robosoccer.experiments.tasks`)
    :param address: ray: the cluster's address (``None``: a local Ray on this machine)
    :param max_concurrent: at most this many trials at once (default: as many as fit)
    :param progress: called with a line for the user (a trial ended, what a rerun keeps)
    :param manifest_args: the arguments the folder's manifest records (default: the sweep)
    :param force: replace the sweep ``out`` holds (its files, and any other command's
        results there) instead of refusing another one
    :param source: the sweep file, named in errors
    :param counts: called with (what, done, in all) as the trials are built and as they end
    :raises ConfigError: ``out`` holds another sweep or other files; no Ray node has
        ``cpus_per_trial`` CPUs
    :raises BackendError: Ray is not installed, or ``address`` does not answer as Ray
    :raises FolderBusyError: another command is writing ``out``
    :raises SweepInterrupted: Ctrl-C; the trials that finished are recorded
    """
    if backend == "ray":
        check_ray(address)
    out = Path(out).resolve()  # workers elsewhere (other folders, other nodes) see the same path
    built = None if counts is None else lambda done, total: counts("expanding", done, total)
    trials = expand_trials(spec, built)
    args = {"sweep": plain(spec)} if manifest_args is None else manifest_args
    names = ["sweep.yaml", "runs", "trials", "trials.csv", "summary.csv", "sweep.png"]

    def run() -> SweepResult:
        with OutputFolder(out, "sweep", args, in_place=names, force=force, say=progress) as folder:
            return _run_sweep(spec, out, folder, trials, backend, address, max_concurrent, progress, counts)

    if backend != "ray":
        return run()
    with ray_session(address) as ray:  # joined before the folder is touched
        _check_cpus(ray, spec.cpus_per_trial, str(source or "sweep"), address)
        return run()


def _check_cpus(ray: Any, cpus: float, source: str, address: str | None) -> None:
    """Refuse ``cpus_per_trial`` that no node of the Ray cluster has (Ray would wait forever)."""
    nodes = [n.get("Resources", {}).get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")]
    largest = max(nodes, default=0.0)
    if cpus <= largest:
        return
    where = f"the Ray cluster at {address}" if address else "the local Ray"
    total = ray.cluster_resources().get("CPU", 0.0)
    raise ConfigError(
        f"{source}: cpus_per_trial: {cpus:g} CPUs per trial, but no node of {where} has that many "
        f"(the largest has {largest:g}, {total:g} in all)"
    )


def _run_sweep(
    spec: SweepConfig,
    out: Path,
    folder: OutputFolder,
    trials: list[Trial],
    backend: str,
    address: str | None,
    max_concurrent: int | None,
    progress: Progress | None,
    counts: Counts | None,
) -> SweepResult:
    say = progress or (lambda message: None)
    _check_sweep_folder(spec, out, folder, trials, say)
    domains = [load_domain(d) for d in spec.eval.domains]
    names = [d.name for d in domains]
    records: dict[str, dict] = {}
    for trial in trials:
        record = _read_result(out / "trials" / trial.name / "result.json")
        if record is not None:
            records[trial.name] = record
    todo = [t for t in trials if records.get(t.name, {}).get("status") != "ok"]
    tally = counts or (lambda what, done, total: None)
    if len(todo) < len(trials):
        say(
            f"{len(trials) - len(todo)} of {len(trials)} trials finished already: "
            f"running the other {len(todo)}"
        )

    def write_trials() -> pd.DataFrame:
        from sb3_robosoccer.evaluation.results import write_csv

        table = _trials_table(spec, trials, records)
        write_csv(table, out / "trials.csv")
        return table

    def record(result: Any) -> None:
        trial = todo[result.index]
        ran[0] += 1
        folder = out / "trials" / trial.name
        entry: dict[str, Any] = {
            "trial": trial.name,
            "values": trial.values,
            "seed": trial.seed,
            "overrides": list(trial.overrides),
        }
        if result.ok:
            episodes = result.value["episodes"]
            from sb3_robosoccer.evaluation.results import write_csv

            write_csv(episodes, folder / "episodes.csv")
            means = episodes.groupby("domain", sort=False)[list(SWEEP_METRICS)].mean().astype(float)
            entry |= {
                "status": "ok",
                "error": None,
                **{k: result.value[k] for k in ("train_s", "eval_s", "node", "ray_node")},
                "means": {domain: means.loc[domain].to_dict() for domain in means.index},
            }
        else:
            entry |= {"status": "failed", "error": result.error}
        _write_json(folder / "result.json", entry)
        records[trial.name] = entry
        write_trials()
        done = sum(records.get(t.name, {}).get("status") == "ok" for t in trials)
        status = "ok" if result.ok else f"failed: {result.error}"
        say(f"trial {trial.name}: {status} ({done}/{len(trials)} done)")
        tally("trials", len(trials) - len(todo) + ran[0], len(trials))

    args = [
        (t.config, str(out / "runs" / t.name), t.name, domains, spec.eval.seeds, spec.eval.problems)
        for t in todo
    ]
    ran = [0]  # trials of this call that ended
    tally("trials", len(trials) - len(todo), len(trials))
    interrupted = False
    try:
        run_tasks(
            run_trial,
            args,
            backend,  # type: ignore[arg-type]
            jobs=max_concurrent,
            retries=spec.retries,
            cpus=spec.cpus_per_trial,
            address=address,
            on_result=record,
        )
    except KeyboardInterrupt:
        interrupted = True
    table = write_trials()
    files = {"trials": out / "trials.csv"}
    summary = summarize_sweep(table, list(spec.grid), names)
    from sb3_robosoccer.evaluation.results import write_csv

    files["summary"] = write_csv(summary, out / "summary.csv")
    if len(spec.grid) in (1, 2) and (table.status == "ok").any():
        files["plot"] = plot_sweep(summary, list(spec.grid), out / "sweep.png")
    if interrupted:
        raise SweepInterrupted(int((table.status == "ok").sum()), len(trials))
    folder.commit()
    return SweepResult(table, summary, files, len(todo))
