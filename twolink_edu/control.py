"""Traditional control (chapter 02): inverse kinematics plus a saturated joint-space P controller, and a
closed-loop task-space controller.

The paper says DDPG beats "traditional control" but shows no such controller; these are two.
Both read only the state, so they run unchanged on every environment with that state (the kinematic
arm and the physics arm; in space, chapter 11, the spatial arm's, given ``ReachTask(dims=3)``).
:class:`IKController`:

1. recover the target ``g``, the elbow and the tip from the state, hence ``q``;
2. solve inverse kinematics for the tip at ``g`` (two elbow solutions; four in space) and aim for
   the one whose joints need the least time to get there (smallest largest joint error);
3. command ``a = clip(K * wrap(q* - q) / delta_q, -1, 1)``: full speed until within one
   step of ``q*``, then exactly onto it.

It closes its loop in joint space on a target it computed once from the model: given wrong link
lengths it steers, exactly, to the wrong place.  :class:`TaskSpaceController` closes its loop on
the measured tip instead (resolved-rate control): each step it moves the joints by the damped
least-squares inverse of the model's Jacobian applied to the tip's error, so a wrong model only
bends its path.
"""

from __future__ import annotations

import numpy as np

from twolink_edu.config import IK_GAIN, TASK_SPACE_DAMPING, TASK_SPACE_GAIN
from twolink_edu.kinematics import inverse_kinematics, joint_angles, nearest_reachable, wrap_angle
from twolink_edu.kinematics3d import inverse_kinematics_3d, jacobian_3d, joint_angles_3d
from twolink_edu.task import ReachTask


def decode_state(obs: np.ndarray, task: ReachTask) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elbow, tip and target positions from a state (shape (..., obs_size)): the inverse of ``task.observe``."""
    obs = np.asarray(obs, dtype=float)
    if obs.shape[-1:] != (task.obs_size,):
        raise ValueError(f"a state has {task.obs_size} values, got shape {obs.shape}")
    d = task.dims
    g = -obs[..., 2 * d : 3 * d] * task.reach_scale
    p_elbow = obs[..., 0:d] * task.reach_scale + g
    p_tip = obs[..., d : 2 * d] * task.reach_scale + g
    return p_elbow, p_tip, g


def measured_angles(obs: np.ndarray, task: ReachTask, positions: tuple | None = None) -> np.ndarray:
    """The joint angles a state shows: from elbow and tip (and, in space, the base's heading); ``positions``: the
    state's :func:`decode_state`, if already taken."""
    p_elbow, p_tip, _ = decode_state(obs, task) if positions is None else positions
    if task.dims == 2:
        return joint_angles(p_elbow, p_tip)
    obs = np.asarray(obs, dtype=float)
    heading = obs[..., 3 * task.dims : 3 * task.dims + 2]
    return joint_angles_3d(p_elbow, p_tip, np.arctan2(heading[..., 1], heading[..., 0]))


def ik_solutions(g: np.ndarray, task: ReachTask) -> np.ndarray:
    """Every joint-angle solution that puts the tip at ``g`` (in the plane: at the reachable point nearest ``g``),
    shape (..., solutions, joints)."""
    if task.dims == 2:  # a target beyond the arm's reach (in an inner hole, say): its nearest reachable point
        return np.stack(inverse_kinematics(nearest_reachable(g, task.l1, task.l2), task.l1, task.l2), axis=-2)
    return inverse_kinematics_3d(g, task.l1, task.l2)


class IKController:
    """Inverse kinematics to the target centre, then saturated proportional control.

    Call it like a policy: ``a = controller(obs)`` for one state of shape (7,) or a batch
    of shape (n, 7) (the spatial arm's: 12 values).
    """

    def __init__(self, task: ReachTask | None = None, gain: float = IK_GAIN) -> None:
        if not (np.isfinite(gain) and gain > 0):
            raise ValueError(f"gain must be a positive number, got {gain!r}")
        self.task = task or ReachTask()
        self.gain = gain

    def target_angles(self, obs: np.ndarray) -> np.ndarray:
        """The IK solution the controller steers to, for state(s) ``obs`` (the first of equally near ones)."""
        return self._aim(obs)[0]

    def _aim(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The IK solution steered to, and the joint angles the state shows."""
        positions = decode_state(obs, self.task)
        q = measured_angles(obs, self.task, positions)
        solutions = ik_solutions(positions[2], self.task)
        cost = np.max(np.abs(wrap_angle(solutions - q[..., None, :])), axis=-1)  # the slowest joint's way there
        best = np.argmin(cost, axis=-1)[..., None, None]
        return np.take_along_axis(solutions, best, axis=-2)[..., 0, :], q

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        target, q = self._aim(obs)
        error = wrap_angle(target - q)
        return np.clip(self.gain * error / self.task.delta_q, -1.0, 1.0)


def jacobian(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    """d p_tip / d q of the planar arm, shape (..., 2, 2): columns for q1 and q2 (chapter 01's kinematics)."""
    q = np.asarray(q, dtype=float)
    s1, c1 = np.sin(q[..., 0]), np.cos(q[..., 0])
    s12, c12 = np.sin(q[..., 0] + q[..., 1]), np.cos(q[..., 0] + q[..., 1])
    return np.stack(
        [np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1), np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)],
        axis=-2,
    )


class TaskSpaceController:
    """Resolved-rate control on the measured tip: ``dq = J^T (J J^T + lambda^2 I)^-1 K (g - p_tip)``.

    ``J`` is the Jacobian of the *model* (the task's links, by default the nominal 100 and 100) at the
    joint angles measured from the state; ``K`` the share of the tip's error closed per step; ``lambda``
    damps the inverse near a stretched or folded arm.  The rates are scaled down together (the
    direction kept) to at most full speed.  Call it like a policy, on one state or a batch.
    """

    def __init__(
        self, task: ReachTask | None = None, gain: float = TASK_SPACE_GAIN, damping: float = TASK_SPACE_DAMPING
    ) -> None:
        if not (np.isfinite(gain) and 0 < gain <= 1):
            raise ValueError(f"gain must be in (0, 1] (the share of the error closed per step), got {gain!r}")
        if not (np.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping must be a number >= 0, got {damping!r}")
        self.task, self.gain, self.damping = task or ReachTask(), gain, damping

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        positions = decode_state(obs, self.task)
        _, p_tip, g = positions
        q = measured_angles(obs, self.task, positions)
        J = (jacobian if self.task.dims == 2 else jacobian_3d)(q, self.task.l1, self.task.l2)
        e = self.gain * (g - p_tip)
        JJt = J @ np.swapaxes(J, -1, -2) + self.damping**2 * np.eye(self.task.dims)
        dq = (np.swapaxes(J, -1, -2) @ np.linalg.solve(JJt, e[..., None]))[..., 0]
        a = dq / self.task.delta_q
        return a / np.maximum(1.0, np.max(np.abs(a), axis=-1, keepdims=True))
