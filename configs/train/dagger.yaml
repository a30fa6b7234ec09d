# DAgger from the MPC reference (sb3_robosoccer.dagger): the MPC labels the controlled
# agent's action from the true world state while the policy, mixed with the MPC early on
# (beta = 0.5 ** update), drives 128 agile worlds; an MLP on the relative observations
# is fitted to the aggregated labels. results/quality/README.md ("Candidates for a new default
# model") has what it reaches: distilling the oracle from snapshots loses most of its gain.
algorithm: dagger
domain: agile
domain_overrides:
  observation: {mode: relative}
n_envs: 128
training_steps: 200
max_wall_time_s: 480
seed: 1
checkpoint_every: 50
log_interval: 5
torch_threads: 1
policy: MlpPolicy
hyperparams:
  n_steps: 50
  batch_size: 512
  gradient_steps: 200
  buffer_size: 500000
  beta_start: 1.0
  beta_decay: 0.5
  learning_rate: 0.001
policy_kwargs:
  net_arch: [256, 256]
