"""The arms as goal-conditioned envs, in Gymnasium-Robotics' convention, for hindsight replay.

A :class:`GoalReachEnv` is one of the package's arms whose observation is a ``Dict``:

* ``observation`` -- what the arm is, whatever the goal: elbow and tip scaled by ``reach_scale`` (the paper's state
  without the goal), in space with the base's heading ``(cos q1, sin q1)``; float32;
* ``achieved_goal`` -- where the tip is, in the arm's units (float64, as the task computes it);
* ``desired_goal`` -- the target's centre, in the same units.

``compute_reward(achieved_goal, desired_goal, info)`` is the step's reward, bit for bit, for one goal or a batch
(``info`` one dict, a sequence of dicts, or a dict of arrays), and ``compute_terminated`` its termination: a
relabelled goal gets the reward and the end the arm would have given had it been the target.

The dense reward is the package's, Eqs. 14-16 (:meth:`twolink_edu.task.ReachTask.reward`), and its +10 pays when
the tip has stayed inside for ``hold_steps`` steps: more than the two goals tell.  The step's ``info`` therefore
carries the box that holds the tip's last ``hold_steps`` positions, ``hold_low`` and ``hold_high`` (per axis;
-inf and inf until the episode has that many): the hold is complete for a goal ``g`` exactly when that box lies
inside the target square around ``g`` -- the same comparison, in floating point too, as ``hold >= hold_steps`` of
the task, and the same for any goal put in ``g``'s place.  The sparse reward (``...GoalSparse-v0``) is -1 until the
tip is inside the target and 0 inside it (the HER paper's binary reward, §4.1), and needs no ``info``; the episode
rules are the task's in both (success, and the end, after a hold of ``hold_steps``).  Stable-Baselines3's
``HerReplayBuffer`` passes the stored ``info`` on with ``replay_buffer_kwargs=dict(copy_info_dict=True)``: the dense
reward needs it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.envs.base import ArmEnv

REWARDS = ("dense", "sparse")
HOLD_INFO = ("hold_low", "hold_high")
"""What of a step's ``info`` the hold test reads: the box around the tip's last ``hold_steps`` positions."""


class GoalReachEnv(gym.Env):
    """An arm (an :class:`~twolink_edu.envs.base.ArmEnv`) as a goal env; ``reward`` "dense" (Eqs. 14-16) or
    "sparse" (-1 outside the target, 0 inside).  Reset options, rendering and episode rules are the arm's."""

    def __init__(self, arm: ArmEnv, reward: str = "dense") -> None:
        if not isinstance(arm, ArmEnv):
            raise ValueError(f"a goal env is made of one of the package's arms (an ArmEnv), got {type(arm).__name__}")
        if reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {reward!r}")
        if arm.task.refund_broken_holds:
            raise ValueError("the sound reward pays back a broken hold's +1s: it is not a function of the goals")
        self.arm, self.reward, self.task = arm, reward, arm.task
        self.metadata, self.render_mode, self.action_space = arm.metadata, arm.render_mode, arm.action_space
        task = self.task
        state = 2 * task.dims + (2 if task.dims == 3 else 0)
        bound = 2.0 * task.reach  # the tip is within reach of the base; the physical arms' joints give a little
        goal = gym.spaces.Box(-bound, bound, shape=(task.dims,), dtype=np.float64)
        scaled = bound / task.reach_scale
        self.observation_space = gym.spaces.Dict(
            {
                "observation": gym.spaces.Box(-scaled, scaled, (state,), np.float32),
                "achieved_goal": goal,
                "desired_goal": goal,
            }
        )
        self.goal_scale = task.reach_scale
        """The unit a network sees the goals in (:class:`~twolink_edu.her.GoalInput`): the state's, ``reach_scale``."""
        self.reward_info = dict.fromkeys(HOLD_INFO, task.dims)
        """The entries of ``info`` that :meth:`compute_reward` and :meth:`compute_terminated` read, with their sizes
        (what a replay keeps of each step to relabel it)."""
        self._tips = np.zeros((task.hold_steps, task.dims))  # the tip's last positions, a ring
        self._t = 0

    @property
    def np_random(self) -> np.random.Generator:
        """The arm's generator: it draws the episodes (what a checkpoint keeps of the env)."""
        return self.arm.np_random

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        self.arm.np_random = value

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        super().reset(seed=seed)
        _, info = self.arm.reset(seed=seed, options=options)
        self._t = 0
        return self._observe(), self._with_hold(info)

    def step(self, action: Any) -> tuple[dict, float, bool, bool, dict]:
        _, _, terminated, truncated, info = self.arm.step(action)
        obs = self._observe()
        self._tips[self._t % len(self._tips)] = obs["achieved_goal"]
        self._t += 1
        info = self._with_hold(info)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> float | np.ndarray:
        """The reward of a step that reached ``achieved_goal`` with the target at ``desired_goal`` (each ``(dims,)``
        or ``(N, dims)``): dense, Eqs. 14-16; sparse, -1 outside the target and 0 inside (HER §4.1)."""
        p, g = np.asarray(achieved_goal, dtype=float), np.asarray(desired_goal, dtype=float)
        inside = self.task.is_inside(p, g)
        if self.reward == "sparse":
            r = np.where(inside, 0.0, -1.0)
        else:
            r = self.task.reward(self.task.distance(p, g), inside, self.compute_terminated(p, g, info))
        return r[()] if r.ndim == 0 else r

    def compute_terminated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool | np.ndarray:
        """Whether the hold is complete for the goal ``desired_goal``: the box of the tip's last ``hold_steps``
        positions (``info``) inside its target, ``|p - g| <= target_size / 2`` for each of them (the task's test)."""
        low, high = (hold_box(info, key) for key in HOLD_INFO)
        g, h = np.asarray(desired_goal, dtype=float), self.task.target_size / 2.0
        held = np.all(high - g <= h, axis=-1) & np.all(g - low <= h, axis=-1)
        return held[()] if held.ndim == 0 else held

    def compute_truncated(self, achieved_goal: Any, desired_goal: Any, info: Any) -> bool | np.ndarray:
        """Never for a goal: only the time limit truncates (``gym.make``'s ``TimeLimit``)."""
        return np.zeros(np.shape(desired_goal)[:-1], dtype=bool)[()]

    def render(self) -> np.ndarray | None:
        return self.arm.render()

    def close(self) -> None:
        self.arm.close()
        super().close()

    def _observe(self) -> dict[str, np.ndarray]:
        p_elbow, p_tip = (x[0] for x in self.arm.arms.positions())
        parts = [p_elbow / self.task.reach_scale, p_tip / self.task.reach_scale]
        if self.task.dims == 3:
            q1 = self.arm.arms.q[0, 0]
            parts.append(np.array([np.cos(q1), np.sin(q1)]))
        state = np.concatenate(parts).astype(np.float32)
        return {"observation": state, "achieved_goal": p_tip.copy(), "desired_goal": self.arm.target}

    def _with_hold(self, info: dict) -> dict:
        if self._t < len(self._tips):  # fewer positions than a hold: a box without bounds, inside no target
            return {**info, "hold_low": np.full(self.task.dims, -np.inf), "hold_high": np.full(self.task.dims, np.inf)}
        return {**info, "hold_low": self._tips.min(axis=0), "hold_high": self._tips.max(axis=0)}


def hold_box(info: Any, key: str) -> np.ndarray:
    """``info[key]`` of one step (a dict), or of a batch (a sequence of dicts, or a dict of arrays), as an array."""
    try:
        if isinstance(info, Mapping):
            return np.asarray(info[key], dtype=float)
        return np.stack([np.asarray(i[key], dtype=float) for i in info])
    except (KeyError, TypeError, IndexError):
        raise ValueError(
            f"the hold's end (the dense reward's +10, and termination) needs info[{key!r}] of the step, the box of the "
            "tip's last positions; Stable-Baselines3's HerReplayBuffer passes it with "
            "replay_buffer_kwargs=dict(copy_info_dict=True)"
        ) from None


@dataclass(frozen=True)
class GoalArm:
    """One goal env as Gymnasium knows it: its id, the arm's entry point (an arm without a time limit of its own)
    and the reward."""

    id: str
    arm: Callable[..., ArmEnv]
    reward: str

    def make(self, **kwargs: Any) -> GoalReachEnv:
        """``gym.make``'s entry point: the arm (``task``, ``target_mode``, ``render_mode``... go to it), a goal env."""
        return GoalReachEnv(self.arm(**kwargs), self.reward)


def goal_arms(arms: Sequence[tuple[str, Callable[..., ArmEnv]]]) -> tuple[GoalArm, ...]:
    """For each arm ``(id, entry point)``, e.g. ``twolink_edu/Reach-v0``: ``ReachGoal-v0``, ``ReachGoalSparse-v0``."""
    rows = []
    for arm_id, make in arms:
        name, version = arm_id.rsplit("-", 1)
        rows += [
            GoalArm(f"{name}Goal{kind}-{version}", make, reward)
            for kind, reward in (("", "dense"), ("Sparse", "sparse"))
        ]
    return tuple(rows)
