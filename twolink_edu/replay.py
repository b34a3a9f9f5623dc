"""A ring replay buffer (chapter 05): the last ``capacity`` transitions, sampled uniformly.

DDPG stores every transition ``(s, a, r, s', terminated)`` and learns from random minibatches
of them, which breaks the correlation between consecutive steps.  Only ``terminated`` (the
task ended, e.g. success) stops bootstrapping; a time-limit truncation does not (chapter 05).
"""

from __future__ import annotations

import copy

import numpy as np

FIELDS = ("obs", "act", "rew", "next_obs", "terminated")


class ReplayBuffer:
    """Fixed-size storage of transitions as arrays; the oldest is overwritten when full.

    ``agents=K`` keeps ``K`` independent buffers in one set of arrays (shape ``(K, capacity, ...)``),
    one per agent of a stack (chapter 08): ``add`` takes one transition per agent, ``sample`` a
    list of ``K`` generators and returns ``(K, batch, ...)`` arrays, agent ``k``'s drawn by its own
    generator exactly as its own buffer would.
    """

    def __init__(self, capacity: int, obs_dim: int, act_dim: int, dtype=np.float32, agents: int | None = None) -> None:
        if int(capacity) < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity!r}")
        self.capacity = int(capacity)
        self.agents = agents
        lead = () if agents is None else (int(agents),)
        self.obs = np.zeros((*lead, self.capacity, obs_dim), dtype=dtype)
        self.act = np.zeros((*lead, self.capacity, act_dim), dtype=dtype)
        self.rew = np.zeros((*lead, self.capacity), dtype=dtype)
        self.next_obs = np.zeros((*lead, self.capacity, obs_dim), dtype=dtype)
        self.terminated = np.zeros((*lead, self.capacity), dtype=dtype)
        self.ptr = 0  # where the next transition goes
        self.size = 0  # how many are stored

    def add(self, obs, act, rew, next_obs, terminated) -> None:
        """Store one transition (one per agent for a stack), overwriting the oldest once full."""
        i = self.ptr
        self.obs[..., i, :], self.act[..., i, :], self.rew[..., i] = obs, act, rew
        self.next_obs[..., i, :], self.terminated[..., i] = next_obs, terminated
        self.ptr = (self.ptr + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator | list[np.random.Generator]) -> dict[str, np.ndarray]:
        """A uniform random minibatch (with replacement) as a dict of arrays (a stack: one generator per agent)."""
        if self.size == 0:
            raise ValueError("the replay buffer is empty: add transitions before sampling")
        if self.agents is None:
            idx = rng.integers(0, self.size, size=batch_size)
            return {name: getattr(self, name)[idx] for name in FIELDS}
        rows = np.arange(self.agents)[:, None]
        idx = np.stack([r.integers(0, self.size, size=batch_size) for r in rng])
        return {name: getattr(self, name)[rows, idx] for name in FIELDS}

    def select(self, agents: int | list[int]) -> ReplayBuffer:
        """From a stack: agent ``k``'s buffer alone (an int) or a smaller stack (a list); a copy."""
        if self.agents is None:
            raise ValueError("select() picks buffers from a stack; this is a single buffer")
        clone = copy.copy(self)
        clone.agents = None if isinstance(agents, (int, np.integer)) else len(agents)
        for name in FIELDS:
            setattr(clone, name, getattr(self, name)[agents].copy())
        return clone

    def __len__(self) -> int:
        return self.size

    # --- checkpoints -----------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Everything needed to restore the buffer exactly (arrays, pointer, size)."""
        return {**{f"replay_{n}": getattr(self, n) for n in FIELDS}, "replay_ptr_size": np.array([self.ptr, self.size])}

    def load(self, state: dict[str, np.ndarray]) -> None:
        for name in FIELDS:
            stored = state[f"replay_{name}"]
            if stored.shape != getattr(self, name).shape:
                raise ValueError(
                    f"checkpoint replay field {name} has shape {stored.shape}, expected {getattr(self, name).shape}"
                )
            getattr(self, name)[...] = stored
        ptr, size = (int(v) for v in state["replay_ptr_size"])
        if not (0 <= ptr < self.capacity and 0 <= size <= self.capacity):
            raise ValueError(f"replay_ptr_size ({ptr}, {size}) must be a place and a count within the capacity")
        self.ptr, self.size = ptr, size
