"""The learners, declared once: what every learner module offers (:class:`Learner`), and where each one lives.

A learner is a module with ``Config`` (its settings, defaults = the paper's §6.2), ``Agent`` (what
``train`` returns: ``act(obs)``, ``history``, ``save``/``load``) and ``train(env, cfg, seed=...,
episodes=... | total_steps=...)``; one that trains several seeds as one stack (DDPG, DPPO) also offers
``train_seeds(env, cfg, seeds=..., episodes=...)`` (:class:`StackingLearner`).  Runs record a learner
by its name here; :func:`get` gives the module back, checked against the protocol.  A new learner is a
module with that surface and one line of :data:`LEARNERS`.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class Learner(Protocol):
    """The surface of a learner module."""

    Config: type
    Agent: type

    def train(self, env: Any, cfg: Any = None, seed: int = 0, episodes: int | None = None, **kwargs: Any) -> Any: ...


@runtime_checkable
class StackingLearner(Learner, Protocol):
    """A learner that trains several seeds as one stack of agents (one process, or one set of workers)."""

    def train_seeds(
        self, env: Any, cfg: Any = None, seeds: Any = (0,), episodes: int | None = None, **kw: Any
    ) -> Any: ...


LEARNERS = {"ddpg": "twolink_edu.algos.ddpg", "a3c": "twolink_edu.algos.a3c", "ppo": "twolink_edu.algos.ppo"}
"""The name a run records (``meta["learner"]``) -> the module of the learner (PPO and DPPO share ``ppo``)."""


def get(name: str) -> Learner:
    """The learner called ``name``, a clear error if there is none or it lacks the protocol's surface."""
    if name not in LEARNERS:
        raise ValueError(f"no learner {name!r}: the learners are {', '.join(LEARNERS)}")
    module = importlib.import_module(LEARNERS[name])
    if not isinstance(module, Learner):
        raise TypeError(f"{LEARNERS[name]} does not offer a learner's Config, Agent and train")
    return module


def name_of(learner: ModuleType) -> str:
    """The name runs record for the learner module ``learner``."""
    for name, path in LEARNERS.items():
        if learner.__name__ == path:
            return name
    raise ValueError(f"{learner.__name__} is not a registered learner (twolink_edu.algos.registry.LEARNERS)")


def stacks(learner: ModuleType) -> bool:
    """Whether ``learner`` trains several seeds as one stack (``train_seeds``)."""
    return isinstance(learner, StackingLearner)
