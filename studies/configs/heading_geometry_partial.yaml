# configs/train/heading_geometry.yaml with agile_partial (agile seen within a sensing radius,
# with noise and dropout) among the training domains: the student learns from the greedy
# planner's labels (the true state) what it sees under partial observation.
algorithm: dagger
domains: {agile: 2, agile_partial: 1, dynamic: 1, large: 1}
domain_overrides:
  observation: {mode: entities}
  reward: {mode: score}
n_envs: 256
training_steps: 40
max_wall_time_s: 4500
seed: 1
checkpoint_every: 5
log_interval: 1
torch_threads: 1
policy: HeadingChoicePolicy
hyperparams:
  n_steps: 100
  batch_size: 1024
  gradient_steps: 2000
  buffer_size: 1100000
  beta_start: 1.0
  beta_decay: 0.5
  learning_rate: 0.001
  expert: greedy
policy_kwargs:
  headings: 16
  net_arch: [48, 48]
  own_arch: [64]
  pooling: maxsum
  clearance: true
  progress: true
