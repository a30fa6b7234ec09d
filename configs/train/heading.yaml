# The one-step greedy planner distilled into a heading policy (sb3_robosoccer.dagger):
# the greedy expert (planners/greedy.py: the best of the straight line and 16 headings
# after one step of the true world) labels the controlled agent of every world; the
# HeadingChoicePolicy, a per-entity scorer of the same 17 moves over every entity
# (entities mode, padded to the largest domain's 22 slots), is fitted by cross-entropy
# to the aggregated labels while it drives more and more of the 256 worlds
# (beta = 0.5 ** update). Trained on agile, dynamic and large; crowd and agile_partial
# are held out (more entities than it saw, partial sensing).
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
  net_arch: [64, 64]
  own_arch: [64]
