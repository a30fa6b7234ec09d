algorithm: batch_mean_reinforce
domain: crowd
domain_overrides:
  observation: {mode: entities}
n_envs: 16
training_steps: 200
seed: 1
checkpoint_every: 100
log_interval: 10
torch_threads: 1
policy: ResidualMlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8
  n_steps: 200
  gamma: 0.99
  learning_rate: 0.003
  normalize_advantage: true
  action_clipping: radial
policy_kwargs:
  optimizer_class: adam
  optimizer_kwargs: {weight_decay: 0.0001}
  features_extractor_class: deepsets
  net_arch: {pi: [64], vf: []}
