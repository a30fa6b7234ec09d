"""Training runs from YAML configs: validated configs, model building, checkpoints, resume.

One module per concern: :mod:`~sb3_robosoccer.training.config` (the config schema, its
reading, ``--set`` overrides and validation, the ``lin_X`` schedules),
:mod:`~sb3_robosoccer.training.build` (the VecEnv and the model of a run),
:mod:`~sb3_robosoccer.training.checkpoints` (checkpoints, resume and ``progress.csv``) and
:mod:`~sb3_robosoccer.training.run` (:func:`train`, which ties them together).
"""

from sb3_robosoccer.training.build import build_env, build_model
from sb3_robosoccer.training.checkpoints import list_checkpoints
from sb3_robosoccer.training.config import (
    ALGORITHMS,
    LinearDecay,
    TrainConfig,
    builtin_train_config,
    builtin_train_configs,
    load_train_config,
)
from sb3_robosoccer.training.run import TrainingInterrupted, TrainResult, train

__all__ = [
    "ALGORITHMS",
    "LinearDecay",
    "TrainConfig",
    "TrainResult",
    "TrainingInterrupted",
    "build_env",
    "build_model",
    "builtin_train_config",
    "builtin_train_configs",
    "list_checkpoints",
    "load_train_config",
    "train",
]
