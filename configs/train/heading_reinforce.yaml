# The heading policy trained from reward alone by the paper's learner: every one of its
# 17 moves (the straight line and 16 headings) is scored from the same state over h = 4
# steps (the move held 2 steps, then the straight line), and the advantage of a move is
# its return minus the mean over the 17 (normalised per state). The policy is fitted to
# softmax(A / 0.2) (move_weights: softmax; docs/learners.md says why not the policy
# gradient itself), 2 passes of 1024-state minibatches over the 16,384 states of each
# update (2,048 worlds, 8 steps): fresh states rather than more passes over the same
# ones. No expert labels, no DAgger initialisation, no shield: collisions are in the
# reward (reward.mode score, 3 points a step in contact: a collision costs what three
# step lengths of progress do; progress measured along the route left). The network is
# the embedded model's inputs with wider per-entity layers (128 x 128): every move's
# predicted one-step gap to each entity (clearance) and its progress to the target
# (progress) are inputs, the per-entity scores pooled by max and by sum. It trains on
# crowd too. docs/findings.md, "Learning from reward alone", has the measurements behind
# each choice. 341 updates, about 30 minutes of training on a 2-core machine (1,802 s
# beside another training on the other core): the updates its first run made in the
# 30 minutes it was allowed, now fixed, so that the weights do not depend on the host.
# The embedded model is this config's model (scripts/make_default_model.py).
algorithm: batch_mean_reinforce
domains: {agile: 2, crowd: 1, dynamic: 1, large: 1}
domain_overrides:
  observation: {mode: entities}
  reward: {mode: score, collision_penalty: 3, progress: route}
n_envs: 2048
training_steps: 341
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
  n_epochs: 2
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
  net_arch: [128, 128]
  own_arch: [64]
  pooling: maxsum
  clearance: true
  progress: true
