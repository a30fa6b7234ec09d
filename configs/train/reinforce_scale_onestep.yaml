# The default recipe's learner (BatchMeanREINFORCE, K = 8 one-step candidates, radial
# clipping, per-state normalized advantages) on 1024 agile worlds: the throughput of the
# branch learner at scale when the candidates are scored over one step
# (robosoccer bench --sections training); reinforce_scale.yaml scores them over four.
# One-step candidates are scored at about the cost of one world step
# (sb3_robosoccer.sim.world.score_first_agent); torch on two threads for the update.
algorithm: batch_mean_reinforce
domain: agile
domain_overrides:
  observation: {mode: relative}
n_envs: 1024
training_steps: 200
seed: 10
checkpoint_every: 50
log_interval: 10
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
