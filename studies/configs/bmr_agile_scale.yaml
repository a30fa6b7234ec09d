# The default recipe's branch learner (one-step candidates, K = 8, radial clipping,
# per-state normalized advantages, MlpPolicy 64x64 tanh) on 1024 agile worlds, 600
# updates of 16 decisions per world (9.8M env steps).
algorithm: batch_mean_reinforce
domain: agile
domain_overrides:
  observation: {mode: relative}
n_envs: 1024
training_steps: 600
seed: 1
checkpoint_every: 200
log_interval: 20
torch_threads: 2
policy: MlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8
  n_steps: 16
  gamma: 0.99
  learning_rate: 0.003
  normalize_advantage: true
  action_clipping: radial
policy_kwargs:
  optimizer_class: adam
  optimizer_kwargs: {weight_decay: 0.0001}
