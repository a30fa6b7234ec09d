# Adversarial rounds (sb3_robosoccer.experiments.rounds): the agile domain with its twelve
# opponents as a second team (obstacle_control: external), trained in turn with the
# planner. Round r: the pursuers learn against planner r-1 (planner 0: the embedded
# default model), then the planner learns against those
# pursuers from planner r-1's weights, then both are evaluated on the test problems
# (seeds 10-12 x 100) beside the straight line, against the round's pursuers and
# against straight-line pursuers. `robosoccer train --config rounds --out runs/rounds`
# runs it all; results/team/rounds.sh copies rounds.csv and rounds.png to results/team/.
rounds: 3
domain: agile
domain_overrides:
  obstacle_control: external
planner_start: default
continue_planner: true
continue_pursuers: false
eval_seeds: [10, 11, 12]
eval_problems: 100
# The pursuers: configs/train/pursuers.yaml (PPO, one shared policy, one slot per opponent).
pursuers:
  algorithm: ppo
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
# The planner: the embedded model's heading policy (its network, no shield), every agent a
# slot, fine-tuned by BatchMeanREINFORCE with the branches that trained it
# (configs/train/heading_reinforce.yaml): all 17 moves scored from the same state over 4
# steps (held 2, then the straight line; the round's pursuers play their policy in the
# branches), the policy fitted to the softmax of the tempered, per-state normalised
# advantages, at 0.3 of its learning rate, on the score reward itself (10 per target, -1
# per step in contact, +1 per step length of progress). Chosen on tuning seed 0, one
# round (results/team/README.md): with one-step branches, or with a contact at 3 points
# (the planner then stays away from the targets the pursuers wait on), the fine-tuned
# planner scores less against the round's pursuers than the one it started from.
planner:
  algorithm: batch_mean_reinforce
  domain_overrides:
    observation: {mode: entities, max_entities: 44}  # the model's slots (agile fills 22)
    reward: {mode: score}
  n_envs: 64
  training_steps: 100
  seed: 1
  checkpoint_every: 50
  log_interval: 10
  torch_threads: 1
  policy: HeadingChoicePolicy
  hyperparams:
    advantage: branch
    move_candidates: all
    move_weights: softmax
    move_temperature: 0.2
    n_epochs: 8
    batch_size: 1024
    n_steps: 8
    branch_horizon: 4
    branch_continuation: baseline
    branch_hold: 2
    gamma: 0.95
    learning_rate: 0.0003
    normalize_advantage: true
  policy_kwargs:
    headings: 16
    net_arch: [128, 128]
    own_arch: [64]
    pooling: maxsum
    clearance: true
    progress: true
