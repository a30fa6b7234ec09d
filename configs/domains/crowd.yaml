# Beyond the paper: a crowd. Five agents visit ten targets each among thirty opponents
# of the agile domain's mix (slow, late, turn-limited chasers, interceptors, patrols):
# more entities than the N = 10 an observation of the paper's mode holds.
# Lengths in metres, speeds in metres per 0.1 s step, angles in degrees (turn rate)
# and radians (noise).
name: crowd
n_agents: 5
n_targets: 10
n_obstacles: 30
obstacle_motion:          # fractions of the opponents (counts by largest remainder)
  chase: 0.5
  intercept: 0.25
  patrol: 0.25
obstacle_speed: [0.6, 0.85] # step as a fraction of the agent's (patrols: of 0.2 m)
obstacle_delay: 3         # chasers and interceptors aim where their agent was 3 steps ago
obstacle_turn_rate: 30.0  # degrees per step at most
obstacle_noise: 0.1       # radians of heading noise per step
obstacle_lead_steps: 10.0 # an interceptor's longest lead, in steps
obstacle_patrol_points: 4
horizon: 200
field:
  length: 9.0
  width: 6.0
  spawn_margin: 0.3
agent_radius: [0.09, 0.15]
agent_speed: [0.15, 0.25]
obstacle_radius: [0.2, 0.5]
target_radius: 0.25
observation:
  mode: paper
  n_closest: 10
reward:
  mode: paper
