"""The paper's kinematic two-link arm as a Gymnasium environment, scalar and vectorised.

Each step turns the joints by ``a * delta_q`` (``delta_q = 0.1`` rad, the paper's
"rotation speed 1"): ``q <- wrap(q + a * delta_q)``.  Both :class:`ReachEnv` and
:class:`ReachVectorEnv` step the same :class:`KinematicArms` (N arms held as arrays),
so N scalar environments and one vectorised environment with the same seeds give the
same numbers.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from twolink_edu.config import FIXED_TARGET
from twolink_edu.envs.task import ACT_SIZE, ReachTask
from twolink_edu.kinematics import forward_kinematics, wrap_angle

TARGET_MODES = ("random", "fixed")


def observation_space(task: ReachTask) -> gym.spaces.Box:
    """The Box of the 7-value state: six coordinates scaled by the reach, and the inside flag."""
    bound = 2.0 * task.reach / task.reach_scale  # |p - g| <= reach + |g| <= 2 reach
    low = np.array([-bound] * 6 + [0.0], dtype=np.float32)
    high = np.array([bound] * 6 + [1.0], dtype=np.float32)
    return gym.spaces.Box(low, high, dtype=np.float32)


def action_space() -> gym.spaces.Box:
    """Joint rates in [-1, 1]^2 (multiplied by ``delta_q`` per step)."""
    return gym.spaces.Box(-1.0, 1.0, shape=(ACT_SIZE,), dtype=np.float32)


class KinematicArms:
    """N kinematic arms with their targets, hold counters and step counters, as arrays.

    The one implementation of the kinematic arm's dynamics; the Gymnasium classes below
    only adapt it to the scalar and the vector API.
    """

    def __init__(self, n: int, task: ReachTask, target_mode: str = "random", target: Any = None) -> None:
        if target_mode not in TARGET_MODES:
            raise ValueError(f"target_mode must be one of {TARGET_MODES}, got {target_mode!r}")
        if target is not None and target_mode != "fixed":
            raise ValueError("a target was given but target_mode is 'random': pass target_mode='fixed' to use it")
        self.task = task
        self.fixed_target = None
        if target_mode == "fixed":
            self.fixed_target = task.check_target(FIXED_TARGET if target is None else target)
        self.n = n
        self.q = np.zeros((n, 2))
        self.g = np.zeros((n, 2))
        self.hold = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)

    def reset(self, i: int, rng: np.random.Generator, options: dict | None) -> None:
        """Start a new episode for arm ``i``, drawing from ``rng``."""
        self.g[i], self.q[i] = self.task.draw_start(rng, self.fixed_target, options)
        self.hold[i] = 0
        self.t[i] = 0

    def observe(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Observation and info of every arm in its present pose (used after a reset)."""
        p_elbow, p_tip = forward_kinematics(self.q, self.task.l1, self.task.l2)
        inside = self.task.is_inside(p_tip, self.g)
        obs = self.task.observe(p_elbow, p_tip, self.g, inside)
        distance = np.hypot(p_tip[:, 0] - self.g[:, 0], p_tip[:, 1] - self.g[:, 1])
        info = {
            "distance": distance,
            "inside": inside,
            "hold": self.hold.copy(),
            "is_success": np.zeros(self.n, dtype=bool),
        }
        return obs, self._with_pose(info)

    def step(self, a: np.ndarray) -> tuple[np.ndarray, ...]:
        """Move every arm by the (checked, clipped) rates ``a`` of shape (n, 2)."""
        self.q = wrap_angle(self.q + a * self.task.delta_q)
        self.t += 1
        p_elbow, p_tip = forward_kinematics(self.q, self.task.l1, self.task.l2)
        obs, reward, terminated, truncated, self.hold, info = self.task.outcome(
            p_elbow, p_tip, self.g, self.hold, self.t
        )
        return obs, reward, terminated, truncated, self._with_pose(info)

    def _with_pose(self, info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        info["q"] = self.q.copy()
        info["target"] = self.g.copy()
        return info


class ReachEnv(gym.Env):
    """Reach a square target with the tip of a planar two-link arm (``twolink_edu/Reach-v0``).

    Parameters
    ----------
    render_mode : None or "rgb_array"
        ``"rgb_array"`` draws the arm with matplotlib (no window needed).
    target_mode : "random" or "fixed"
        ``"random"`` draws a new target centre uniformly in ``[-100, 100]^2`` each episode;
        ``"fixed"`` keeps ``target`` (default ``config.FIXED_TARGET``).
    target : (x, y), optional
        The fixed target centre.
    task : ReachTask, optional
        Task parameters (link lengths, step size, reward and episode rules).

    Reset options: ``{"target": (x, y)}`` and/or ``{"q": (q1, q2)}`` fix this episode's
    target or start angles.  ``info`` carries ``distance``, ``inside``, ``hold``,
    ``is_success``, ``q`` and ``target``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        render_mode: str | None = None,
        target_mode: str = "random",
        target: Any = None,
        task: ReachTask | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.task = task or ReachTask()
        self.arms = KinematicArms(1, self.task, target_mode, target)
        self.observation_space = observation_space(self.task)
        self.action_space = action_space()
        self._needs_reset = True

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.arms.reset(0, self.np_random, options)
        self._needs_reset = False
        obs, info = self.arms.observe()
        return obs[0], _first(info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and again after an episode ends")
        a = self.task.check_action(action)
        obs, reward, terminated, truncated, info = self.arms.step(a[None])
        terminated, truncated = bool(terminated[0]), bool(truncated[0])
        self._needs_reset = terminated or truncated
        return obs[0], float(reward[0]), terminated, truncated, _first(info)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from twolink_edu.drawing import render_rgb

        return render_rgb(self.arms.q[0], self.arms.g[0], self.task)

    @property
    def q(self) -> np.ndarray:
        """Present joint angles (a copy)."""
        return self.arms.q[0].copy()

    @property
    def target(self) -> np.ndarray:
        """Present target centre (a copy)."""
        return self.arms.g[0].copy()


def _first(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """The info of arm 0 as plain Python values (arrays for vectors)."""
    return {k: (v[0].item() if v[0].ndim == 0 else v[0]) for k, v in info.items()}


class ReachVectorEnv(VectorEnv):
    """``num_envs`` kinematic arms stepped as arrays (Gymnasium ``VectorEnv`` conventions).

    Autoreset mode is ``SAME_STEP``: an arm whose episode ends is reset within the same
    ``step``; the observation returned is the new episode's first one and the last one of
    the old episode is in ``info["final_obs"]`` (a float array of shape ``(num_envs, 7)``,
    valid where ``info["_final_obs"]``), its info in ``info["final_info"]``.
    ``reset(seed=s)`` seeds arm ``i`` with ``s + i``, as ``SyncVectorEnv`` does, so arm
    ``i`` repeats a scalar :class:`ReachEnv` reset with seed ``s + i`` number for number.
    ``options={"reset_mask": mask}`` resets only the masked arms.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(
        self, num_envs: int, target_mode: str = "random", target: Any = None, task: ReachTask | None = None
    ) -> None:
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        self.num_envs = int(num_envs)
        self.task = task or ReachTask()
        self.arms = KinematicArms(self.num_envs, self.task, target_mode, target)
        self.single_observation_space = observation_space(self.task)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._needs_reset = True

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        mask = np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)")
        seeds = _seeds(seed, self.num_envs)
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self.rngs[i] = seeding.np_random(seeds[i])[0]
            self.arms.reset(i, self.rngs[i], options)
        self._needs_reset = False
        obs, info = self.arms.observe()
        return obs, _with_masks(info)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        a = self.task.check_action(actions, self.num_envs)
        obs, reward, terminated, truncated, info = self.arms.step(a)
        done = terminated | truncated
        info = _with_masks({k: v.copy() for k, v in info.items()})  # own arrays: resets below must not touch results
        if np.any(done):
            info["final_obs"] = obs.copy()
            info["_final_obs"] = done.copy()
            info["final_info"] = _with_masks({k: v.copy() for k, v in info.items() if not k.startswith("_")}, done)
            info["_final_info"] = done.copy()
            for i in np.flatnonzero(done):
                self.arms.reset(i, self.rngs[i], None)
            new_obs, new_info = self.arms.observe()
            obs[done] = new_obs[done]
            for key, value in new_info.items():
                info[key][done] = value[done]  # the reset arms report their new episode, as SyncVectorEnv does
        return obs, reward, terminated, truncated, info


def _seeds(seed: int | list[int | None] | None, n: int) -> list[int | None]:
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"a list of seeds must have one seed per arm ({n}), got {len(seeds)}")
    return seeds


def _with_masks(info: dict[str, np.ndarray], mask: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Add Gymnasium's ``_key`` masks (which arms have each key) to a vector info."""
    n = len(next(iter(info.values())))
    mask = np.ones(n, dtype=bool) if mask is None else mask
    return {**info, **{f"_{k}": mask.copy() for k in info}}
