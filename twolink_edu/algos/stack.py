"""One agent or ``K`` agents as one stack (chapter 08): what a learner's arrays' rows are, and taking agents out.

A learner that trains several seeds at once keeps every array with a leading axis of ``K`` (one row per agent)
and runs the same code on it; a single agent is a stack of one whose arrays have no such axis.  :class:`Stack`
is that bookkeeping, written once for every learner, so that a learner's class reads as its equations:

* :meth:`Stack.rows` and :meth:`Stack.per_agent` -- an array with one row per agent, a value per agent;
* :meth:`Stack.split` -- agent ``k`` (or several) taken out of an object, each attribute split the one way its
  kind says (shared, one per agent, a row per agent, or a part with its own ``select``);
* :meth:`Stack.arrays_of_one` and :meth:`Stack.load_one` -- the arrays of a single agent (or a stack of one), what
  a checkpoint or an agent file keeps, and putting them back, their shapes checked.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

CHECKPOINT = "give another checkpoint path to start over (this one is left as it is)"
"""What to do about a checkpoint whose arrays do not fit the run."""


class Stack:
    """The agents an object holds: ``seed`` an int (one agent, arrays without a leading axis) or a list of ``K``."""

    def __init__(self, seed: int | Sequence[int]) -> None:
        self.stacked = isinstance(seed, (list, tuple))
        self.seeds = [int(s) for s in seed] if self.stacked else [int(seed)]
        if not self.seeds:
            raise ValueError("a stack of agents needs at least one seed")

    def __len__(self) -> int:
        return len(self.seeds)

    @property
    def agents(self) -> int | None:
        """The leading axis of every array: ``K`` for a stack, None for a single agent."""
        return len(self.seeds) if self.stacked else None

    def pick(self, values: list) -> Any:
        """A value per agent as the object's parts take it: the list for a stack, its one item for a single agent."""
        return values if self.stacked else values[0]

    def rows(self, x: np.ndarray) -> np.ndarray:
        """``x`` with one leading row per agent: as it is for a stack, ``x[None]`` for a single agent (a view)."""
        return x if self.stacked else x[None]

    def per_agent(self, values) -> float | np.ndarray:
        """A float for a single agent, an array of ``K`` values for a stack."""
        values = np.asarray(values, dtype=float)
        return values if self.stacked else float(values.reshape(-1)[0])

    def select(self, agents: int | list[int]) -> Stack:
        """The stack of the agents picked: a single agent (an int) or a smaller stack (a list)."""
        return Stack(self.seeds[agents] if isinstance(agents, (int, np.integer)) else [self.seeds[k] for k in agents])

    def split(self, owner: Any, agents: int | list[int], shared: frozenset[str], per_agent: frozenset[str]) -> Any:
        """A copy of ``owner`` holding only ``agents`` of its stack: agent ``k`` alone (an int), or a smaller stack.

        Every attribute of ``owner`` is split the one way its kind says: ``shared`` ones are kept, ``per_agent`` ones
        (a list or a vector in the order of the seeds) picked, an array with a row per agent sliced (a copy), and a
        part with its own ``select`` (networks, optimisers, a replay, the stack itself) asked for its agents.  One of
        no kind is an error, so an attribute added later cannot end up shared between agents.
        """
        if not self.stacked:
            raise ValueError("select() picks agents from a stack; this is a single agent")
        picked = [int(agents)] if isinstance(agents, (int, np.integer)) else [int(k) for k in agents]
        rows = agents if isinstance(agents, (int, np.integer)) else picked
        clone = copy.copy(owner)
        for name, value in vars(owner).items():
            if name in shared:
                continue
            if name in per_agent:
                picks = [value[k] for k in picked]
                setattr(clone, name, np.array(picks) if isinstance(value, np.ndarray) else picks)
            elif isinstance(value, np.ndarray):  # a row per agent (gradient buffers)
                setattr(clone, name, value[rows].copy())
            elif hasattr(value, "select"):
                setattr(clone, name, value.select(rows))
            else:
                kind = type(owner).__name__
                raise TypeError(f"{kind}.select does not know how to split {name!r}: name it as shared or per agent")
        return clone

    def arrays_of_one(self, pairs: Iterable[tuple[str, np.ndarray]]) -> dict[str, np.ndarray]:
        """The named arrays of a single agent or a stack of one, as a single agent's (views): what a file keeps."""
        if len(self.seeds) != 1:
            raise ValueError("a checkpoint or an agent file holds one agent: take agent k out of the stack first")
        return {name: self.rows(target)[0] for name, target in pairs}

    def load_one(
        self, pairs: Iterable[tuple[str, np.ndarray]], arrays: dict[str, np.ndarray], remedy: str = CHECKPOINT
    ) -> None:
        """Put a single agent's ``arrays`` (as :meth:`arrays_of_one` gave them) into the named arrays, each checked:
        one missing or of another shape is a one-line error ending in ``remedy``."""
        for name, target in self.arrays_of_one(pairs).items():
            if name not in arrays or arrays[name].shape != target.shape:
                found = f", not {arrays[name].shape}" if name in arrays else ""
                raise ValueError(f"the checkpoint lacks {name!r} of shape {target.shape}{found}: {remedy}")
            target[...] = arrays[name]

    @classmethod
    def over(cls, items: Any) -> Stack:
        """The stack of one agent per item of a list (generators, say), or a single agent for one item that is not a
        list; its seeds are then the positions."""
        return cls(list(range(len(items))) if isinstance(items, list) else 0)
