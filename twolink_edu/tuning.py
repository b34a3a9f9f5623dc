"""The traditional controllers tuned to an arm (chapter 10, §10.5): a small sweep of each one's gain.

A controller's gain is set on the nominal arm (chapter 02).  On an arm that differs from the model, the
same gain can fail where a smaller one succeeds: with commands that arrive late, a controller that
closes most of its error in one step overshoots, one that closes a fifth of it does not.  To compare
learning with control fairly there, each controller is given its best gain on that arm, found by a
sweep on a **tuning set** apart from the evaluation set that judges it:

* tuning episodes start from ``reset(seed=TUNING_SEED + i)``, evaluation episodes from
  ``reset(seed=EVAL_SEED + i)`` (:mod:`twolink_edu.evaluation`): other targets, other starting poses;
* the gain chosen is the one with the highest success rate on the tuning set, then the highest mean
  return (the first listed on a tie);
* only the gain is tuned: the controller keeps the nominal model (links of 100, no delay).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from twolink_edu.config import EVAL_EPISODES, EVAL_SEED, IK_GAIN, TASK_SPACE_GAIN, TUNING_EPISODES, TUNING_SEED
from twolink_edu.control import IKController, TaskSpaceController
from twolink_edu.evaluation import EvalResult, evaluate
from twolink_edu.task import ReachTask

CONTROLLERS: dict[str, tuple[Callable[..., Any], float]] = {
    "IK controller": (IKController, IK_GAIN),
    "task-space controller": (TaskSpaceController, TASK_SPACE_GAIN),
}
"""The traditional controllers of chapter 02, by the names the verdicts print: each one's class and its default gain."""
GAINS: dict[str, tuple[float, ...]] = {name: (0.1, 0.2, 0.3, 0.5, 1.0) for name in CONTROLLERS}
"""The gains each sweep tries (each default among them: a tuned controller does at least as well on the tuning set)."""


@dataclass(frozen=True)
class Tuned:
    """One controller's sweep on one arm: each gain's result on the tuning set and the gain chosen."""

    name: str
    sweep: Mapping[float, EvalResult]  # gain -> its result on the tuning set
    gain: float  # the one chosen

    @property
    def default(self) -> float:
        return CONTROLLERS[self.name][1]


def controller(name: str, task: ReachTask, gain: float | None = None) -> Callable[[Any], Any]:
    """The controller ``name`` with the model ``task`` and ``gain`` (its default if None)."""
    make, default = CONTROLLERS[name]
    return make(task, gain=default if gain is None else gain)


def tune(
    name: str, env: Any, task: ReachTask, gains: tuple[float, ...] | None = None,
    episodes: int = TUNING_EPISODES, seed: int = TUNING_SEED,
) -> Tuned:  # fmt: skip
    """Sweep controller ``name``'s gain on ``env``'s tuning set (episodes from ``reset(seed=seed + i)``).

    Refuses a tuning set that shares an episode with the evaluation set (seeds ``EVAL_SEED`` to
    ``EVAL_SEED + EVAL_EPISODES - 1``).
    """
    if seed < EVAL_SEED + EVAL_EPISODES and EVAL_SEED < seed + episodes:
        raise ValueError(f"tuning episodes from seed {seed} would share episodes with the evaluation set (seeds "
                         f"{EVAL_SEED}-{EVAL_SEED + EVAL_EPISODES - 1}): tune from seed {TUNING_SEED}")  # fmt: skip
    gains = GAINS[name] if gains is None else gains
    sweep = {g: evaluate(controller(name, task, g), env, episodes=episodes, seed=seed) for g in gains}
    best = max(gains, key=lambda g: (sweep[g].success_rate, sweep[g].mean_return))  # max keeps the first of equals
    return Tuned(name, sweep, best)


def tune_all(env: Any, task: ReachTask, episodes: int = TUNING_EPISODES) -> dict[str, Tuned]:
    """Every controller of :data:`CONTROLLERS` tuned on ``env`` (with the model ``task``), by name."""
    return {name: tune(name, env, task, episodes=episodes) for name in CONTROLLERS}
