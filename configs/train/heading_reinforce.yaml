# The heading policy trained from reward alone by the paper's learner: every one of its
# 17 moves (the straight line and 16 headings) is scored from the same state over h = 4
# steps (the move held 2 steps, then the straight line), and the advantage of a move is
# its return minus the mean over the 17 (normalised per state). The policy is fitted to
# softmax(A / 0.2) (move_weights: softmax; docs/learners.md says why not the policy
# gradient itself), 8 passes of 1024-state minibatches per update. No expert labels, no
# DAgger initialisation, no shield: collisions are in the reward (reward.mode score, 3
# points a step in contact: a collision costs what three step lengths of progress do).
# The network is the embedded model's: every move's predicted one-step gap to each entity
# (clearance) and its progress to the target (progress) are inputs, the per-entity
# scores pooled by max and by sum. It trains on crowd too. docs/findings.md, "Learning
# from reward alone", has the measurements behind each choice. Stops after 30 minutes of
# training (max_wall_time_s) if the updates are not done (about 730 of the 1,000).
algorithm: batch_mean_reinforce
domains: {agile: 2, crowd: 1, dynamic: 1, large: 1}
domain_overrides:
  observation: {mode: entities}
  reward: {mode: score, collision_penalty: 3}
n_envs: 512
training_steps: 1000
max_wall_time_s: 1800
seed: 1
checkpoint_every: 50
log_interval: 10
torch_threads: 1
policy: HeadingChoicePolicy
hyperparams:
  advantage: branch
  move_candidates: all
  move_weights: softmax
  move_temperature: 0.2
  n_epochs: 8
  batch_size: 1024
  n_steps: 8
  branch_horizon: 4
  branch_continuation: baseline
  branch_hold: 2
  gamma: 0.95
  learning_rate: 0.001
  normalize_advantage: true
policy_kwargs:
  headings: 16
  net_arch: [48, 48]
  own_arch: [64]
  pooling: maxsum
  clearance: true
  progress: true
