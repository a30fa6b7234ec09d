# Beyond the paper: opponents that can be out-manoeuvred. Three agents visit five
# targets each among twelve opponents: chasers slower than their agent that react
# late and turn with a limited rate, interceptors that lead their agent, and patrols
# that loop through fixed points. Planning pays here (see the README's headroom table):
# the numbers were chosen so that the true-model MPC beats the straight line by at
# least 10 points and 20 % (results/quality/README.md, "Choosing the beyond-paper domains").
# Lengths in metres, speeds in metres per 0.1 s step, angles in degrees (turn rate)
# and radians (noise).
name: agile
n_agents: 3
n_targets: 5
n_obstacles: 12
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
