"""A ring replay buffer (chapter 05): the last ``capacity`` transitions, sampled uniformly.

DDPG stores every transition ``(s, a, r, s', terminated)`` and learns from random minibatches
of them, which breaks the correlation between consecutive steps.  Only ``terminated`` (the
task ended, e.g. success) stops bootstrapping; a time-limit truncation does not (chapter 05).
"""

from __future__ import annotations

import numpy as np

FIELDS = ("obs", "act", "rew", "next_obs", "terminated")


class ReplayBuffer:
    """Fixed-size storage of transitions as arrays; the oldest is overwritten when full."""

    def __init__(self, capacity: int, obs_dim: int, act_dim: int, dtype=np.float32) -> None:
        if int(capacity) < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity!r}")
        self.capacity = int(capacity)
        self.obs = np.zeros((self.capacity, obs_dim), dtype=dtype)
        self.act = np.zeros((self.capacity, act_dim), dtype=dtype)
        self.rew = np.zeros(self.capacity, dtype=dtype)
        self.next_obs = np.zeros((self.capacity, obs_dim), dtype=dtype)
        self.terminated = np.zeros(self.capacity, dtype=dtype)
        self.ptr = 0  # where the next transition goes
        self.size = 0  # how many are stored

    def add(self, obs, act, rew: float, next_obs, terminated: bool) -> None:
        """Store one transition (overwriting the oldest once full)."""
        i = self.ptr
        self.obs[i], self.act[i], self.rew[i] = obs, act, rew
        self.next_obs[i], self.terminated[i] = next_obs, float(terminated)
        self.ptr = (self.ptr + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """A uniform random minibatch (with replacement) as a dict of arrays."""
        if self.size == 0:
            raise ValueError("the replay buffer is empty: add transitions before sampling")
        idx = rng.integers(0, self.size, size=batch_size)
        return {name: getattr(self, name)[idx] for name in FIELDS}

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
        self.ptr, self.size = (int(v) for v in state["replay_ptr_size"])
