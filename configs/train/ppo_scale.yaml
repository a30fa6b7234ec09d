# SB3's PPO at scale: 1024 worlds of the batched world (its kernels on every core from
# 128 worlds on), one rollout of 32 steps each (32,768 env steps) per training step, two
# epochs of minibatches of 8,192. The score-aligned reward and egocentric observations.
# Torch on two threads: the rollouts (numba) and the updates (torch) alternate, so both
# use both cores. robosoccer bench --sections training measures its env-steps/s
# (docs/performance.md).
algorithm: ppo
domain: agile
domain_overrides:
  observation: {mode: relative}
  reward: {mode: score}
n_envs: 1024
training_steps: 100
seed: 10
checkpoint_every: 25
log_interval: 5
torch_threads: 2
policy: MlpPolicy
hyperparams:
  n_steps: 32
  batch_size: 8192
  n_epochs: 2
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
