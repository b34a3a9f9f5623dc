"""What other packages add to twolink-edu: learners, exploration kinds and arms declared by entry points.

A package of its own declares, in its ``pyproject.toml``, e.g.::

    [project.entry-points."twolink_edu.learners"]
    random = "mypackage.random_learner"            # a learner module (twolink_edu.algos.registry)
    [project.entry-points."twolink_edu.exploration"]
    uniform = "mypackage.noise:UniformExploration"  # an Exploration subclass (twolink_edu.noise)
    [project.entry-points."twolink_edu.envs"]
    "mypackage/LongArm-v0" = "mypackage.arms:LONG"  # a TaskVariant (twolink_edu.envs)

and every process that looks one of them up by name (the command line's included, reading a stored run
that names it) finds it.  In one process, the ``register`` call of each kind does the same.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

GROUPS = {"learners": "twolink_edu.learners", "exploration": "twolink_edu.exploration", "envs": "twolink_edu.envs"}
"""The entry-point group of each kind of addition."""


def declared(kind: str) -> dict[str, str]:
    """The names declared for ``kind`` ("learners", "exploration" or "envs") -> what each names."""
    return {ep.name: ep.value for ep in entry_points(group=GROUPS[kind])}


def load_declared(kind: str, name: str) -> Any:
    """The object declared as ``name`` of ``kind``, or None if none is; a one-line error if it cannot be loaded."""
    found = [ep for ep in entry_points(group=GROUPS[kind]) if ep.name == name]
    if not found:
        return None
    try:
        return found[0].load()
    except (ImportError, AttributeError) as err:
        raise ValueError(f"{name!r} is declared as {found[0].value} in {GROUPS[kind]}, which cannot be loaded "
                         f"({err})") from None  # fmt: skip
