# BatchMeanREINFORCE at scale: 1024 worlds, 16 decisions each per update, K = 8
# candidates per decision scored over 4 steps (multi-step branch returns, the candidate
# held), advantages normalized per state. robosoccer bench --sections training measures
# its env-steps/s (docs/performance.md).
algorithm: batch_mean_reinforce
domain: agile
domain_overrides:
  observation: {mode: relative}
n_envs: 1024
training_steps: 200
seed: 10
checkpoint_every: 50
log_interval: 10
torch_threads: 2
policy: MlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8
  n_steps: 16
  branch_horizon: 4
  branch_continuation: hold
  gamma: 0.95
  learning_rate: 0.003
  normalize_advantage: true
  action_clipping: radial
policy_kwargs:
  optimizer_class: adam
  optimizer_kwargs: {weight_decay: 0.0001}
