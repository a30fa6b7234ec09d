# The paper's protocol, taken literally (SPEC.md, "Learning"): BatchMeanREINFORCE on
# the simple domain, N = 10 paper features, K = 8 actions per state, one Adam step
# (lr 8e-3, weight decay 1e-4) per decision of one world, 4000 training steps,
# samples clipped per component to the action box.
# SPEC.md records that this setting does not learn in this world; it is kept for
# reproduction. configs/train/default.yaml is the setting that does.
algorithm: batch_mean_reinforce
domain: simple
n_envs: 1
training_steps: 4000        # gradient updates; total_timesteps = 4000 * n_steps * n_envs
seed: 10
checkpoint_every: 500
log_interval: 100
policy: MlpPolicy
hyperparams:
  advantage: branch
  n_action_samples: 8       # K
  n_steps: 1                # one update per decision
  gamma: 0.99
  learning_rate: 0.008
  normalize_advantage: false
  action_clipping: component
policy_kwargs:
  optimizer_class: adam
  optimizer_kwargs: {weight_decay: 0.0001}
