import gymnasium as gym


class RoboSoccerEnv(gym.Env):
    pass


def register_envs():
    pass
