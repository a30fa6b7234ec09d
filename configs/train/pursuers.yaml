# Opponents that learn: the agile domain's twelve opponents become a second team
# (obstacle_control: external) and learn to pursue (PPO, one shared policy, one slot per
# opponent: 32 worlds x 12 = 384 slots) while every agent runs the embedded default model
# (the learned planner). Their reward: +1 per step in contact with their agent, +0.1
# per own step length of distance closed (reward.pursuit_*). They keep agile's step
# lengths (0.6-0.85 of their agent's) but none of its handicaps (delay, turn limit,
# heading noise): a learned pursuer decides its own heading each step.
# results/team/pursuit/ evaluates the planner and the straight line against them.
algorithm: ppo
domain: agile
domain_overrides:
  obstacle_control: external
team: opponents
partner_model: default
n_envs: 32
training_steps: 40
seed: 10
checkpoint_every: 10
log_interval: 1
policy: MlpPolicy
hyperparams:
  n_steps: 64
  batch_size: 2048
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.98
