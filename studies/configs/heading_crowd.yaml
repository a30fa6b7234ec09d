# configs/train/heading.yaml with crowd among the training domains, every domain seen
# through its 22 closest entities (the slots the agile/dynamic/large run pads to).
algorithm: dagger
domains: {agile: 2, dynamic: 1, large: 1, crowd: 1}
domain_overrides:
  observation: {mode: entities, max_entities: 22}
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
  net_arch: [64, 64]
  own_arch: [64]
