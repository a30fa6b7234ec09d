"""Loading models: any model file this project trains, and the embedded default model.

The embedded default model makes evaluation work out of the box, with no ``--model``.

``sb3_robosoccer/data/default_model.zip`` is a :class:`~sb3_robosoccer.dagger.DAgger`
model (a :class:`~sb3_robosoccer.policies.HeadingChoicePolicy`) trained by the project's
own ``robosoccer train --config heading --seed 1``; ``default_model.json`` beside it
records the exact command, the package version, the algorithm and policy, the
observation settings and the file's sha256. ``scripts/make_default_model.py``
regenerates both; rerun it whenever the observation or the algorithm changes (a test
checks that the model still fits the current observation space).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from importlib import resources
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_robosoccer.dagger import DAgger
from sb3_robosoccer.reinforce import BatchMeanREINFORCE

__all__ = [
    "ROLLOUT_STATE",
    "ModelFileError",
    "default_model_info",
    "default_model_path",
    "file_sha256",
    "load_default_model",
    "load_model",
    "load_vecnormalize",
    "portable_name",
    "vecnormalize_beside",
]

#: How episodes.csv names the embedded model: the same on every machine.
EMBEDDED_MODEL_NAME = "sb3_robosoccer:data/default_model.zip"

#: A trained model's attributes that only resuming its run reads (the last rollout's
#: observations: 2,048 worlds' are 6 MB): ``model.save(path, exclude=ROLLOUT_STATE)``
#: keeps a model file to what acting and fine-tuning need.
ROLLOUT_STATE = ("_last_obs", "_last_episode_starts", "_last_original_obs")


class ModelFileError(ValueError):
    """A model file is missing, unreadable or not a model of a known algorithm."""


def file_sha256(path: str | Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _algorithm_of(path: Path) -> type[BaseAlgorithm]:
    """Tell the algorithm from the hyperparameters stored in the zip's ``data`` entry."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{path}: not a Stable-Baselines3 model file ({exc})") from None
    if "n_action_samples" in data:
        return BatchMeanREINFORCE
    if "beta_decay" in data:
        return DAgger
    policy = data.get("policy_class") if isinstance(data.get("policy_class"), dict) else {}
    module = str(policy.get("__module__", ""))
    if "clip_range" in data and module.startswith("sb3_contrib") and "recurrent" in module:
        raise ModelFileError(
            f"{path}: a RecurrentPPO model (sb3-contrib): its LSTM state is not carried here, "
            "so it is not supported; evaluate a PPO, BatchMeanREINFORCE or DAgger model"
        )
    ours = module.startswith("sb3_robosoccer.")
    if "clip_range" in data and module and not ours and not module.startswith("stable_baselines3."):
        raise ModelFileError(
            f"{path}: a PPO-like model whose policy comes from {module!r}: not supported "
            "(PPO with Stable-Baselines3's own policies, or BatchMeanREINFORCE)"
        )
    if "clip_range" in data:
        return PPO
    raise ModelFileError(
        f"{path}: a model of an algorithm this project does not run (not BatchMeanREINFORCE, PPO or DAgger)"
    )


def load_model(path: str | Path, device: str = "cpu") -> BaseAlgorithm:
    """Load a BatchMeanREINFORCE or PPO model file, telling which it is from the file.

    :raises ModelFileError: the file is missing, corrupt, or of another algorithm
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such model file")
    algorithm = _algorithm_of(path)
    try:
        return algorithm.load(path, device=device)
    except Exception as exc:  # a damaged archive fails in many ways inside SB3 and torch
        raise ModelFileError(f"{path}: cannot load the {algorithm.__name__} model: {exc}") from None


def _data(name: str) -> Path:
    return Path(str(resources.files("sb3_robosoccer").joinpath("data", name)))


def default_model_path() -> Path:
    """Where the embedded model's zip file is."""
    return _data("default_model.zip")


def default_model_info() -> dict[str, Any]:
    """How the embedded model was made: command, version, observation settings, sha256."""
    return json.loads(_data("default_model.json").read_text(encoding="utf-8"))


def load_default_model(device: str = "cpu") -> BaseAlgorithm:
    """The embedded model, through SB3's ordinary ``load`` of its algorithm
    (:func:`load_model`; ``default_model.json`` names it)."""
    return load_model(default_model_path(), device=device)


def portable_name(path: str | Path | None) -> str:
    """A model file's name for a results table, the same on every machine that has it.

    The embedded model (``None``, or its own path) is :data:`EMBEDDED_MODEL_NAME`, not
    its place in site-packages; another file is its path relative to the current folder
    when it lies below it, else the path as given. The sha256 identifies the file.
    """
    if path is None:
        return EMBEDDED_MODEL_NAME
    path = Path(path)
    try:
        if path.resolve() == default_model_path().resolve():
            return EMBEDDED_MODEL_NAME
    except OSError:
        pass
    if path.is_absolute():
        try:
            return path.relative_to(Path.cwd()).as_posix()
        except ValueError:
            return path.as_posix()
    return path.as_posix()


def vecnormalize_beside(model_path: str | Path) -> Path | None:
    """The ``vecnormalize.pkl`` saved with a model, if there is one.

    Looked for beside the model, and where rl-zoo3 puts it: for
    ``logs/ppo/RoboSoccer-v0_1/RoboSoccer-v0.zip``, in ``.../RoboSoccer-v0/``.
    """
    path = Path(model_path)
    for candidate in (path.parent / "vecnormalize.pkl", path.parent / path.stem / "vecnormalize.pkl"):
        if candidate.is_file():
            return candidate
    return None


def load_vecnormalize(path: str | Path, config: Any) -> Any:
    """SB3's ``VecNormalize`` statistics from a file, checked against a domain's observations.

    Only its ``normalize_obs`` is used (no statistics are updated).

    :param config: the :class:`~sb3_robosoccer.sim.domains.DomainConfig` whose observations
        will be normalized
    :raises ModelFileError: the file is missing, not a ``VecNormalize`` file, or made for
        other observations
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_robosoccer.envs.vec_env import RoboSoccerVecEnv

    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"{path}: no such VecNormalize file")
    try:
        stats = VecNormalize.load(str(path), RoboSoccerVecEnv(config, n_envs=1))
    except Exception as exc:  # unpickling a foreign file fails in many ways
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelFileError(
            f"{path}: not VecNormalize statistics for these observations ({first})"
        ) from None
    if not isinstance(stats, VecNormalize):  # pragma: no cover - load() returns its class
        raise ModelFileError(f"{path}: not a VecNormalize file")
    return stats
