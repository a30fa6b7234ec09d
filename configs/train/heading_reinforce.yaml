# The heading policy trained from reward alone by the paper's learner: every one of its
# 17 moves (the straight line and 16 headings) is scored from the same state over h = 4
# steps (the move held, then the straight line), and the advantage of a move is its
# return minus the mean over the 17 (normalised per state). No expert labels, no DAgger
# initialisation, no shield: collisions are in the reward (reward.mode score).
algorithm: batch_mean_reinforce
domains: {agile: 2, dynamic: 1, large: 1}
domain_overrides:
  observation: {mode: entities}
  reward: {mode: score}
n_envs: 256
training_steps: 300
seed: 1
checkpoint_every: 50
log_interval: 10
torch_threads: 1
policy: HeadingChoicePolicy
hyperparams:
  advantage: branch
  move_candidates: all
  n_steps: 8
  branch_horizon: 4
  branch_continuation: baseline
  branch_hold: 2
  gamma: 0.95
  learning_rate: 0.001
  normalize_advantage: true
policy_kwargs:
  headings: 16
  net_arch: [64, 64]
  own_arch: [64]
