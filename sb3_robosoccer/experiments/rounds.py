"""Adversarial rounds: the planner and the pursuers trained in turn, from one config.

A *rounds config* (``configs/train/rounds.yaml``, run by ``robosoccer train``) names a
domain whose opponents are external (``obstacle_control: external``), the planner to
start from, and the training configs of both sides. Round ``r`` (1 .. ``rounds``):

1. **pursuers** ``r``: the opponents learn (``team: opponents``) against planner
   ``r - 1`` (``partner_model``); planner 0 is ``planner_start``;
2. **planner** ``r``: every agent learns (``team: true``) against pursuers ``r``
   (``partner_model``), from the weights of planner ``r - 1`` (``init_model``, with
   ``continue_planner``; pursuers likewise with ``continue_pursuers``);
3. **evaluation** on the test problems (``eval_seeds`` x ``eval_problems``): planner
   ``r``, planner ``r - 1`` and the straight line, each against pursuers ``r`` and
   against straight-line pursuers (:func:`~sb3_robosoccer.sim.baselines.pursuit_actions`).
   Round 0 is the start: planner 0 and the straight line against straight-line pursuers.

The folder (:mod:`sb3_robosoccer.common.outputs`)::

    rounds.yaml                 the resolved rounds config
    runs/round1_pursuers/ ...   the training runs (run folders of robosoccer train)
    runs/round1_planner/ ...
    episodes.csv                every evaluated problem (round, policy, opponents, ...)
    rounds.csv                  per round, policy and opponents: the mean score (95%
                                t-interval), targets and collisions; the paired
                                difference to the straight line under the same
                                opponents; against learned pursuers, the loss from
                                straight-line to learned pursuers, paired per problem
    rounds.png                  the scores per round

The runs are written in place as they train: an interrupted rounds run continues where
it stopped when the same command is run again (or ``robosoccer train --resume OUT``),
keeping every finished training run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from sb3_robosoccer.common.config import ConfigError, apply_overrides, build_config, plain, read_yaml
from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.common.outputs import OutputFolder
from sb3_robosoccer.sim.domains import DomainConfig, DomainError, domain_to_dict, load_domain
from sb3_robosoccer.training.config import TrainConfig, parse_train_config

__all__ = [
    "ROUNDS_FILES",
    "RoundsConfig",
    "evaluate_rounds",
    "is_rounds_config",
    "load_rounds_config",
    "parse_rounds_config",
    "rounds_table",
    "run_rounds",
]

#: What a rounds run commits beside its runs (``rounds.yaml`` and ``runs/`` are written in place).
ROUNDS_FILES = ["episodes.csv", "rounds.csv", "rounds.png"]
#: Keys of a side's training config that the rounds set.
_SET_BY_ROUNDS = ("domain", "domains", "team", "partner_model", "init_model")
#: What a side's ``domain_overrides`` may change: how that side sees and is rewarded.
_SIDE_OVERRIDES = ("observation", "reward")
_METRICS = ("score", "targets_reached", "collisions")


@dataclass(frozen=True)
class RoundsConfig:
    """Adversarial rounds (module docstring).

    :param rounds: how many rounds (pursuers, then planner, then evaluation)
    :param domain: the domain both teams play (a name, a YAML file or a mapping); with
        ``domain_overrides`` its opponents must be external
    :param domain_overrides: changes to the domain (``{obstacle_control: external}``)
    :param planner_start: planner 0, the first pursuers' partner: a model file, or
        ``"default"`` (the embedded model)
    :param continue_planner: planner ``r`` starts from planner ``r - 1``'s weights
        (round 1: ``planner_start``'s); ``False``: from a fresh policy every round
    :param continue_pursuers: pursuers ``r`` start from pursuers ``r - 1``'s weights
    :param eval_seeds: the problem seeds of the evaluation (the test seeds 10, 11, 12)
    :param eval_problems: problems per seed
    :param pursuers: the opponents' training config (:class:`~sb3_robosoccer.training.config.TrainConfig`
        without ``domain``, ``team``, ``partner_model`` and ``init_model``, which the
        rounds set; its ``domain_overrides`` may change ``observation`` and ``reward``)
    :param planner: the agents' training config, the same way
    """

    rounds: int = 3
    domain: str | dict[str, Any] = "agile"
    domain_overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    planner_start: str = "default"
    continue_planner: bool = True
    continue_pursuers: bool = False
    eval_seeds: list[int] = dataclasses.field(default_factory=lambda: [10, 11, 12])
    eval_problems: int = 100
    pursuers: dict[str, Any] = dataclasses.field(default_factory=dict)
    planner: dict[str, Any] = dataclasses.field(default_factory=dict)

    def domain_config(self) -> DomainConfig:
        """The domain of the rounds, with ``domain_overrides`` applied."""
        config = load_domain(self.domain)
        return config.replace(**self.domain_overrides) if self.domain_overrides else config

    def side_config(self, side: str, partner: str | None, init: str | None) -> TrainConfig:
        """The training config of ``side`` (``"pursuers"`` or ``"planner"``) against the
        model file ``partner`` (``None``: the straight-line rules), starting from ``init``
        (``None``: fresh)."""
        data = dict(getattr(self, side))
        data |= {
            "domain": domain_to_dict(self.domain_config()),
            "team": "opponents" if side == "pursuers" else True,
            "partner_model": partner,
            "init_model": init,
        }
        return parse_train_config(data, side)

    def resolved(self) -> dict[str, Any]:
        """Plain data with the domain inline: what ``rounds.yaml`` holds."""
        data = plain(self)
        data["domain"] = domain_to_dict(self.domain_config())
        data["domain_overrides"] = {}
        return data


def is_rounds_config(data: Any) -> bool:
    """Whether YAML data is a rounds config (a mapping with ``rounds``), not a training config."""
    return isinstance(data, Mapping) and "rounds" in data


def parse_rounds_config(data: Any, source: str) -> RoundsConfig:
    """Validate a mapping into a :class:`RoundsConfig` (one-line :class:`ConfigError`),
    both sides' training configs included."""
    config = build_config(RoundsConfig, data, source, {"rounds": (1, True), "eval_problems": (1, True)})

    def err(key: str, message: str) -> ConfigError:
        return ConfigError(f"{source}: {key}: {message}", key=key)

    try:
        domain = config.domain_config()
    except DomainError as exc:
        raise err("domain", str(exc)) from None
    if domain.obstacle_control != "external":
        raise err(
            "domain_overrides",
            f"the rounds need external opponents (obstacle_control: external); {domain.name!r} has "
            f"{domain.obstacle_control!r}",
        )
    if not config.eval_seeds:
        raise err("eval_seeds", "must name at least one seed")
    for i, seed in enumerate(config.eval_seeds):
        if not 0 <= seed < 2**32:
            raise err(f"eval_seeds[{i}]", f"must be in 0 .. 2**32 - 1, got {seed}")
    for side in ("pursuers", "planner"):
        data_side = getattr(config, side)
        if not data_side:
            raise err(side, "must be a training config (a mapping with algorithm, n_envs, ...)")
        for key in _SET_BY_ROUNDS:
            if key in data_side:
                raise err(f"{side}.{key}", "set by the rounds (the domain, the side, its partner and start)")
        for key in data_side.get("domain_overrides", None) or {}:
            if key not in _SIDE_OVERRIDES:
                raise err(
                    f"{side}.domain_overrides.{key}",
                    f"both teams play one domain: a side may change only {' and '.join(_SIDE_OVERRIDES)}",
                )
        try:  # the partner and start are checked when the round runs (they are made there)
            config.side_config(side, "default", None)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}", key=f"{side}.{exc.key}") from None
    return config


def load_rounds_config(path: str | Path, overrides: Sequence[str] = ()) -> RoundsConfig:
    """Read, override (``--set planner.training_steps=10``) and validate a rounds config file."""
    data = read_yaml(path)
    if overrides:
        data = apply_overrides(data, overrides)
    return parse_rounds_config(data, str(path))


# -- the run -------------------------------------------------------------------------------------
def _model(planner: str) -> str:
    """A model file as the rounds record it: ``"default"``, else an absolute path."""
    return planner if planner == "default" else str(Path(planner).resolve())


def run_rounds(
    config: RoundsConfig | None,
    out: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    args: Mapping[str, Any] | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Path]:
    """Run the rounds into ``out``; returns the files committed, by name.

    :param config: the rounds; with ``resume`` ``None`` (read from ``out/rounds.yaml``)
    :param resume: continue the rounds of ``out``
    :param force: start over in a folder that holds results
    :param args: the arguments the manifest records
    :param progress: called with a line per training run and per round
    :raises ConfigError: a bad config, nothing to resume, a folder that holds other rounds
        or a training run, a ``planner_start`` that is missing or does not fit
    """
    from sb3_robosoccer.evaluation.results import write_csv
    from sb3_robosoccer.experiments.sweep import train_run
    from sb3_robosoccer.viz.plotting import plot_rounds

    out = Path(out).resolve()
    say = progress or (lambda line: None)
    if resume:
        if not (out / "rounds.yaml").is_file():
            raise ConfigError(f"{out}: nothing to resume: no rounds.yaml")
        config = parse_rounds_config(read_yaml(out / "rounds.yaml"), str(out / "rounds.yaml"))
    assert config is not None
    if config.planner_start != "default" and not Path(config.planner_start).is_file():
        raise ConfigError(f"planner_start: {config.planner_start}: no such model file", key="planner_start")
    config = dataclasses.replace(config, planner_start=_model(config.planner_start))
    _check_start(config)
    resolved = config.resolved()
    options = {"in_place": ["rounds.yaml", "runs"], "force": force and not resume, "say": progress}
    with OutputFolder(out, "train", dict(args or {}), files=ROUNDS_FILES, **options) as folder:
        if not folder.force and (out / "config.yaml").is_file():
            raise ConfigError(
                f"{out}: holds a training run, not rounds; choose another --out, or pass --force"
            )
        earlier = read_yaml(out / "rounds.yaml") if (out / "rounds.yaml").is_file() else None
        if earlier is not None and earlier != resolved and not folder.force:
            raise ConfigError(f"{out}: holds rounds of another config; pass --force to start over")
        folder.start()
        with atomic_path(out / "rounds.yaml") as tmp:
            tmp.write_text(yaml.safe_dump(resolved, sort_keys=False), encoding="utf-8")
        planner, pursuers = config.planner_start, None
        models: list[tuple[str, str | None]] = [(planner, None)]  # (planner r, pursuers r)
        for r in range(1, config.rounds + 1):
            run = out / "runs" / f"round{r}_pursuers"
            side = config.side_config("pursuers", planner, pursuers if config.continue_pursuers else None)
            _train(train_run, side, run, force, say, f"round {r}: pursuers")
            pursuers = str(run / "model.zip")
            run = out / "runs" / f"round{r}_planner"
            side = config.side_config("planner", pursuers, planner if config.continue_planner else None)
            _train(train_run, side, run, force, say, f"round {r}: planner")
            planner = str(run / "model.zip")
            models.append((planner, pursuers))
        episodes = evaluate_rounds(config, models, say)
        table = rounds_table(episodes)
        write_csv(episodes, folder.stage("episodes.csv"))
        write_csv(table, folder.stage("rounds.csv"))
        plot_rounds(
            table, folder.stage("rounds.png"), title=f"{config.domain_config().name}: adversarial rounds"
        )
        folder.commit()
    return {name: out / name for name in ROUNDS_FILES}


def _check_start(config: RoundsConfig) -> None:
    """Refuse, before any training, a ``planner_start`` that the rounds could not use: as
    the first pursuers' partner (the agents' model) and, with ``continue_planner``, as the
    first planner's weights.

    :raises ConfigError: naming the key and what does not fit
    """
    from sb3_robosoccer.training.build import build_env, build_model

    try:
        build_env(config.side_config("pursuers", config.planner_start, None)).close()
    except ValueError as exc:  # a model file that is missing, corrupt or not an agents' model
        raise ConfigError(f"planner_start: {exc}", key="planner_start") from None
    if config.continue_planner:
        planner = config.side_config("planner", None, config.planner_start)
        try:
            build_model(planner, build_env(planner))
        except ConfigError as exc:
            raise ConfigError(f"planner: {exc}", key="planner.init_model") from None


def _train(
    train_run: Callable[..., dict[str, Any]],
    config: TrainConfig,
    run_dir: Path,
    force: bool,
    say: Callable[[str], None],
    label: str,
) -> None:
    result = train_run(config.resolved(), run_dir, force)
    if result["trained"]:
        say(f"{label}: trained in {result['train_s']:.1f} s ({run_dir})")
    else:
        say(f"{label}: kept ({run_dir})")


def evaluate_rounds(
    config: RoundsConfig, models: Sequence[tuple[str, str | None]], say: Callable[[str], None]
) -> pd.DataFrame:
    """Every evaluated problem of the rounds: ``round, policy, opponents`` and the runner's columns.

    :param models: per round from 0, the planner's model file and the pursuers' (``None``
        in round 0)
    """
    import torch

    from sb3_robosoccer.agents.opponents import state_policy
    from sb3_robosoccer.evaluation.factory import make_policy
    from sb3_robosoccer.evaluation.runner import evaluate

    torch.set_num_threads(1)  # evaluation: one thread, as robosoccer eval
    domain = config.domain_config()
    seeds, problems = config.eval_seeds, config.eval_problems
    cache: dict[tuple[str, str | None], pd.DataFrame] = {}

    def run(policy: str, opponents: str | None) -> pd.DataFrame:
        if (policy, opponents) not in cache:
            kind = "baseline" if policy == "straight_line" else "model"
            path = None if policy in ("straight_line", "default") else policy  # None: the embedded model
            team_policy, domain_config, _ = make_policy(kind, path, domain)
            learned = None if opponents is None else state_policy(opponents, domain, "opponents")
            cache[(policy, opponents)] = evaluate(
                team_policy, domain_config, seeds, problems, opponents=learned
            )
        return cache[(policy, opponents)]

    frames = []
    for r, (planner, pursuers) in enumerate(models):
        policies = {"planner": planner, "straight_line": "straight_line"}
        if r > 0:
            policies = {
                "planner": planner,
                "planner_before": models[r - 1][0],
                "straight_line": "straight_line",
            }
        for name, policy in policies.items():
            for opponents in ("straight", "learned") if r > 0 else ("straight",):
                episodes = run(policy, pursuers if opponents == "learned" else None)
                frames.append(episodes.assign(round=r, policy=name, opponents=opponents))
        say(f"round {r}: evaluated")
    episodes = pd.concat(frames, ignore_index=True)
    front = ["round", "policy", "opponents"]
    return episodes[front + [c for c in episodes.columns if c not in front]]


def rounds_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """``rounds.csv`` from ``episodes.csv`` (module docstring)."""
    from sb3_robosoccer.evaluation.results import (
        describe,
        metric_intervals,
        paired_differences,
        paired_interval,
    )

    nan = float("nan")
    rows = []
    for (r, policy, opponents), group in episodes.groupby(["round", "policy", "opponents"], sort=False):
        row: dict[str, Any] = {"round": r, "policy": policy, "opponents": opponents, "n": len(group)}
        row |= metric_intervals(group, _METRICS)
        this_round = episodes[episodes["round"] == r]
        diff = dict.fromkeys(("score_minus_straight_line", "diff_ci95_low", "diff_ci95_high"), nan)
        if policy != "straight_line":
            diff = paired_interval(this_round[this_round.opponents == opponents], policy, "straight_line")
        loss = dict.fromkeys(("mean", "ci95_low", "ci95_high"), nan)
        if opponents == "learned":  # the same policy against both opponents, paired per problem
            mine = this_round[this_round.policy == policy]
            loss = describe(
                paired_differences(mine.assign(policy=mine.opponents), "straight", "learned").score
            )
        row |= diff
        row |= {
            "loss_to_learned": loss["mean"],
            "loss_ci95_low": loss["ci95_low"],
            "loss_ci95_high": loss["ci95_high"],
        }
        rows.append(row)
    return pd.DataFrame(rows)
