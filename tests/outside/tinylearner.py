"""A learner from outside the package: random actions, with the whole surface a learner offers.

``tests/test_front_door.py`` declares it by an entry point and trains, stores, re-scores and evaluates it through
the command line, as a contributor's own package would.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

from twolink_edu.algos.common import History
from twolink_edu.envs import make_env

FIELDS = ("return", "length", "success", "steps", "wall_time")


@dataclasses.dataclass(frozen=True)
class Config:
    scale: float = 1.0
    """How far from zero the actions go (a fraction of the bound)."""

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, record: dict) -> Config:
        return cls(**record)


class Agent:
    def __init__(self, cfg: Config, space: gym.spaces.Box, seed: int = 0) -> None:
        self.cfg, self.space, self.seed = cfg, space, seed
        self.centre = np.zeros(space.shape)
        self.history = History(FIELDS)

    @classmethod
    def new(cls, env, cfg: Config, seed: int = 0) -> Agent:
        return cls(cfg, make_env(env).action_space, seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(self.centre, self.space.low, self.space.high)

    def weights(self) -> dict[str, np.ndarray]:
        return {"centre": self.centre.copy()}

    def set_weights(self, weights: dict[str, np.ndarray]) -> None:
        if weights.get("centre", np.zeros(0)).shape != self.centre.shape:
            raise ValueError("the weights do not fit this agent")
        self.centre = np.array(weights["centre"], dtype=float)

    def save(self, path) -> Path:
        np.savez(path, centre=self.centre, record=json.dumps({"cfg": self.cfg.as_dict(), "seed": self.seed}))
        return Path(path)

    @classmethod
    def load(cls, path) -> Agent:
        raise ValueError("this learner keeps no files of its own")


def train(env, cfg: Config | None = None, seed: int = 0, episodes: int = 1, progress: bool = False, **kw) -> Agent:
    cfg = cfg or Config()
    env = make_env(env)
    agent, rng, steps = Agent(cfg, env.action_space, seed), np.random.default_rng(seed), 0
    agent.centre = cfg.scale * rng.uniform(env.action_space.low, env.action_space.high)
    for episode in range(episodes):
        env.reset(seed=seed * 1000 + episode)
        done, ret, length, info = False, 0.0, 0, {}
        while not done:
            _, r, terminated, truncated, info = env.step(agent.act(None))
            done, ret, length, steps = terminated or truncated, ret + r, length + 1, steps + 1
        agent.history.append(**{"return": ret, "length": length, "success": info.get("is_success", False),
                                "steps": steps, "wall_time": 0.0})  # fmt: skip
    return agent
