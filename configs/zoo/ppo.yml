# rl-zoo3 hyperparameters for PPO on this package's envs, keyed by env id:
#   python -m rl_zoo3.train --algo ppo --env RoboSoccer-v0 --gym-packages sb3_robosoccer \
#       --conf-file configs/zoo/ppo.yml
# (rl-zoo3 checks --env against Gymnasium's registry: name the id without the
# "sb3_robosoccer:" prefix and let --gym-packages import the package, which registers it.)
# The paper reward sums to episode returns of -2e3 to -2e4, so the observations and the
# rewards are normalized (VecNormalize; rl-zoo3 saves vecnormalize.pkl with the model,
# and robosoccer eval --model applies it). The settings are those of configs/train/ppo.yaml.
RoboSoccer-v0: &robosoccer
  n_envs: 8
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99

RoboSoccerNav-v0:
  <<: *robosoccer

RoboSoccerDynamic-v0:
  <<: *robosoccer

RoboSoccerLarge-v0:
  <<: *robosoccer

RoboSoccerAgile-v0:
  <<: *robosoccer

RoboSoccerCrowd-v0:
  <<: *robosoccer

RoboSoccerAgilePartial-v0:
  <<: *robosoccer
