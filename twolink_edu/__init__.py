"""twolink-edu: the two-link arm, and DDPG / A3C / DPPO / parameter noise, from scratch.

Importing the package registers its Gymnasium environments::

    import gymnasium as gym
    import twolink_edu

    env = gym.make("twolink_edu/Reach-v0")
"""

from twolink_edu.envs import register_envs

__version__ = "0.1.0"

register_envs()
