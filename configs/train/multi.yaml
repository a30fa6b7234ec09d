# One policy across the paper's and the beyond-paper domains: 1024 worlds split among
# them by weight (sb3_robosoccer.envs.multi_vec_env), one observation layout (the
# entities mode, padded to the largest domain's 44 entities) and one network, a
# DeepSets features extractor, PPO on the score-aligned reward.
algorithm: ppo
domains: {simple: 1, dynamic: 1, large: 1, agile: 2, crowd: 1}
domain_overrides:
  observation: {mode: entities}
  reward: {mode: score}
n_envs: 1024
training_steps: 300
seed: 10
checkpoint_every: 10
log_interval: 1
torch_threads: 1
policy: MlpPolicy
hyperparams:
  n_steps: 64
  batch_size: 8192
  n_epochs: 4
  learning_rate: 0.0003
  gamma: 0.99
  ent_coef: 0.0
policy_kwargs:
  features_extractor_class: deepsets
  features_extractor_kwargs: {features_dim: 128, embed_dim: 32, hidden: 32}
  net_arch: [128]
