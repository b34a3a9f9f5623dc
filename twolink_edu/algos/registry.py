"""The learners, declared once: what every learner module offers (:class:`Learner`), and where each one lives.

A learner is a module with ``Config`` (its settings, defaults = the paper's §6.2; :class:`LearnerConfig`),
``Agent`` (what ``train`` returns; :class:`LearnerAgent`: ``Agent.new``, ``act``, ``history``, ``weights`` and
``set_weights``, ``save`` and ``Agent.load``) and ``train(env, cfg, seed=..., episodes=... | total_steps=...)``;
one that trains several seeds as one stack (DDPG, DPPO) also offers ``train_seeds(env, cfg, seeds=...,
episodes=...)`` (:class:`StackingLearner`).  Runs record a learner by its name here; :func:`get` gives the module
back, checked against the whole surface that runs, the command line and the evaluation use.

A new learner is a module with that surface and one call, ``register("name", "package.module")``, or, from a
package of its own, an entry point in the group ``twolink_edu.learners`` (``name = "package.module"``), which
every process (the command line's included) finds when it looks a learner up.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

import numpy as np

from twolink_edu import plugins


@runtime_checkable
class LearnerConfig(Protocol):
    """A learner's settings: to and from JSON (what a run records and reads back)."""

    def as_dict(self) -> dict[str, Any]: ...

    @classmethod
    def from_dict(cls, record: dict[str, Any]) -> Any: ...


@runtime_checkable
class LearnerAgent(Protocol):
    """What ``train`` returns, and what runs, ``twolink-edu evaluate`` and the book use of it."""

    history: Any
    """The per-episode record of training (:class:`~twolink_edu.algos.common.History`)."""

    @classmethod
    def new(cls, env: Any, cfg: Any, seed: int = 0) -> Any:
        """An untrained agent for ``env`` (the one a stored run's weights are put into)."""

    @classmethod
    def load(cls, path: Any) -> Any:
        """The agent ``save`` wrote."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The greedy action of the trained policy."""

    def weights(self) -> dict[str, np.ndarray]:
        """The networks' parameters by name (what a run stores)."""

    def set_weights(self, weights: dict[str, np.ndarray]) -> None:
        """Put ``weights()`` of an agent of the same config back; a ``ValueError`` for ones that do not fit."""

    def save(self, path: Any) -> Any:
        """Write the agent to one file."""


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
ENTRY_POINTS = plugins.GROUPS["learners"]
"""The entry-point group in which a package of its own declares a learner (``name = "package.module"``)."""


def register(name: str, module: str) -> None:
    """Make the learner module ``module`` (its import path) known as ``name``: checked now, in one line if it
    lacks part of the surface (:func:`missing`)."""
    if not (isinstance(name, str) and name.isidentifier()):
        raise ValueError(f"a learner's name is a Python identifier (it names runs' files), got {name!r}")
    if LEARNERS.get(name, module) != module:
        raise ValueError(f"the learner {name!r} is {LEARNERS[name]} already: choose another name for {module}")
    _check(name, importlib.import_module(module))
    LEARNERS[name] = module


def names() -> list[str]:
    """Every learner's name: the package's, those registered, and those declared by entry points."""
    return list({**LEARNERS, **_declared()})


def _declared() -> dict[str, str]:
    return plugins.declared("learners")


def get(name: str) -> Learner:
    """The learner called ``name``, a clear error if there is none or it lacks part of the surface."""
    path = LEARNERS.get(name) or _declared().get(name)
    if path is None:
        raise ValueError(
            f"no learner {name!r}: the learners are {', '.join(names())} (a new one: "
            f"twolink_edu.algos.registry.register(name, module), or an entry point in {ENTRY_POINTS})"
        )
    try:
        module = importlib.import_module(path)
    except ImportError as err:
        raise ValueError(f"the learner {name!r} is {path}, which cannot be imported ({err})") from None
    return _check(name, module)


def missing(module: ModuleType) -> list[str]:
    """What of a learner's surface ``module`` lacks, by name (empty: none)."""
    lacks = [n for n in ("Config", "Agent") if not isinstance(getattr(module, n, None), type)]
    lacks += [] if callable(getattr(module, "train", None)) else ["train"]
    config, agent = getattr(module, "Config", None), getattr(module, "Agent", None)
    if isinstance(config, type):
        lacks += [f"Config.{n}" for n in ("as_dict", "from_dict") if not callable(getattr(config, n, None))]
    if isinstance(agent, type):
        lacks += [f"Agent.{n}" for n in ("new", "load", "act", "weights", "set_weights", "save")
                  if not callable(getattr(agent, n, None))]  # fmt: skip
        lacks += [] if _has_history(agent) else ["Agent.history"]
    return lacks


def _has_history(agent: type) -> bool:
    """Whether instances of ``agent`` have a ``history``: a class attribute or property, or set in ``__init__``."""
    if hasattr(agent, "history") or "history" in getattr(agent, "__annotations__", {}):
        return True
    init = getattr(agent, "__init__", None)
    return "history" in getattr(getattr(init, "__code__", None), "co_names", ())


def _check(name: str, module: ModuleType) -> Learner:
    lacks = missing(module)
    if lacks:
        raise ValueError(
            f"the learner {name!r} ({module.__name__}) lacks {', '.join(lacks)}: a learner offers Config (as_dict, "
            "from_dict), Agent (new, load, act, history, weights, set_weights, save) and train"
        )
    return module


def name_of(learner: ModuleType) -> str:
    """The name runs record for the learner module ``learner``."""
    for name, path in {**_declared(), **LEARNERS}.items():
        if learner.__name__ == path:
            return name
    raise ValueError(
        f"{learner.__name__} is not a registered learner: register it with "
        f"twolink_edu.algos.registry.register(name, {learner.__name__!r})"
    )


def stacks(learner: ModuleType) -> bool:
    """Whether ``learner`` trains several seeds as one stack (``train_seeds``)."""
    return isinstance(learner, StackingLearner)
