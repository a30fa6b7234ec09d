"""Training runs from YAML configs: validated configs, model building, checkpoints, resume."""

from sb3_robosoccer.training.run import (
    ALGORITHMS,
    LinearDecay,
    TrainConfig,
    TrainingInterrupted,
    TrainResult,
    build_env,
    build_model,
    builtin_train_config,
    builtin_train_configs,
    list_checkpoints,
    load_train_config,
    train,
)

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
