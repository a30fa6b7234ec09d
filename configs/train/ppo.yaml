# SB3's PPO on the same env and domain (what users try first), on the native batched
# VecEnv. One training step is one rollout of n_steps x n_envs env steps and its
# epochs: 30 x 256 x 8 = 61,440 env steps. The paper's reward summed over an episode
# serves return-based learners poorly (SPEC.md); set domain_overrides.reward.mode=score
# to train on the score-aligned reward instead.
algorithm: ppo
domain: simple
n_envs: 8
training_steps: 30
seed: 10
checkpoint_every: 10
log_interval: 1
policy: MlpPolicy
hyperparams:
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: 0.0003
  gamma: 0.99
