"""Environments: the paper's kinematic arm (``Reach-v0``, also vectorised), a pymunk arm (``ReachPhysics-v0``).

``ReachSound-v0`` is the kinematic arm with a reward that cannot be farmed (a broken hold pays back
its +1s; chapter 10).  ``Reach3D-v0`` (and ``Reach3DSound-v0``) is the same task for the spatial arm
of chapter 11: a target cube, three joints, a 12-value state (with the base's heading);
``Reach3DPhysics-v0`` its physical twin in MuJoCo (:mod:`twolink_edu.envs.physics3d`, imported when made).
Each of the four arms is also a goal-conditioned env (:mod:`twolink_edu.envs.goals`):
``ReachGoal-v0`` (dense reward, Eqs. 14-16) and ``ReachGoalSparse-v0`` (-1 outside the target, 0 inside), and so on
for ``ReachPhysics``, ``Reach3D`` and ``Reach3DPhysics`` (:data:`GOALS`).

``gym.make`` wraps both in Gymnasium's ``TimeLimit`` (registered ``max_episode_steps=300``, the
paper's cap; ``gym.make(id, max_episode_steps=N)`` sets another), which then owns truncation:
the env it wraps does not truncate by itself.  Made directly (``ReachEnv()``), an env truncates
at its task's ``max_episode_steps`` (300).
"""

import functools
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym

from twolink_edu import plugins
from twolink_edu.config import MAX_EPISODE_STEPS
from twolink_edu.envs.goals import GoalArm, GoalReachEnv, goal_arms
from twolink_edu.envs.kinematic import KinematicArms, ReachEnv, ReachVectorEnv
from twolink_edu.envs.physics import PhysicsArms, ReachPhysicsEnv
from twolink_edu.task import ReachTask

__all__ = [
    "EnvSpec",
    "GOALS",
    "GoalReachEnv",
    "env_spec",
    "KinematicArms",
    "PhysicsArms",
    "ReachEnv",
    "ReachPhysicsEnv",
    "ReachTask",
    "ReachVectorEnv",
    "make_env",
    "native_vector",
    "register_envs",
    "ENVS",
    "REACH_ID",
    "REACH_PHYSICS_ID",
    "REACH_SOUND_ID",
    "REACH_3D_ID",
    "REACH_3D_SOUND_ID",
    "REACH_3D_PHYSICS_ID",
]

REACH_ID = "twolink_edu/Reach-v0"
REACH_PHYSICS_ID = "twolink_edu/ReachPhysics-v0"
REACH_SOUND_ID = "twolink_edu/ReachSound-v0"
"""The kinematic arm with the sound reward: a broken hold pays back its +1s (``ReachTask.refund_broken_holds``)."""
REACH_3D_ID = "twolink_edu/Reach3D-v0"
"""The spatial arm (``ReachTask(dims=3)``): base yaw, shoulder and elbow pitch, a target cube of side 20."""
REACH_3D_SOUND_ID = "twolink_edu/Reach3DSound-v0"
"""The spatial arm with the sound reward."""
REACH_3D_PHYSICS_ID = "twolink_edu/Reach3DPhysics-v0"
"""The spatial arm in MuJoCo: masses, hinges, torque-limited velocity servos, optional gravity."""
EnvSpec = str | Callable[[], gym.Env] | gym.Env
"""What the learners and the evaluation accept as an environment: an id, a factory, or an instance."""


def make_env(env: EnvSpec, **kwargs) -> gym.Env:
    """An environment from an id (``gym.make``), a factory (called) or an instance (returned as is)."""
    if isinstance(env, gym.Env):
        if kwargs:
            raise ValueError("keyword arguments only apply when env is an id or a factory, not an instance")
        return env
    if isinstance(env, str):
        return gym.make(env, **kwargs)
    if callable(env):
        made = env(**kwargs)
        if not isinstance(made, gym.Env):
            raise TypeError(f"the env factory returned {type(made).__name__}, not a gymnasium.Env")
        return made
    raise TypeError(f"env must be an id, a factory or a gymnasium.Env, got {type(env).__name__}")


def env_spec(env_id: str, kwargs: dict[str, Any] | None = None) -> EnvSpec:
    """An environment from its id and JSON-able keyword arguments, as a stored run records it.

    A ``task`` dict becomes a :class:`ReachTask` (e.g. ``{"task": {"l1": 90, "l2": 110}}``, an arm
    whose links differ from the nominal ones).  Without keyword arguments, the id itself.
    """
    if not kwargs:
        return env_id
    made = dict(kwargs)
    if "task" in made:
        made["task"] = ReachTask(**made["task"])
    return functools.partial(gym.make, env_id, **made)


def _without_own_limit(kwargs: dict[str, Any], default: ReachTask | None = None) -> dict[str, Any]:
    task = kwargs.get("task") or default or ReachTask()
    return {**kwargs, "task": replace(task, max_episode_steps=None)}


def make_reach(**kwargs: Any) -> ReachEnv:
    """``gym.make``'s entry point of ``Reach-v0``: a :class:`ReachEnv`; ``TimeLimit`` truncates."""
    return ReachEnv(**_without_own_limit(kwargs))


@dataclass(frozen=True)
class TaskVariant:
    """The kinematic arm with some of its task's rules changed (``changes``: :class:`ReachTask` fields and values):
    ``make`` and ``make_vec`` are its entry points for ``gym.make`` and ``gym.make_vec``.  A task given to them (an
    arm with other links, say) keeps its own values but for the ``changes``."""

    changes: tuple[tuple[str, Any], ...]

    @classmethod
    def of(cls, **changes: Any) -> "TaskVariant":
        """The variant that changes these :class:`ReachTask` fields, e.g. ``TaskVariant.of(l2=150.0)``, checked now."""
        try:
            ReachTask(**changes)  # a value it refuses: one line, now
        except TypeError as err:  # a field that does not exist
            raise ValueError(f"an arm variant changes fields of ReachTask: {err}") from None
        return cls(tuple(sorted(changes.items())))

    def _changed(self, kwargs: dict[str, Any]) -> dict[str, Any]:
        return {**kwargs, "task": replace(kwargs.get("task") or ReachTask(), **dict(self.changes))}

    def make(self, **kwargs: Any) -> ReachEnv:
        return make_reach(**self._changed(kwargs))

    def make_vec(self, num_envs: int, **kwargs: Any) -> ReachVectorEnv:
        return ReachVectorEnv(num_envs, **self._changed(kwargs))


SOUND = TaskVariant((("refund_broken_holds", True),))
"""``ReachSound-v0``: a broken hold pays back its +1s."""
SPATIAL = TaskVariant((("dims", 3),))
"""``Reach3D-v0``: the spatial arm."""
SPATIAL_SOUND = TaskVariant((("dims", 3), ("refund_broken_holds", True)))
"""``Reach3DSound-v0``: the spatial arm, a broken hold paying back its +1s."""


def make_reach_physics(**kwargs: Any) -> ReachPhysicsEnv:
    """``gym.make``'s entry point of ``ReachPhysics-v0``: a :class:`ReachPhysicsEnv`; ``TimeLimit`` truncates."""
    return ReachPhysicsEnv(**_without_own_limit(kwargs))


def make_reach3d_physics(**kwargs: Any) -> gym.Env:
    """``gym.make``'s entry point of ``Reach3DPhysics-v0``: a ``Reach3DPhysicsEnv`` (MuJoCo loads here)."""
    from twolink_edu.envs.physics3d import Reach3DPhysicsEnv

    return Reach3DPhysicsEnv(**_without_own_limit(kwargs, ReachTask(dims=3)))


def no_native_vector_physics(**kwargs: Any) -> None:
    """The physical arms have no native vector form; say which vectorisation to use instead."""
    raise ValueError(
        f"{REACH_PHYSICS_ID} and {REACH_3D_PHYSICS_ID} have no native vector form (the physics steps one arm at a "
        'time): use gym.make_vec(..., vectorization_mode="sync") or "async"'
    )


@dataclass(frozen=True)
class Registered:
    """One environment as Gymnasium knows it: its id, ``gym.make``'s and ``gym.make_vec``'s entry points."""

    id: str
    entry_point: str | Callable[..., gym.Env]
    vector_entry_point: str | Callable[..., gym.vector.VectorEnv | None]
    native_vector: bool
    """Whether ``vector_entry_point`` is a vectorised env of its own (``K`` arms as arrays), not a refusal."""


ENVS = (
    Registered(REACH_ID, "twolink_edu.envs:make_reach", "twolink_edu.envs.kinematic:ReachVectorEnv", True),
    Registered(REACH_SOUND_ID, SOUND.make, SOUND.make_vec, True),
    Registered(
        REACH_PHYSICS_ID, "twolink_edu.envs:make_reach_physics", "twolink_edu.envs:no_native_vector_physics", False
    ),
    Registered(REACH_3D_ID, SPATIAL.make, SPATIAL.make_vec, True),
    Registered(REACH_3D_SOUND_ID, SPATIAL_SOUND.make, SPATIAL_SOUND.make_vec, True),
    Registered(
        REACH_3D_PHYSICS_ID, "twolink_edu.envs:make_reach3d_physics", "twolink_edu.envs:no_native_vector_physics", False
    ),
)
"""Every environment of the package, in one table: a new one is a row (a variant of the task's rules, a
:class:`TaskVariant` and a row)."""


GOALS: tuple[GoalArm, ...] = goal_arms(
    [(REACH_ID, make_reach), (REACH_PHYSICS_ID, make_reach_physics), (REACH_3D_ID, SPATIAL.make),
     (REACH_3D_PHYSICS_ID, make_reach3d_physics)]
)  # fmt: skip
"""The arms as goal envs (:class:`~twolink_edu.envs.goals.GoalReachEnv`), registered beside them: a ``Dict``
observation for the learners that relabel goals (``ddpg.Config(her="future")``), no native vector form."""

ADDED: list[Registered] = []
"""The arms registered since (:func:`register_variant`, or declared by an entry point, :mod:`twolink_edu.plugins`)."""


def all_envs() -> tuple[Registered, ...]:
    """Every arm: the package's (:data:`ENVS`) and those added (:data:`ADDED`)."""
    return (*ENVS, *ADDED)


def native_vector(env: EnvSpec) -> bool:
    """Whether ``env`` is the id of an environment with a native vector form (``gym.make_vec``'s entry point)."""
    return isinstance(env, str) and any(e.id == env and e.native_vector for e in all_envs())


def register_variant(env_id: str, variant: TaskVariant) -> None:
    """Register the kinematic arm with ``variant``'s rules (``TaskVariant.of(l2=150.0)``, say) as ``env_id``, a
    Gymnasium id (``"mypackage/LongArm-v0"``) that every learner, ``evaluate`` and a stored run can name. A package of
    its own declares it by an entry point instead (:mod:`twolink_edu.plugins`), so that every process knows it."""
    if not isinstance(variant, TaskVariant):
        raise ValueError(f"an arm variant is a twolink_edu.envs.TaskVariant, got {type(variant).__name__}")
    if not (isinstance(env_id, str) and re.fullmatch(r"[\w.-]+/[\w.-]+-v\d+", env_id)):
        raise ValueError(f"an env id has the form 'namespace/Name-v0', got {env_id!r}")
    known = next((e for e in all_envs() if e.id == env_id), None)
    if known is not None or env_id in gym.registry:
        if known is not None and known.entry_point == variant.make:
            return  # the same variant again
        raise ValueError(f"{env_id} is registered already: choose another id")
    ADDED.append(Registered(env_id, variant.make, variant.make_vec, True))
    gym.register(id=env_id, entry_point=variant.make, vector_entry_point=variant.make_vec,
                 max_episode_steps=MAX_EPISODE_STEPS)  # fmt: skip


def register_envs() -> None:
    """Register the environments of :data:`ENVS` with Gymnasium, and the arms other packages declare (idempotent;
    ``import twolink_edu`` calls it)."""
    for env_id in plugins.declared("envs"):
        if env_id not in gym.registry:
            try:
                register_variant(env_id, plugins.load_declared("envs", env_id))
            except ValueError as err:
                warnings.warn(f"the arm {env_id} declared by another package is left out: {err}", stacklevel=2)
    for g in GOALS:
        if g.id not in gym.registry:
            gym.register(id=g.id, entry_point=g.make, max_episode_steps=MAX_EPISODE_STEPS)
    for e in ENVS:
        if e.id not in gym.registry:
            gym.register(
                id=e.id,
                entry_point=e.entry_point,
                vector_entry_point=e.vector_entry_point,
                max_episode_steps=MAX_EPISODE_STEPS,
            )
