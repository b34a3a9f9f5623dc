"""Kinematics of the spatial arm (chapter 11): its DH table, forward and inverse kinematics, Jacobian, workspace.

The arm is the standard *anthropomorphic* arm: a base joint ``q1`` that turns the arm about the vertical ``z``
axis (yaw), a shoulder ``q2`` and an elbow ``q3`` that lift it (pitch), with an upper arm and a forearm of 100 as
the planar arm's links.  In the standard DH convention of :mod:`twolink_edu.kinematics` its table is

==========  ======  ======  ==========  ========
row         ``d``   ``a``   ``alpha``   ``theta``
==========  ======  ======  ==========  ========
base        0       0       pi/2        q1
upper arm   0       l2      0           q2
forearm     0       l3      0           q3
==========  ======  ======  ==========  ========

The first row is the paper's alpha_1 = pi/2 of Table 1 with no length: it tips the joint axes that follow into the
horizontal, so the upper arm and the forearm move in the vertical plane the base turns.  Closed forms, with
``c_i = cos q_i``, ``s_i = sin q_i``, ``c_23 = cos(q2 + q3)``, and ``R = l2 c2 + l3 c23`` the tip's horizontal
distance from the axis::

    p_elbow = l2 c2 (c1, s1, 0) + (0, 0, l2 s2)
    p_tip   = (c1 R, s1 R, l2 s2 + l3 s23)

Functions broadcast over leading axes: ``q`` of shape ``(..., 3)`` gives points of shape ``(..., 3)``.
"""

from __future__ import annotations

import numpy as np

from twolink_edu.config import LINK_LENGTHS
from twolink_edu.kinematics import DHRow, wrap_angle

L2, L3 = LINK_LENGTHS
"""The upper arm and the forearm: the planar arm's two links."""

TABLE_3D: tuple[DHRow, DHRow, DHRow] = (
    DHRow(d=0.0, a=0.0, alpha=np.pi / 2),
    DHRow(d=0.0, a=L2, alpha=0.0),
    DHRow(d=0.0, a=L3, alpha=0.0),
)
"""The spatial arm's DH table (base yaw, shoulder and elbow pitch)."""

BRANCHES = ("front, elbow up", "front, elbow down", "back, elbow up", "back, elbow down")
"""The four inverse-kinematics solutions, in the order :func:`inverse_kinematics_3d` returns them.

*Front*: the base faces the target (``q1 = atan2(p_y, p_x)``); *back*: it faces away (``q1 + pi``) and the arm
reaches over its top.  *Elbow up*: the elbow lies above the line from the shoulder to the tip.
"""


def forward_kinematics_3d(q: np.ndarray, l2: float = L2, l3: float = L3) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip positions of the spatial arm for joint angles ``q = (q1, q2, q3)`` (shape ``(..., 3)``)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (3,):
        raise ValueError(f"q must have shape (..., 3): base, shoulder and elbow angles, got {q.shape}")
    q1, q2, q23 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
    horizontal = np.stack([np.cos(q1), np.sin(q1), np.zeros_like(q1)], axis=-1)  # the arm's plane, level
    up = np.array([0.0, 0.0, 1.0])
    p_elbow = (l2 * np.cos(q2))[..., None] * horizontal + (l2 * np.sin(q2))[..., None] * up
    p_tip = p_elbow + (l3 * np.cos(q23))[..., None] * horizontal + (l3 * np.sin(q23))[..., None] * up
    return p_elbow, p_tip


def inverse_kinematics_3d(p: np.ndarray, l2: float = L2, l3: float = L3) -> np.ndarray:
    """The four joint-angle solutions that put the tip at ``p`` (shape ``(..., 3)``), in the order of :data:`BRANCHES`.

    The elbow angle follows from the law of cosines on the triangle shoulder-elbow-tip,
    ``cos q3 = (|p|^2 - l2^2 - l3^2) / (2 l2 l3)``; the base angle faces the target or turns away from it; in the
    arm's vertical plane, where the target lies at horizontal distance ``+r`` (front) or ``-r`` (back) and height
    ``p_z``, the shoulder angle is the planar arm's: ``q2 = atan2(p_z, +-r) - atan2(l3 sin q3, l2 + l3 cos q3)``.

    Singularities: on the vertical axis (``r = 0``) every base angle reaches ``p`` (the solutions take ``q1 = 0``
    and ``pi``); at the edge of the workspace (``|p| = l2 + l3``, arm stretched) and, for ``l2 != l3``, at its inner
    edge (arm folded), elbow up and elbow down coincide.

    Returns
    -------
    array of shape (..., 4, 3), angles wrapped to ``[-pi, pi)``.

    Raises
    ------
    ValueError
        If a point is out of reach (farther than ``l2 + l3`` from the shoulder, or nearer than ``|l2 - l3|``).
    """
    p = np.asarray(p, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"p must have shape (..., 3), got {p.shape}")
    c3 = (np.sum(p**2, axis=-1) - l2**2 - l3**2) / (2.0 * l2 * l3)
    reachable = np.abs(c3) <= 1.0 + 1e-9  # False for NaN too
    if not np.all(reachable):
        bad = p[~reachable][0]
        raise ValueError(
            f"point {bad.tolist()} is out of reach: the tip reaches distances {abs(l2 - l3):g} to {l2 + l3:g} "
            "from the shoulder"
        )
    c3 = np.clip(c3, -1.0, 1.0)
    s3 = np.sqrt(1.0 - c3**2)
    r, z = np.hypot(p[..., 0], p[..., 1]), p[..., 2]
    facing = np.arctan2(p[..., 1], p[..., 0])
    solutions = []
    # elbow up is q3 < 0 in front (the forearm turns clockwise in the arm's plane) and q3 > 0 at the back
    for base, reach, sign in ((0.0, r, -1.0), (0.0, r, 1.0), (np.pi, -r, 1.0), (np.pi, -r, -1.0)):
        q3 = sign * np.arccos(c3)
        q2 = np.arctan2(z, reach) - np.arctan2(l3 * sign * s3, l2 + l3 * c3)
        solutions.append(np.stack([wrap_angle(facing + base), wrap_angle(q2), wrap_angle(q3)], axis=-1))
    return np.stack(solutions, axis=-2)


def joint_angles_3d(p_elbow: np.ndarray, p_tip: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Joint angles from elbow and tip positions and the base angle ``q1`` (the inverse of
    :func:`forward_kinematics_3d`): in the arm's vertical plane, whose horizontal axis is ``(cos q1, sin q1)``,
    the upper arm's and the forearm's elevations.  Without ``q1`` the positions leave two poses possible:
    ``(q1 + pi, pi - q2, -q3)`` puts elbow and tip at the same points."""
    p_elbow, p_tip, q1 = (np.asarray(x, dtype=float) for x in (p_elbow, p_tip, q1))
    along = np.stack([np.cos(q1), np.sin(q1)], axis=-1)
    forearm = p_tip - p_elbow
    q2 = np.arctan2(p_elbow[..., 2], np.sum(p_elbow[..., :2] * along, axis=-1))
    q23 = np.arctan2(forearm[..., 2], np.sum(forearm[..., :2] * along, axis=-1))
    return np.stack([wrap_angle(q1), q2, wrap_angle(q23 - q2)], axis=-1)


def jacobian_3d(q: np.ndarray, l2: float = L2, l3: float = L3) -> np.ndarray:
    """The tip's Jacobian ``dp_tip/dq`` (shape ``(..., 3, 3)``; column ``j`` is the tip's velocity per unit ``dq_j``).

    ``det J = -l2 l3 sin(q3) R`` with ``R = l2 cos q2 + l3 cos(q2 + q3)``: singular with the arm stretched or folded
    (``sin q3 = 0``) and with the tip on the vertical axis (``R = 0``, where the base turns the arm about the tip).
    """
    q = np.asarray(q, dtype=float)
    c1, s1 = np.cos(q[..., 0]), np.sin(q[..., 0])
    q2, q23 = q[..., 1], q[..., 1] + q[..., 2]
    horizontal = l2 * np.cos(q2) + l3 * np.cos(q23)  # R
    height = l2 * np.sin(q2) + l3 * np.sin(q23)
    zero = np.zeros_like(c1)
    columns = [
        [-s1 * horizontal, c1 * horizontal, zero],  # the base turns the tip about z
        [-c1 * height, -s1 * height, horizontal],  # the shoulder swings it in the arm's plane
        [-c1 * l3 * np.sin(q23), -s1 * l3 * np.sin(q23), l3 * np.cos(q23)],  # the elbow swings the forearm
    ]
    return np.stack([np.stack(col, axis=-1) for col in columns], axis=-1)


def workspace_3d(l2: float = L2, l3: float = L3, n: int = 24) -> np.ndarray:
    """Tip positions over an ``n x n x n`` grid of joint angles: a sampling of the workspace, shape ``(n**3, 3)``.

    The reachable set is the shell ``|l2 - l3| <= |p| <= l2 + l3`` about the shoulder (for ``l2 = l3`` the whole
    ball of radius 200).
    """
    grid = np.linspace(-np.pi, np.pi, n, endpoint=False)
    q = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), axis=-1).reshape(-1, 3)
    return forward_kinematics_3d(q, l2, l3)[1]
