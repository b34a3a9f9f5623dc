"""Environments: the paper's kinematic arm (``Reach-v0``, also vectorised) and a pymunk arm (``ReachPhysics-v0``).

``gym.make`` wraps both in Gymnasium's ``TimeLimit`` (registered ``max_episode_steps=300``, the
paper's cap; ``gym.make(id, max_episode_steps=N)`` sets another), which then owns truncation:
the env it wraps does not truncate by itself.  Made directly (``ReachEnv()``), an env truncates
at its task's ``max_episode_steps`` (300).
"""

from dataclasses import replace
from typing import Any

from twolink_edu.config import MAX_EPISODE_STEPS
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


def _without_own_limit(kwargs: dict[str, Any]) -> dict[str, Any]:
    task = kwargs.get("task") or ReachTask()
    return {**kwargs, "task": replace(task, max_episode_steps=None)}


def make_reach(**kwargs: Any) -> ReachEnv:
    """``gym.make``'s entry point of ``Reach-v0``: a :class:`ReachEnv`; ``TimeLimit`` truncates."""
    return ReachEnv(**_without_own_limit(kwargs))


def make_reach_physics(**kwargs: Any) -> ReachPhysicsEnv:
    """``gym.make``'s entry point of ``ReachPhysics-v0``: a :class:`ReachPhysicsEnv`; ``TimeLimit`` truncates."""
    return ReachPhysicsEnv(**_without_own_limit(kwargs))


def no_native_vector_physics(**kwargs: Any) -> None:
    """``ReachPhysics-v0`` has no native vector form; say which vectorisation to use instead."""
    raise ValueError(
        f"{REACH_PHYSICS_ID} has no native vector form (pymunk steps one space at a time): use "
        'gym.make_vec(..., vectorization_mode="sync") or "async"'
    )


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent; ``import twolink_edu`` calls it)."""
    import gymnasium as gym

    if REACH_ID not in gym.registry:
        gym.register(
            id=REACH_ID,
            entry_point="twolink_edu.envs:make_reach",
            vector_entry_point="twolink_edu.envs.kinematic:ReachVectorEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
    if REACH_PHYSICS_ID not in gym.registry:
        gym.register(
            id=REACH_PHYSICS_ID,
            entry_point="twolink_edu.envs:make_reach_physics",
            vector_entry_point="twolink_edu.envs:no_native_vector_physics",
            max_episode_steps=MAX_EPISODE_STEPS,
        )
