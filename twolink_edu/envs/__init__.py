"""Environments: the kinematic arm of the paper (``Reach-v0``) and its vectorised form."""

from twolink_edu.envs.kinematic import KinematicArms, ReachEnv, ReachVectorEnv
from twolink_edu.envs.task import ReachTask

__all__ = ["KinematicArms", "ReachEnv", "ReachTask", "ReachVectorEnv", "register_envs"]

REACH_ID = "twolink_edu/Reach-v0"


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent; ``import twolink_edu`` calls it)."""
    import gymnasium as gym

    if REACH_ID not in gym.registry:
        gym.register(
            id=REACH_ID,
            entry_point="twolink_edu.envs.kinematic:ReachEnv",
            vector_entry_point="twolink_edu.envs.kinematic:ReachVectorEnv",
        )
