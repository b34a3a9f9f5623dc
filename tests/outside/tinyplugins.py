"""An exploration kind and an arm from outside the package, declared by entry points (``tests/test_front_door.py``)."""

from __future__ import annotations

import numpy as np

from twolink_edu.envs import TaskVariant
from twolink_edu.noise import Exploration


class UniformExploration(Exploration):
    """Uniform action noise in ``[-0.3, 0.3]``: one subclass of the interface."""

    additive = True

    def sample(self, k: int, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-0.3, 0.3, self.act_dim)

    def sigmas(self) -> list[float]:
        return [0.3 / np.sqrt(3.0)] * self.agents


LONG = TaskVariant.of(l2=150.0)
"""An arm whose forearm is longer than its upper arm: its workspace has an inner hole of radius 50."""
