"""Traditional control (chapter 02): inverse kinematics plus a saturated joint-space P controller.

The paper says DDPG beats "traditional control" but shows no such controller; this is
one.  It reads only the 7-value state, so it runs unchanged on every environment with
that state (the kinematic arm and the physics arm):

1. recover the target ``g``, the elbow and the tip from the state, hence ``q``;
2. solve inverse kinematics for the tip at ``g`` (two elbow solutions) and aim for the one
   whose joints need the least time to get there (smallest largest joint error);
3. command ``a = clip(K * wrap(q* - q) / delta_q, -1, 1)``: full speed until within one
   step of ``q*``, then exactly onto it.
"""

from __future__ import annotations

import numpy as np

from twolink_edu.config import IK_GAIN
from twolink_edu.kinematics import inverse_kinematics, joint_angles, wrap_angle
from twolink_edu.task import OBS_SIZE, ReachTask


def decode_state(obs: np.ndarray, task: ReachTask) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elbow, tip and target positions from a state (shape (..., 7)): the inverse of ``task.observe``."""
    obs = np.asarray(obs, dtype=float)
    if obs.shape[-1:] != (OBS_SIZE,):
        raise ValueError(f"a state has {OBS_SIZE} values, got shape {obs.shape}")
    g = -obs[..., 4:6] * task.reach_scale
    p_elbow = obs[..., 0:2] * task.reach_scale + g
    p_tip = obs[..., 2:4] * task.reach_scale + g
    return p_elbow, p_tip, g


class IKController:
    """Inverse kinematics to the target centre, then saturated proportional control.

    Call it like a policy: ``a = controller(obs)`` for one state of shape (7,) or a batch
    of shape (n, 7).
    """

    def __init__(self, task: ReachTask | None = None, gain: float = IK_GAIN) -> None:
        if not (np.isfinite(gain) and gain > 0):
            raise ValueError(f"gain must be a positive number, got {gain!r}")
        self.task = task or ReachTask()
        self.gain = gain

    def target_angles(self, obs: np.ndarray) -> np.ndarray:
        """The IK solution the controller steers to, for state(s) ``obs``."""
        p_elbow, p_tip, g = decode_state(obs, self.task)
        q = joint_angles(p_elbow, p_tip)
        q_pos, q_neg = inverse_kinematics(g, self.task.l1, self.task.l2)
        cost_pos = np.max(np.abs(wrap_angle(q_pos - q)), axis=-1, keepdims=True)
        cost_neg = np.max(np.abs(wrap_angle(q_neg - q)), axis=-1, keepdims=True)
        return np.where(cost_pos <= cost_neg, q_pos, q_neg)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        p_elbow, p_tip, _ = decode_state(obs, self.task)
        error = wrap_angle(self.target_angles(obs) - joint_angles(p_elbow, p_tip))
        return np.clip(self.gain * error / self.task.delta_q, -1.0, 1.0)
