# Team training: every agent of every world learns at once through the team VecEnv
# (make_team_vec_env: 16 worlds x 3 agents = 48 slots, one shared policy), each beside
# teammates that run the same policy. Otherwise the setting that learns (default.yaml):
# BatchMeanREINFORCE in branch mode, radial actions, advantages normalized per state,
# relative observations. A slot's K candidates are scored with its teammates' actions
# fixed as they will be played. 100 updates of 48 slots x 200 decisions (a few minutes
# on one core). `--set team=false --set n_envs=48` is the single-agent counterpart with
# the same samples per update (agent 0 learns, teammates on the baseline).
algorithm: batch_mean_reinforce
domain: dynamic
domain_overrides:
  observation: {mode: relative}
team: true
n_envs: 16
training_steps: 100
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
