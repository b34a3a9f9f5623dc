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
    """One recorded episode: states ``obs`` (T+1), actions, rewards, and the pose ``q``/``target`` (T+1).

    ``q``, ``target`` and ``success`` come from the arm's ``info``; on an env that does not report
    them (any other Gymnasium env) they are None.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    q: np.ndarray | None
    target: np.ndarray | None
    success: bool | None

    @property
    def ret(self) -> float:
        """The undiscounted return."""
        return float(self.rewards.sum())

    @property
    def length(self) -> int:
        return len(self.rewards)


POSE = ("q", "target")
"""What the arms' ``info`` says of the pose, recorded with each step where the env reports it."""


def rollout(env: gym.Env, policy: Policy, seed: int | None = None, options: dict | None = None) -> Episode:
    """Run one episode with ``policy`` and record it (the pose and success too, where ``info`` carries them)."""
    obs, info = env.reset(seed=seed, options=options)
    pose = [k for k in POSE if k in info]
    record = {"obs": [obs], "actions": [], "rewards": [], **{k: [info[k]] for k in pose}}
    done, success = False, None
    while not done:
        a = np.asarray(policy(obs))
        obs, r, terminated, truncated, info = env.step(a)
        for key, value in (("obs", obs), ("actions", a), ("rewards", r), *((k, info.get(k)) for k in pose)):
            record[key].append(value)
        done = terminated or truncated
        success = bool(info["is_success"]) if "is_success" in info else None
    return Episode(**{k: np.asarray(v) for k, v in record.items()}, **{k: None for k in POSE if k not in pose},
                   success=success)  # fmt: skip


@dataclass
class EvalResult:
    """Returns, lengths and successes over an evaluation set, with their summaries.

    ``successes`` is None on an env whose ``info`` has no ``is_success``: then only the returns and
    lengths are summarised (the success columns are the reaching task's).
    """

    returns: np.ndarray
    lengths: np.ndarray
    successes: np.ndarray | None

    @property
    def mean_return(self) -> float:
        return float(self.returns.mean())

    @property
    def success_rate(self) -> float:
        """The share of successful episodes (NaN on an env that does not report success)."""
        return float("nan") if self.successes is None else float(self.successes.mean())

    @property
    def mean_steps_to_success(self) -> float:
        """Mean episode length over the successful episodes (NaN if none succeeded, or success is not reported)."""
        if self.successes is None or not self.successes.any():
            return float("nan")
        return float(self.lengths[self.successes].mean())

    def summary(self) -> str:
        episodes = f"({len(self.returns)} episodes)"
        if self.successes is None:
            return f"mean return {self.mean_return:7.2f}   mean length {self.lengths.mean():6.1f}   {episodes}"
        steps = self.mean_steps_to_success
        shown = f"{steps:6.1f}" if np.isfinite(steps) else "     —"  # no episode succeeded
        return (
            f"mean return {self.mean_return:7.2f}   success {100 * self.success_rate:5.1f}%   "
            f"steps to success {shown}   {episodes}"
        )


def evaluate(policy: Policy, env: EnvSpec, episodes: int = EVAL_EPISODES, seed: int = EVAL_SEED) -> EvalResult:
    """Run ``policy`` on the evaluation set: episode ``i`` starts from ``reset(seed=seed + i)``."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env = make_env(env)
    results = [rollout(env, policy, seed=seed + i) for i in range(episodes)]
    reported = all(e.success is not None for e in results)
    return EvalResult(
        returns=np.array([e.ret for e in results]),
        lengths=np.array([e.length for e in results]),
        successes=np.array([e.success for e in results]) if reported else None,
    )
