# The branch learner on the MPC reference's own objective: every one of the K = 8
# candidates is held for 5 steps and then the straight line, scored over 20 steps with
# the score-aligned reward (10 per target, -1 per step in collision, +1 per step length
# of progress) discounted by 0.97, as MPCPolicy's held headings are
# (candidates, horizon 20, hold 5, gamma 0.97). results/quality/README.md has the results.
algorithm: batch_mean_reinforce
domain: agile
domain_overrides:
  observation: {mode: relative}
  reward: {mode: score}
n_envs: 16
training_steps: 300
seed: 1
checkpoint_every: 50
log_interval: 10
torch_threads: 1
policy: MlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8
  n_steps: 200
  gamma: 0.97
  learning_rate: 0.01
  normalize_advantage: true
  action_clipping: radial
  branch_horizon: 20
  branch_hold: 5
  branch_continuation: baseline
policy_kwargs:
  optimizer_class: adam
  optimizer_kwargs: {weight_decay: 0.0001}
