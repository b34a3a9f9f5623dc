"""twolink-edu: the two-link arm, and DDPG / A3C / DPPO / parameter noise, from scratch.

Importing the package registers its Gymnasium environments::

    import gymnasium as gym
    import twolink_edu

    env = gym.make("twolink_edu/Reach-v0")
"""

import os
import sys

if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
    # MuJoCo picks its OpenGL backend when it loads: without a display, EGL renders offscreen (the spatial arm's
    # frames, Gymnasium's MuJoCo envs), unless MUJOCO_GL says otherwise.  Set here, so that it holds whenever the
    # package is imported before mujoco.
    os.environ.setdefault("MUJOCO_GL", "egl")

from twolink_edu.envs import register_envs  # noqa: E402

__version__ = "0.1.0"

register_envs()
