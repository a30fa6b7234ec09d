# One MLP policy across the paper's and the beyond-paper domains: PPO on 1024 worlds
# split among them by weight (sb3_robosoccer.envs.multi_vec_env), the egocentric
# relative observation of the 10 closest entities, the score-aligned reward.
algorithm: ppo
domains: {simple: 1, dynamic: 1, large: 1, agile: 2, crowd: 1}
domain_overrides:
  observation: {mode: relative, n_closest: 10}
  reward: {mode: score}
n_envs: 1024
training_steps: 300
seed: 10
checkpoint_every: 25
log_interval: 5
torch_threads: 1
policy: MlpPolicy
hyperparams:
  n_steps: 64
  batch_size: 8192
  n_epochs: 4
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
policy_kwargs:
  net_arch: [128, 128]
