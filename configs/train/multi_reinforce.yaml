# BatchMeanREINFORCE across the paper's and the beyond-paper domains: 256 worlds split
# among them by weight, 16 decisions each per update, K = 8 candidates per decision
# scored over 4 steps (multi-step branch returns, the candidate held), advantages
# normalized per state, the relative observation of the 10 closest entities.
algorithm: batch_mean_reinforce
domains: {simple: 1, dynamic: 1, large: 1, agile: 2, crowd: 1}
domain_overrides:
  observation: {mode: relative, n_closest: 10}
n_envs: 256
training_steps: 2000
seed: 10
checkpoint_every: 100
log_interval: 10
torch_threads: 1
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
