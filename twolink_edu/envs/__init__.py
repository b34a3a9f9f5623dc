"""Environments: the paper's kinematic arm (``Reach-v0``, also vectorised) and a pymunk arm (``ReachPhysics-v0``)."""

from twolink_edu.envs.kinematic import KinematicArms, ReachEnv, ReachVectorEnv
from twolink_edu.envs.physics import PhysicsArms, ReachPhysicsEnv
from twolink_edu.envs.task import ReachTask

__all__ = [
    "KinematicArms",
    "PhysicsArms",
    "ReachEnv",
    "ReachPhysicsEnv",
    "ReachTask",
    "ReachVectorEnv",
    "register_envs",
]

REACH_ID = "twolink_edu/Reach-v0"
REACH_PHYSICS_ID = "twolink_edu/ReachPhysics-v0"


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent; ``import twolink_edu`` calls it)."""
    import gymnasium as gym

    if REACH_ID not in gym.registry:
        gym.register(
            id=REACH_ID,
            entry_point="twolink_edu.envs.kinematic:ReachEnv",
            vector_entry_point="twolink_edu.envs.kinematic:ReachVectorEnv",
        )
    if REACH_PHYSICS_ID not in gym.registry:
        gym.register(id=REACH_PHYSICS_ID, entry_point="twolink_edu.envs.physics:ReachPhysicsEnv")
