"""The settings every learner's ``Config`` shares (paper §6.2), and how configs are checked and described.

* :class:`SharedSettings` -- gamma, learning rates, layers, episode cap, precision; to and from JSON.
* :class:`OnPolicySettings` -- what A3C and PPO/DPPO add: worker processes, the policy's std floor.
* :func:`check_config` -- one clear error naming the first bad field; :func:`describe_config` --
  each field with its value and the docstring that names its source.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, fields
from typing import Any, Self

import numpy as np

from twolink_edu import config


@dataclass(frozen=True)
class SharedSettings:
    """The values the paper gives for all three learners (§6.2); every learner's ``Config`` extends these."""

    gamma: float = 0.9
    """Discount factor (paper §6.2)."""
    lr_actor: float = 1e-4
    """Adam learning rate of the actor / policy (paper §6.2)."""
    lr_critic: float = 2e-4
    """Adam learning rate of the critic / value network (paper §6.2)."""
    hidden_sizes: tuple[int, ...] = (200, 200)
    """Hidden layers (paper §6.2: two fully connected layers of 200, for all learners)."""
    max_episode_steps: int = config.MAX_EPISODE_STEPS
    """Cap on episode length (paper §6.2: 300, :data:`twolink_edu.config.MAX_EPISODE_STEPS`)."""
    dtype: str = "float32"
    """Network precision (ours: float32 for speed; the tests use float64)."""
    checkpoint_every: int = 50
    """Episodes between checkpoints when ``train`` is given a checkpoint path (ours)."""

    def as_dict(self) -> dict[str, Any]:
        """The config as JSON-able values (recorded with results and checkpoints)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Self:
        """The config :meth:`as_dict` recorded; a field it lacks (added since) takes its default.

        A key this config does not know is an error: the record is of another learner or version.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{cls.__module__}.{cls.__name__} has no fields {unknown}: a record of another learner?")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


@dataclass(frozen=True)
class OnPolicySettings(SharedSettings):
    """What A3C and PPO/DPPO add: their worker processes and the Gaussian policy's floor."""

    workers: int = 0
    """Worker processes; 0 = one per CPU core (paper: "each core of the server is a thread")."""
    parallel: bool = True
    """Worker processes (True) or the same workers taking turns in one process, deterministic (False)."""
    min_std: float = 1e-4
    """Floor of the policy's standard deviation, in half-range units (lineage)."""

    @property
    def n_workers(self) -> int:
        return self.workers or os.cpu_count() or 1


def describe_config(cfg: Any) -> list[tuple[str, Any, str]]:
    """``(field, value, docstring)`` for each field of a learner's ``Config`` dataclass, in order.

    The docstring under each field names its source (paper §6.2, lineage, ours, or a reference).
    """
    import ast
    import dataclasses
    import inspect
    import textwrap

    docs: dict[str, str] = {}
    for klass in reversed(type(cfg).__mro__):  # base classes first; a subclass's docstring wins
        if not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        for node, nxt in zip(body, body[1:], strict=False):
            if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return [(f.name, getattr(cfg, f.name), docs.get(f.name, "")) for f in dataclasses.fields(cfg)]


def check_config(
    cfg: Any,
    positive: tuple[str, ...] = (),
    unit: tuple[str, ...] = (),
    whole: tuple[str, ...] = (),
    nonnegative_whole: tuple[str, ...] = (),
    nonnegative: tuple[str, ...] = (),
    fraction: tuple[str, ...] = (),
    flags: tuple[str, ...] = (),
) -> None:
    """Validate a learner's ``Config`` fields by kind, naming the first bad field and what it must be.

    ``positive``: finite numbers > 0; ``nonnegative``: finite numbers >= 0; ``unit``: numbers in
    [0, 1]; ``fraction``: numbers in (0, 1]; ``whole``: whole numbers >= 1; ``nonnegative_whole``:
    whole numbers >= 0; ``flags``: True or False.  Also checks ``dtype`` and ``hidden_sizes``
    (a non-empty sequence of whole numbers >= 1, stored as a tuple).  A bool is not a number here.
    """
    name = type(cfg).__name__

    def fail(field: str, what: str) -> None:
        raise ValueError(f"{name}.{field} must be {what}, got {getattr(cfg, field)!r}")

    def number(v: Any) -> bool:
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and np.isfinite(v)

    def integer(v: Any) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    kinds = [
        (positive, lambda v: number(v) and v > 0, "a positive number"),
        (nonnegative, lambda v: number(v) and v >= 0, "a number >= 0"),
        (unit, lambda v: number(v) and 0.0 <= v <= 1.0, "in [0, 1]"),
        (fraction, lambda v: number(v) and 0.0 < v <= 1.0, "in (0, 1]"),
        (whole, lambda v: integer(v) and v >= 1, "a whole number >= 1"),
        (nonnegative_whole, lambda v: integer(v) and v >= 0, "a whole number >= 0"),
        (flags, lambda v: isinstance(v, (bool, np.bool_)), "True or False"),
    ]
    for names, ok, what in kinds:
        for f in names:
            if not ok(getattr(cfg, f)):
                fail(f, what)
    h = cfg.hidden_sizes
    if not (isinstance(h, (tuple, list)) and len(h) >= 1 and all(integer(x) and x >= 1 for x in h)):
        fail("hidden_sizes", "a non-empty tuple of whole numbers >= 1, e.g. (200, 200)")
    if cfg.dtype not in ("float32", "float64"):
        fail("dtype", "'float32' or 'float64'")
    object.__setattr__(cfg, "hidden_sizes", tuple(int(x) for x in h))


def config_for(cfg: Any, config_class: type, learner: str) -> Any:
    """The learner's ``Config`` to train with: ``cfg``, or the defaults for None; a one-line error for anything else.

    A dict, or another learner's config, is refused with what to pass instead (their fields differ,
    so one could not stand for the other without silently dropping or inventing values).
    """
    if cfg is None:
        return config_class()
    if isinstance(cfg, config_class):
        return cfg
    if isinstance(cfg, dict):
        raise ValueError(
            f"cfg is a dict: pass {learner}.Config(**cfg) (or {learner}.Config.from_dict(cfg) for a saved one)"
        )
    raise ValueError(
        f"cfg is a {type(cfg).__module__}.{type(cfg).__qualname__}: "
        f"{learner} trains with twolink_edu.algos.{learner}.Config(...)"
    )
