"""A run's checkpoints and logs, and resuming from them: a checkpoint saves the model and
what else a bit-exact resume needs (RNG states, the environment, the step count); the
logger appends to ``progress.csv`` and counts on from the resumed step, and the rows
logged after the last checkpoint are dropped before a resume logs them again.
"""

from __future__ import annotations

import csv
import random
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import CSVOutputFormat, Logger, make_output_format
from stable_baselines3.common.vec_env import VecEnv

from sb3_robosoccer.common.config import ConfigError
from sb3_robosoccer.common.fileio import atomic_path
from sb3_robosoccer.training.build import build_env
from sb3_robosoccer.training.config import TrainConfig

__all__ = [
    "checkpoint_name",
    "env_restore",
    "env_snapshot",
    "list_checkpoints",
    "load_checkpoint",
    "run_logger",
    "save_checkpoint",
    "trim_progress",
]


# -- checkpoints -------------------------------------------------------------------------------
_NOT_STATE = ("venv", "class_attributes")  # a VecEnvWrapper's link and its cached class members


def _env_layers(env: VecEnv) -> Iterator[VecEnv]:
    while True:
        yield env
        if not hasattr(env, "venv"):
            return
        env = env.venv


def env_snapshot(env: VecEnv) -> list[dict[str, Any]]:
    """The state of a VecEnv and its wrappers (the attributes of every layer)."""
    return [{k: v for k, v in vars(layer).items() if k not in _NOT_STATE} for layer in _env_layers(env)]


def env_restore(env: VecEnv, snapshot: list[dict[str, Any]]) -> None:
    """Put a snapshot back into a VecEnv built the same way (same wrappers)."""
    layers = list(_env_layers(env))
    if len(layers) != len(snapshot):
        raise ValueError("the environment does not have the checkpoint's wrappers")
    for layer, state in zip(layers, snapshot, strict=True):
        vars(layer).update(state)


def checkpoint_name(step: int) -> str:
    return f"step_{step:06d}"


def list_checkpoints(run_dir: Path) -> list[tuple[int, Path]]:
    """``(training step, model path)`` of every complete checkpoint, in order."""
    found = []
    for path in (run_dir / "checkpoints").glob("step_*.zip"):
        try:
            step = int(path.stem.split("_")[1])
        except (IndexError, ValueError):
            continue
        if path.with_suffix(".state.pkl").is_file():
            found.append((step, path))
    return sorted(found)


def save_checkpoint(model: BaseAlgorithm, run_dir: Path, step: int) -> Path:
    path = run_dir / "checkpoints" / f"{checkpoint_name(step)}.zip"
    extra = {
        "training_step": step,
        "torch_rng": th.get_rng_state(),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "generators": {k: v for k, v in vars(model).items() if isinstance(v, np.random.Generator)},
        "env": env_snapshot(model.get_env()),
        # What the model file leaves out and the algorithm needs to go on (DAgger's dataset).
        "algorithm": model.checkpoint_state() if hasattr(model, "checkpoint_state") else None,
    }
    with atomic_path(path.with_suffix(".state.pkl")) as tmp:
        tmp.write_bytes(cloudpickle.dumps(extra))
    with atomic_path(path) as tmp:
        model.save(tmp)
    return path


def load_checkpoint(config: TrainConfig, path: Path) -> tuple[BaseAlgorithm, int]:
    try:
        extra = cloudpickle.loads(path.with_suffix(".state.pkl").read_bytes())
        env = build_env(config)
        env_restore(env, extra["env"])
        model = config.algorithm_class.load(path, env=env, device=config.device, force_reset=False)
    except Exception as exc:  # a truncated or foreign file: say which
        raise ConfigError(f"{path}: cannot resume from this checkpoint: {exc}") from None
    # load() reseeds everything with the run's seed (the env's next reset included): put
    # back the states of the moment.
    env_restore(model.get_env(), extra["env"])
    th.set_rng_state(extra["torch_rng"])
    np.random.set_state(extra["numpy_rng"])
    random.setstate(extra["python_rng"])
    for name, generator in extra["generators"].items():
        setattr(model, name, generator)
    if extra.get("algorithm") is not None:
        model.restore_checkpoint_state(extra["algorithm"])
    return model, int(extra["training_step"])


# -- logging and progress ---------------------------------------------------------------------
class _AppendingCSV(CSVOutputFormat):
    """SB3's CSV writer, but appending to an existing ``progress.csv`` (for resumes)."""

    def __init__(self, filename: str) -> None:
        path = Path(filename)
        header = path.read_text(encoding="utf-8").splitlines()[:1] if path.exists() else []
        # r+ so that SB3's header rewrite (seek(0), write) overwrites in place, as with w+.
        self.file = open(filename, "r+t" if header else "w+t", encoding="utf-8")  # noqa: SIM115
        self.file.seek(0, 2)
        self.keys = header[0].split(",") if header and header[0] else []
        self.separator = ","
        self.quotechar = '"'


class _RunLogger(Logger):
    """SB3's logger, counting ``time/iterations`` from the training step a run resumed at
    (``learn()`` counts its own iterations from 1)."""

    iteration_offset = 0

    def record(self, key: str, value: Any, exclude: str | tuple[str, ...] | None = None) -> None:
        if key == "time/iterations":
            value = value + self.iteration_offset
        super().record(key, value, exclude)


def run_logger(run_dir: Path, verbose: bool, start: int = 0) -> Logger:
    formats = [_AppendingCSV(str(run_dir / "progress.csv")), make_output_format("tensorboard", str(run_dir))]
    if verbose:
        formats.append(make_output_format("stdout", str(run_dir)))
    logger = _RunLogger(str(run_dir), formats)
    logger.iteration_offset = start
    return logger


def trim_progress(path: Path, num_timesteps: int) -> None:
    """Drop the rows of ``progress.csv`` logged after a checkpoint (a run killed before
    its next one): the resumed run logs those updates again. A torn last line goes too."""
    if not path.is_file():
        return
    text = path.read_text(encoding="utf-8")
    lines = text.split("\n")
    tail = lines.pop()  # "" after a complete last line, else a torn one
    if not lines:
        return
    header = lines[0].split(",")
    if "time/total_timesteps" not in header:
        return
    column = header.index("time/total_timesteps")
    kept = [lines[0]]
    for line in lines[1:]:
        cells = next(csv.reader([line]), [])
        try:
            if float(cells[column]) > num_timesteps:
                continue
        except (IndexError, ValueError):
            pass  # a row without the count (SB3 leaves cells empty): keep it
        kept.append(line)
    if len(kept) == len(lines) and not tail:
        return
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(kept) + "\n", encoding="utf-8")
