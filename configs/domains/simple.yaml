# The paper's training and first test domain (SPEC.md, "Evaluation"):
# one agent, three targets, ten static obstacles.
# Lengths in metres, speeds in metres per 0.1 s step. A range [lo, hi] is drawn
# uniformly per entity; lo == hi gives a fixed value.
name: simple
n_agents: 1
n_targets: 3
n_obstacles: 10
obstacle_motion: static   # static | chase
horizon: 200              # steps (0.1 s each)
field:
  length: 9.0             # x in [0, length] (RoboCup SSL division B)
  width: 6.0              # y in [0, width]
  spawn_margin: 0.3       # spawns keep this far from the field edge
agent_radius: [0.09, 0.15]
agent_speed: [0.15, 0.25] # maximum step length
obstacle_radius: [0.2, 0.5]
target_radius: 0.25
observation:
  mode: paper             # paper (44 features for N = 10) | relative (egocentric)
  n_closest: 10           # N, the obstacle entities observed
reward:
  mode: paper             # paper (eq. 1) | score (aligned with the score metric)
  alpha: 10.0
  beta1: 1.0
  beta2: 100.0
  target_bonus: 10.0      # score mode: per target reached
  collision_penalty: 1.0  # score mode: per step in collision
  progress_weight: 1.0    # score mode: per agent step length of progress
