"""What every arm environment shares: episode bookkeeping over N arms, and the Gymnasium ``Env``.

An *arms* object holds N arms with their targets, hold counters and step counters. Its
subclasses say only how a joint command moves an arm: :class:`~twolink_edu.envs.kinematic.KinematicArms`
(``q <- q + a * delta_q``, the paper's arm) and :class:`~twolink_edu.envs.physics.PhysicsArms`
(pymunk bodies driven by motors).  State, reward and episode rules come from one
:class:`~twolink_edu.task.ReachTask`, so every arm obeys the same rules.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.config import FIXED_TARGET
from twolink_edu.task import ReachTask

TARGET_MODES = ("random", "fixed")


def observation_space(task: ReachTask) -> gym.spaces.Box:
    """The Box of the state: elbow, tip and base relative to the target (scaled by the reach), in space the base's
    heading, and the inside flag."""
    bound = 2.0 * task.reach / task.reach_scale  # |p - g| <= reach + |g| <= 2 reach
    heading = [1.0, 1.0] if task.dims == 3 else []
    low = np.array([-bound] * 3 * task.dims + [-h for h in heading] + [0.0], dtype=np.float32)
    high = np.array([bound] * 3 * task.dims + heading + [1.0], dtype=np.float32)
    return gym.spaces.Box(low, high, dtype=np.float32)


def action_space(task: ReachTask) -> gym.spaces.Box:
    """Joint rates in [-1, 1]^joints (a full rate turns a joint by ``delta_q`` per step)."""
    return gym.spaces.Box(-1.0, 1.0, shape=(task.joints,), dtype=np.float32)


def check_physics(
    gravity: float, max_torque: float, link_masses: Any, substeps: int, step_time: float
) -> tuple[float, float, np.ndarray, int, float]:
    """The physical arms' shared options, checked and converted (one clear error for a bad one)."""
    if not np.isfinite(gravity):
        raise ValueError(f"gravity must be a finite number, got {gravity!r}")
    if not (np.isfinite(max_torque) and max_torque > 0):
        raise ValueError(f"max_torque must be a positive finite number, got {max_torque!r}")
    masses = np.asarray(link_masses, dtype=float)
    if masses.shape != (2,) or not np.all(np.isfinite(masses) & (masses > 0)):
        raise ValueError(f"link_masses must be two positive numbers, got {link_masses!r}")
    if isinstance(substeps, bool) or not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
        raise ValueError(f"substeps must be a whole number >= 1, got {substeps!r}")
    if not (np.isfinite(step_time) and step_time > 0):
        raise ValueError(f"step_time must be a positive number of seconds, got {step_time!r}")
    return float(gravity), float(max_torque), masses, int(substeps), float(step_time)


class Arms:
    """N arms, their targets ``g``, hold counters and step counters, as arrays.

    Subclasses implement :meth:`place` (put arm ``i`` at joint angles ``q``), :meth:`move`
    (apply checked, clipped rates ``a`` of shape (n, joints) for one step), :meth:`positions`
    (elbow and tip, each (n, dims)) and the property ``q`` (joint angles, (n, joints)).
    """

    def __init__(self, n: int, task: ReachTask, target_mode: str = "random", target: Any = None) -> None:
        if target_mode not in TARGET_MODES:
            raise ValueError(f"target_mode must be one of {TARGET_MODES}, got {target_mode!r}")
        if target is not None and target_mode != "fixed":
            raise ValueError("a target was given but target_mode is 'random': pass target_mode='fixed' to use it")
        self.task = task
        self.fixed_target = None
        if target_mode == "fixed":
            default = FIXED_TARGET if task.dims == 2 else (*FIXED_TARGET, 0.0)  # in space: at the shoulder's height
            self.fixed_target = task.check_target(default if target is None else target)
        self.n = n
        self.g = np.zeros((n, task.dims))
        self.hold = np.zeros(n, dtype=np.int64)
        self.t = np.zeros(n, dtype=np.int64)

    # --- what a subclass provides ---------------------------------------------------
    q: np.ndarray

    def place(self, i: int, q: np.ndarray) -> None:
        raise NotImplementedError

    def move(self, a: np.ndarray) -> None:
        raise NotImplementedError

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    # --- the shared bookkeeping -----------------------------------------------------
    def reset(self, i: int, rng: np.random.Generator, options: dict | None) -> None:
        """Start a new episode for arm ``i``, drawing target and start angles from ``rng``."""
        self.g[i], q = self.task.draw_start(rng, self.fixed_target, options)
        self.place(i, q)
        self.hold[i] = 0
        self.t[i] = 0

    def observe(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Observation and info of every arm in its present pose (used after a reset)."""
        p_elbow, p_tip = self.positions()
        inside = self.task.is_inside(p_tip, self.g)
        obs = self.task.observe(p_elbow, p_tip, self.g, inside, self._heading_q())
        distance = self.task.distance(p_tip, self.g)
        success = np.zeros(self.n, dtype=bool)
        return obs, self._with_pose(
            {"distance": distance, "inside": inside, "hold": self.hold.copy(), "is_success": success}
        )

    def step(self, a: np.ndarray) -> tuple[np.ndarray, ...]:
        """Move every arm by the (checked, clipped) rates ``a`` of shape (n, joints) and score the step."""
        self.move(a)
        self.t += 1
        p_elbow, p_tip = self.positions()
        obs, reward, terminated, truncated, self.hold, info = self.task.outcome(
            p_elbow, p_tip, self.g, self.hold, self.t, self._heading_q()
        )
        return obs, reward, terminated, truncated, self._with_pose(info)

    def _heading_q(self) -> np.ndarray | None:
        """The joint angles the spatial arm's state needs (its heading); None for the planar arm's."""
        return self.q if self.task.dims == 3 else None

    def _with_pose(self, info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        info["q"] = self.q.copy()
        info["target"] = self.g.copy()
        return info


class ArmEnv(gym.Env):
    """One arm as a Gymnasium environment; subclasses build ``self.arms`` and draw frames.

    Reset options: ``{"target": (x, y)}`` and/or ``{"q": (q1, q2)}`` fix this episode's
    target or start angles.  ``info`` carries ``distance``, ``inside``, ``hold``,
    ``is_success``, ``q`` and ``target``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(self, arms: Arms, render_mode: str | None = None) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.arms = arms
        self.task = arms.task
        self.observation_space = observation_space(self.task)
        self.action_space = action_space(self.task)
        self._needs_reset = True
        self._window = None  # the matplotlib image of render_mode="human"

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.arms.reset(0, self.np_random, options)
        self._needs_reset = False
        obs, info = self.arms.observe()
        if self.render_mode == "human":
            self._show()
        return obs[0], _first(info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and again after an episode ends")
        a = self.task.check_action(action)
        obs, reward, terminated, truncated, info = self.arms.step(a[None])
        terminated, truncated = bool(terminated[0]), bool(truncated[0])
        self._needs_reset = terminated or truncated
        if self.render_mode == "human":
            self._show()
        return obs[0], float(reward[0]), terminated, truncated, _first(info)

    def render(self) -> np.ndarray | None:
        """``rgb_array``: the frame; ``human``: draw it in a matplotlib window (done at every step too)."""
        if self.render_mode == "rgb_array":
            return self.frame()
        if self.render_mode == "human":
            self._show()
        return None

    def _show(self) -> None:
        """Draw the present frame in a matplotlib figure, shown where the backend has windows."""
        import matplotlib.pyplot as plt

        frame = self.frame()
        if self._window is None or not plt.fignum_exists(self._window.figure.number):
            fig, ax = plt.subplots(figsize=(4, 4))
            ax.set_axis_off()
            self._window = ax.imshow(frame)
        else:
            self._window.set_data(frame)
        fig = self._window.figure
        if fig.canvas.manager is not None and type(fig.canvas).__name__ != "FigureCanvasAgg":
            plt.pause(1.0 / self.metadata["render_fps"])  # an interactive backend: show it and let it draw
        else:
            fig.canvas.draw_idle()

    def close(self) -> None:
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window.figure)
            self._window = None
        super().close()

    def frame(self) -> np.ndarray:
        """An RGB image of the present scene (subclasses)."""
        raise NotImplementedError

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
