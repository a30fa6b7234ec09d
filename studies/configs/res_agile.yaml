algorithm: batch_mean_reinforce
domain: agile
domain_overrides:
  observation: {mode: relative}
  reward: {mode: score}
n_envs: 64
training_steps: 100000
max_wall_time_s: 420
seed: 1
checkpoint_every: 1000
log_interval: 10
torch_threads: 1
policy: ResidualMlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8
  n_steps: 25
  gamma: 0.97
  learning_rate: 0.001
  normalize_advantage: true
  action_clipping: radial
  branch_horizon: 10
  branch_continuation: baseline
policy_kwargs:
  net_arch: {pi: [64, 64], vf: []}
  log_std_init: -0.5
