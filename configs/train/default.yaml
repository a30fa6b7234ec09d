# The setting that learns (results/quality/README.md has the experiments behind it):
# BatchMeanREINFORCE in branch mode with radial action handling, advantages
# normalized per state across the K samples, egocentric (relative) observations, and
# 16 worlds x 200 decisions per update (300 updates, about a minute on one core).
# With those, the learning rate can be the paper's order of magnitude (1e-2).
algorithm: batch_mean_reinforce
domain: simple
domain_overrides:
  observation: {mode: relative}
n_envs: 16
training_steps: 300
seed: 10
checkpoint_every: 50
log_interval: 10
policy: MlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8
  n_steps: 200
  gamma: 0.99
  learning_rate: 0.01
  normalize_advantage: true
  action_clipping: radial
policy_kwargs:
  optimizer_class: adam
  optimizer_kwargs: {weight_decay: 0.0001}
