"""Evaluating a policy on a fixed, seeded set of episodes, and recording episodes.

Every learner and baseline in the book is compared on the same evaluation set:
episodes ``i = 0 .. n-1`` start from ``env.reset(seed=EVAL_SEED + i)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from twolink_edu.config import EVAL_EPISODES, EVAL_SEED
from twolink_edu.envs import EnvSpec, make_env

Policy = Callable[[np.ndarray], np.ndarray]


class RandomPolicy:
    """Uniformly random actions from the action space, drawn from its own seeded generator."""

    def __init__(self, action_space: gym.spaces.Box, seed: int = 0) -> None:
        self.low, self.high = action_space.low.astype(float), action_space.high.astype(float)
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.rng.uniform(self.low, self.high)


@dataclass
class Episode:
    """One recorded episode: states ``obs`` (T+1), actions, rewards, and the pose ``q``/``target`` (T+1)."""

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    q: np.ndarray
    target: np.ndarray
    success: bool

    @property
    def ret(self) -> float:
        """The undiscounted return."""
        return float(self.rewards.sum())

    @property
    def length(self) -> int:
        return len(self.rewards)


def rollout(env: gym.Env, policy: Policy, seed: int | None = None, options: dict | None = None) -> Episode:
    """Run one episode with ``policy`` and record it (``info`` must carry ``q`` and ``target``)."""
    obs, info = env.reset(seed=seed, options=options)
    record = {"obs": [obs], "actions": [], "rewards": [], "q": [info["q"]], "target": [info["target"]]}
    done, success = False, False
    while not done:
        a = np.asarray(policy(obs))
        obs, r, terminated, truncated, info = env.step(a)
        for key, value in (("obs", obs), ("actions", a), ("rewards", r), ("q", info["q"]), ("target", info["target"])):
            record[key].append(value)
        done, success = terminated or truncated, bool(info["is_success"])
    return Episode(**{k: np.asarray(v) for k, v in record.items()}, success=success)


@dataclass
class EvalResult:
    """Returns, lengths and successes over an evaluation set, with their summaries."""

    returns: np.ndarray
    lengths: np.ndarray
    successes: np.ndarray

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    @property
    def success_rate(self) -> float:
        return float(self.successes.mean())

    @property
    def mean_steps_to_success(self) -> float:
        """Mean episode length over the successful episodes (NaN if none succeeded)."""
        return float(self.lengths[self.successes].mean()) if self.successes.any() else float("nan")

    def summary(self) -> str:
        steps = self.mean_steps_to_success
        shown = f"{steps:6.1f}" if np.isfinite(steps) else "     —"  # no episode succeeded
        return (
            f"mean return {self.mean_return:7.2f}   success {100 * self.success_rate:5.1f}%   "
            f"steps to success {shown}   ({len(self.returns)} episodes)"
        )


def evaluate(policy: Policy, env: EnvSpec, episodes: int = EVAL_EPISODES, seed: int = EVAL_SEED) -> EvalResult:
    """Run ``policy`` on the evaluation set: episode ``i`` starts from ``reset(seed=seed + i)``."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env = make_env(env)
    results = [rollout(env, policy, seed=seed + i) for i in range(episodes)]
    return EvalResult(
        returns=np.array([e.ret for e in results]),
        lengths=np.array([e.length for e in results]),
        successes=np.array([e.success for e in results]),
    )
