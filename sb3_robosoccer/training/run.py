"""The training run (:func:`train`, ``robosoccer train``): a validated config in, a run folder
out. It ties together the config (:mod:`~sb3_robosoccer.training.config`), what it builds
(:mod:`~sb3_robosoccer.training.build`) and the checkpoints and logs
(:mod:`~sb3_robosoccer.training.checkpoints`).

A run folder holds::

    config.yaml          the resolved config (every default filled in, the domain inline)
    model.zip            the final model (SB3 ``save``; load with the algorithm's ``load``)
    checkpoints/step_000500.zip         the model after 500 training steps
    checkpoints/step_000500.state.pkl   what else a bit-exact resume needs (RNG states,
                                        the environment, the step count)
    progress.csv         SB3's CSV log; events.out.tfevents.*: TensorBoard
    manifest.json        the command, its arguments and its files (``"complete"`` once
                         model.zip is written); the run holds ``.robosoccer.lock``
                         while it trains (:mod:`sb3_robosoccer.common.outputs`)

A *training step* is one iteration of the on-policy loop: one rollout, then its update.
For BatchMeanREINFORCE in branch mode that is one gradient update from ``n_steps``
decisions of each of the ``n_envs`` worlds (the paper: ``n_steps = 1``, one Adam step per
decision); for PPO one rollout of ``n_steps x n_envs`` env steps and its epochs. So
``total_timesteps = training_steps * n_steps * n_envs`` (times the agents of a world with
``team: true``, where every agent of every world is one of the learner's envs); in
BatchMeanREINFORCE's episode
mode, where a training step is K whole episodes, the run stops after ``training_steps``
updates.

Every file is written atomically; an interrupted run (Ctrl-C) finishes the training step
in progress, writes a checkpoint and raises :class:`TrainingInterrupted`, and
:func:`train` with ``resume=True`` continues from the last checkpoint to the same
weights as an uninterrupted run with the same seed.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from sb3_robosoccer.common.config import ConfigError, read_yaml
from sb3_robosoccer.common.fileio import atomic_path, check_folder
from sb3_robosoccer.common.outputs import MANIFEST, OutputFolder, sigint_handled_by
from sb3_robosoccer.training.build import build_env, build_model
from sb3_robosoccer.training.checkpoints import (
    checkpoint_name,
    list_checkpoints,
    load_checkpoint,
    run_logger,
    save_checkpoint,
    trim_progress,
)
from sb3_robosoccer.training.config import TrainConfig, parse_train_config

__all__ = ["RUN_FILES", "TrainResult", "TrainingInterrupted", "train"]


class TrainingInterrupted(Exception):
    """Training stopped on request (Ctrl-C); ``checkpoint`` is where it was saved."""

    def __init__(self, checkpoint: Path) -> None:
        super().__init__(f"interrupted: checkpoint saved to {checkpoint}")
        self.checkpoint = checkpoint


class _EndOfRun(Exception):
    """Raised at a training-step boundary to end ``learn()`` there (target or time reached)."""


class _RunCallback(BaseCallback):
    """Counts training steps; checkpoints; stops at the target or on Ctrl-C; reports progress."""

    def __init__(
        self,
        run_dir: Path,
        start: int,
        target: int,
        every: int,
        progress: Callable[[int, int, dict[str, float]], None] | None,
    ) -> None:
        super().__init__()
        self.run_dir, self.step, self.target, self.every = run_dir, start, target, every
        self.progress = progress
        self.deadline = float("inf")
        self.stop_requested = False
        self._first = True
        self.last_checkpoint: Path | None = None

    def _on_rollout_start(self) -> None:
        # A rollout starts after the previous training step's update: a clean boundary.
        if self._first:
            self._first = False
        else:
            self.step += 1
            if self.step % self.every == 0 or self.step >= self.target:
                self.last_checkpoint = save_checkpoint(self.model, self.run_dir, self.step)
            if self.progress is not None:
                self.progress(self.step, self.target, self._stats())
        out_of_time = time.perf_counter() > self.deadline
        if self.step >= self.target or out_of_time or self.stop_requested:
            if self.last_checkpoint is None or self.last_checkpoint.stem != checkpoint_name(self.step):
                self.last_checkpoint = save_checkpoint(self.model, self.run_dir, self.step)
            if self.stop_requested and self.step < self.target and not out_of_time:
                raise TrainingInterrupted(self.last_checkpoint)
            self.target = self.step
            raise _EndOfRun

    def _on_step(self) -> bool:
        return True

    def _stats(self) -> dict[str, float]:
        buf = self.model.ep_info_buffer
        if buf:
            return {"ep_rew_mean": float(np.mean([e["r"] for e in buf]))}
        return {}


@contextmanager
def _sigint_requests_stop(callback: _RunCallback) -> Iterator[None]:
    """The first Ctrl-C asks for a clean stop; a second one interrupts at once."""

    def handler(signum: int, frame: Any) -> None:
        if callback.stop_requested:
            raise KeyboardInterrupt
        callback.stop_requested = True

    with sigint_handled_by(handler):
        yield


# -- the run -----------------------------------------------------------------------------------
@dataclass
class TrainResult:
    """What a finished run produced."""

    run_dir: Path
    model_path: Path
    training_steps: int
    num_timesteps: int
    wall_time_s: float


#: What a run folder holds (the module docstring); anything else is someone else's.
RUN_FILES = ("config.yaml", "model.zip", "checkpoints", "progress.csv")


def _foreign_files(run_dir: Path) -> list[str]:
    """Names in ``run_dir`` that a training run does not write (results, say), sorted."""
    if not run_dir.is_dir():
        return []
    return sorted(
        p.name
        for p in run_dir.iterdir()
        if p.name not in (*RUN_FILES, MANIFEST) and not p.name.startswith(("events.out.tfevents.", "."))
    )


def _log_last_step(model: BaseAlgorithm, step: int) -> None:
    """Write what the last update logged, whatever ``log_interval``: SB3 dumps before an
    update, so a run's last update (a whole short run) would never reach the logs."""
    if getattr(model.logger, "name_to_value", None) and getattr(model, "ep_info_buffer", None) is not None:
        model.dump_logs(step - getattr(model.logger, "iteration_offset", 0))


def _write_yaml(path: Path, data: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def train(
    config: TrainConfig | None,
    run_dir: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[int, int, dict[str, float]], None] | None = None,
    verbose: bool = False,
    manifest_args: Mapping[str, Any] | None = None,
    say: Callable[[str], None] | None = None,
) -> TrainResult:
    """Train one run into ``run_dir``, holding its lock (:mod:`sb3_robosoccer.common.outputs`).

    :param config: the run's config; with ``resume`` it may be ``None`` (read from
        ``run_dir/config.yaml``)
    :param resume: continue from the last checkpoint of ``run_dir``
    :param force: start over in a folder that already holds a finished run
    :param progress: called after every training step with (step, target, stats)
    :param verbose: also log to stdout (SB3's table)
    :param manifest_args: the arguments the run's manifest records (default: ``resume``, ``force``)
    :param say: called with a line for the user (what ``force`` removed)
    :raises ConfigError: a bad config, a finished run or a folder holding other files (results)
        without ``force``, nothing to resume
    :raises NotAFolderError: ``run_dir`` or a folder above it is a file
    :raises FolderBusyError: another command is writing ``run_dir``
    :raises TrainingInterrupted: Ctrl-C; a checkpoint was written
    """
    run_dir = check_folder(run_dir)
    args = {"resume": resume, "force": force} if manifest_args is None else manifest_args
    with OutputFolder(
        run_dir, "train", args, in_place=RUN_FILES, force=force and not resume, say=say
    ) as folder:
        return _train(folder, config, run_dir, resume, force, progress, verbose)


def _train(
    folder: OutputFolder,
    config: TrainConfig | None,
    run_dir: Path,
    resume: bool,
    force: bool,
    progress: Callable[[int, int, dict[str, float]], None] | None,
    verbose: bool,
) -> TrainResult:
    # Before any model is built: torch's orthogonal init (a QR) differs with the thread
    # count, so the same seed gives the same weights only with the same threads.
    config_threads = config.torch_threads if config is not None else None
    if config_threads is not None:
        th.set_num_threads(config_threads)
    if resume:
        if not (run_dir / "config.yaml").is_file():
            raise ConfigError(f"{run_dir}: nothing to resume: no config.yaml")
        config = parse_train_config(read_yaml(run_dir / "config.yaml"), str(run_dir / "config.yaml"))
        checkpoints = list_checkpoints(run_dir)
        if not checkpoints:
            raise ConfigError(f"{run_dir}: nothing to resume: no checkpoint")
        model, start = load_checkpoint(config, checkpoints[-1][1])
        # A run killed after a checkpoint logged updates that the resumed run logs again.
        trim_progress(run_dir / "progress.csv", int(model.num_timesteps))
        folder.start()
    else:
        assert config is not None
        if (run_dir / "model.zip").exists() and not force:
            raise ConfigError(f"{run_dir}: holds a finished run (model.zip); pass --force to overwrite it")
        if list_checkpoints(run_dir) and not force:
            raise ConfigError(
                f"{run_dir}: holds an unfinished run; continue it with --resume {run_dir}, or pass --force"
            )
        foreign = _foreign_files(run_dir)
        if foreign and not force:
            raise ConfigError(
                f"{run_dir}: holds files that are not a training run's ({', '.join(foreign)}); "
                "choose another folder, or pass --force to write beside them"
            )
        # The model first: a config that cannot build one leaves the folder as it was.
        try:
            model = build_model(config, build_env(config))
        except ConfigError:
            raise
        except (TypeError, ValueError, AssertionError) as exc:  # SB3 checks its arguments so
            raise ConfigError(f"cannot build the {config.algorithm} model: {exc}") from None
        # Recorded in the saved model, so evaluation can rebuild the observations.
        model.robosoccer_observation = config.domain_config().observation_layout()
        folder.start()  # with force: the earlier set goes (a run's files, or another command's)
        if force:
            for old in run_dir.glob("events.out.tfevents.*"):
                old.unlink()
        resolved = config.resolved()
        if config.device == "auto":  # what it ran on, not what SB3 was asked to choose
            resolved["device"] = str(model.device)
        _write_yaml(run_dir / "config.yaml", resolved)
        start = 0
        save_checkpoint(model, run_dir, 0)  # the untrained policy: learning curves start here
    th.set_num_threads(config.torch_threads)  # (again: a resumed run reads its config above)
    model.set_logger(run_logger(run_dir, verbose, start))
    callback = _RunCallback(run_dir, start, config.training_steps, config.checkpoint_every, progress)
    remaining = (config.training_steps - start) * config.n_steps * config.n_slots
    if getattr(model, "advantage", "branch") == "episode":  # variable-length steps: the callback stops it
        remaining = (config.training_steps - start) * 10**9
    began = time.perf_counter()
    if config.max_wall_time_s is not None:
        callback.deadline = began + config.max_wall_time_s
    with _sigint_requests_stop(callback):
        if remaining > 0:
            try:
                model.learn(
                    remaining,
                    callback=callback,
                    log_interval=config.log_interval,
                    reset_num_timesteps=not resume,
                )
            except _EndOfRun:
                pass
            except TrainingInterrupted:
                _log_last_step(model, callback.step)
                model.logger.close()
                raise
    # learn() ends after the last update, before the next rollout: count it.
    if callback.step < callback.target:
        callback.step += 1
        callback.last_checkpoint = save_checkpoint(model, run_dir, callback.step)
        if progress is not None:
            progress(callback.step, config.training_steps, callback._stats())
    _log_last_step(model, callback.step)
    with atomic_path(run_dir / "model.zip") as tmp:
        model.save(tmp)
    model.logger.close()
    folder.commit(in_place=sorted(p.name for p in run_dir.glob("events.out.tfevents.*")))
    return TrainResult(
        run_dir, run_dir / "model.zip", callback.step, int(model.num_timesteps), time.perf_counter() - began
    )
