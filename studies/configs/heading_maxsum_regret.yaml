# configs/train/heading_maxsum.yaml with cost-sensitive imitation: the dataset keeps the
# greedy planner's one-step scores of all 17 moves, and the loss adds the expected regret
# of the policy's softmax (points lost against the best move, clipped at 3) to the
# cross-entropy, so that a missed turn into a collision costs more than a neighbour heading.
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
  regret_weight: 1.0
policy_kwargs:
  headings: 16
  net_arch: [64, 64]
  own_arch: [64]
  pooling: maxsum
