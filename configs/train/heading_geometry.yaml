# The embedded model's recipe (since the sixth session of 2026-12-15): configs/train/heading.yaml
# with the one-step geometry of the greedy planner as inputs of the heading policy. Per
# entity, every move's predicted gap after one step (the entity moved by its observed
# velocity: clearance); for the agent, every move's change of the distance to its target
# (progress); the per-entity scores pooled by max and by sum (maxsum); phi 48 x 48, within
# the 20 us inference budget. DAgger from the greedy planner on agile, dynamic and large,
# 256 worlds, 40 updates; crowd and agile_partial are held out.
algorithm: dagger
domains: {agile: 2, dynamic: 1, large: 1}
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
