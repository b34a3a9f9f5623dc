"""Kinematics of the two-link arm: DH transforms, forward and inverse kinematics, workspace.

Conventions (chapter 01)
------------------------
* Standard Denavit-Hartenberg: the transform from frame ``i-1`` to frame ``i`` is
  ``Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)``.
* ``q = (q1, q2)``: ``q1`` is the angle of link 1 from the x axis, ``q2`` the angle of
  link 2 *relative to link 1* (the lineage code uses absolute link angles instead).
* Functions broadcast over leading axes: ``q`` of shape ``(..., 2)`` gives points of
  shape ``(..., 2)``.

Table 1 of the paper gives ``alpha_1 = pi/2``; that turns the second joint axis
perpendicular to the first and makes a spatial arm.  The planar arm the paper
simulates needs ``alpha_1 = alpha_2 = 0`` (README errata).  Both tables are here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twolink_edu.config import LINK_LENGTHS


@dataclass(frozen=True)
class DHRow:
    """One row of a DH table: the link's constant parameters (the joint angle is ``q_i``)."""

    d: float
    a: float
    alpha: float


TABLE_1_PAPER: tuple[DHRow, DHRow] = (
    DHRow(d=0.0, a=LINK_LENGTHS[0], alpha=np.pi / 2),
    DHRow(d=0.0, a=LINK_LENGTHS[1], alpha=0.0),
)
"""Table 1 exactly as printed (alpha_1 = pi/2): a spatial arm, not the one simulated."""

TABLE_1_PLANAR: tuple[DHRow, DHRow] = (
    DHRow(d=0.0, a=LINK_LENGTHS[0], alpha=0.0),
    DHRow(d=0.0, a=LINK_LENGTHS[1], alpha=0.0),
)
"""Table 1 corrected (alpha_1 = alpha_2 = 0): the planar arm of the paper's simulation."""


def wrap_angle(q: np.ndarray | float) -> np.ndarray:
    """Wrap angles to ``[-pi, pi)``."""
    return (np.asarray(q, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """The 4x4 homogeneous transform of one DH row: ``Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)``.

    Shown in chapter 01.
    """
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_chain(q: np.ndarray, table: tuple[DHRow, ...] = TABLE_1_PLANAR) -> list[np.ndarray]:
    """Frames of every link for joint angles ``q`` (one per row of ``table``).

    Returns ``[T_0, T_01, T_02, ...]``: the base frame (identity) and the pose of each
    link frame in the base frame.  The origin of the last frame is the tip.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (len(table),):
        raise ValueError(f"q must have shape ({len(table)},) for a {len(table)}-row DH table, got {q.shape}")
    frames = [np.eye(4)]
    for q_i, row in zip(q, table, strict=True):
        frames.append(frames[-1] @ dh_transform(q_i, row.d, row.a, row.alpha))
    return frames


def forward_kinematics(
    q: np.ndarray, l1: float = LINK_LENGTHS[0], l2: float = LINK_LENGTHS[1]
) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and tip positions of the planar arm, closed form.

    ``p_elbow = l1 (cos q1, sin q1)`` and ``p_tip = p_elbow + l2 (cos(q1+q2), sin(q1+q2))``.

    Parameters
    ----------
    q : array of shape (..., 2)
        Joint angles ``(q1, q2)``, ``q2`` relative to link 1.

    Returns
    -------
    p_elbow, p_tip : arrays of shape (..., 2)

    Shown in chapter 01.
    """
    q = np.asarray(q, dtype=float)
    q1 = q[..., 0]
    q12 = q1 + q[..., 1]
    p_elbow = np.stack([l1 * np.cos(q1), l1 * np.sin(q1)], axis=-1)
    p_tip = p_elbow + np.stack([l2 * np.cos(q12), l2 * np.sin(q12)], axis=-1)
    return p_elbow, p_tip


def joint_angles(p_elbow: np.ndarray, p_tip: np.ndarray) -> np.ndarray:
    """Joint angles from elbow and tip positions (the inverse of :func:`forward_kinematics`)."""
    p_elbow = np.asarray(p_elbow, dtype=float)
    link2 = np.asarray(p_tip, dtype=float) - p_elbow
    q1 = np.arctan2(p_elbow[..., 1], p_elbow[..., 0])
    q12 = np.arctan2(link2[..., 1], link2[..., 0])
    return np.stack([q1, wrap_angle(q12 - q1)], axis=-1)


def inverse_kinematics(
    p: np.ndarray, l1: float = LINK_LENGTHS[0], l2: float = LINK_LENGTHS[1]
) -> tuple[np.ndarray, np.ndarray]:
    """Both joint-angle solutions that put the tip at ``p``.

    Law of cosines: ``cos q2 = (|p|^2 - l1^2 - l2^2) / (2 l1 l2)``; the two solutions are
    ``+q2`` (elbow "down", counter-clockwise bend) and ``-q2`` (elbow "up"), and
    ``q1 = atan2(p_y, p_x) - atan2(l2 sin q2, l1 + l2 cos q2)``.

    Parameters
    ----------
    p : array of shape (..., 2)
        Tip positions, each within the annulus ``|l1 - l2| <= |p| <= l1 + l2``.

    Returns
    -------
    q_pos, q_neg : arrays of shape (..., 2), angles wrapped to ``[-pi, pi)``
        The solution with ``q2 >= 0`` and the one with ``q2 <= 0``.

    Raises
    ------
    ValueError
        If a point is out of reach.
    """
    p = np.asarray(p, dtype=float)
    if p.shape[-1:] != (2,):
        raise ValueError(f"p must have shape (..., 2), got {p.shape}")
    r2 = np.sum(p**2, axis=-1)
    c2 = (r2 - l1**2 - l2**2) / (2.0 * l1 * l2)
    reachable = np.abs(c2) <= 1.0 + 1e-9  # False for NaN too
    if not np.all(reachable):
        bad = p[~reachable][0]
        raise ValueError(
            f"point {bad.tolist()} is out of reach: the tip can only reach distances "
            f"{abs(l1 - l2):g} to {l1 + l2:g} from the base"
        )
    q2 = np.arccos(np.clip(c2, -1.0, 1.0))
    phi = np.arctan2(p[..., 1], p[..., 0])
    solutions = []
    for s in (1.0, -1.0):
        q1 = phi - np.arctan2(l2 * np.sin(s * q2), l1 + l2 * np.cos(q2))
        solutions.append(np.stack([wrap_angle(q1), wrap_angle(s * q2)], axis=-1))
    return solutions[0], solutions[1]


def nearest_reachable(p: np.ndarray, l1: float = LINK_LENGTHS[0], l2: float = LINK_LENGTHS[1]) -> np.ndarray:
    """The point of the workspace annulus ``|l1 - l2| <= |p| <= l1 + l2`` nearest each ``p`` (shape (..., 2)):
    ``p`` itself where it is reachable, else moved along its ray to the nearer edge (the base itself, for an arm
    with an inner edge, along the x-axis)."""
    p = np.asarray(p, dtype=float)
    r = np.linalg.norm(p, axis=-1, keepdims=True)
    inner, outer = abs(l1 - l2), l1 + l2
    if np.all((r >= inner) & (r <= outer)):
        return p
    direction = np.where(r > 0, p / np.where(r > 0, r, 1.0), np.array([1.0, 0.0]))
    return direction * np.clip(r, inner, outer)


def workspace(l1: float = LINK_LENGTHS[0], l2: float = LINK_LENGTHS[1], n: int = 60) -> np.ndarray:
    """Tip positions over an ``n x n`` grid of joint angles: a sampling of the workspace.

    Returns an array of shape ``(n * n, 2)``.  The reachable set is the annulus
    ``|l1 - l2| <= |p| <= l1 + l2`` (for ``l1 = l2`` the whole disc of radius 200).
    """
    grid = np.linspace(-np.pi, np.pi, n, endpoint=False)
    q = np.stack(np.meshgrid(grid, grid, indexing="ij"), axis=-1).reshape(-1, 2)
    return forward_kinematics(q, l1, l2)[1]
