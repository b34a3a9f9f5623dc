"""The spatial arm's kinematics (chapter 11): closed forms against the DH chain, all four IK branches, the Jacobian
against finite differences, the singularities and the workspace."""

from __future__ import annotations

import numpy as np
import pytest

from twolink_edu.kinematics import TABLE_1_PAPER, dh_chain
from twolink_edu.kinematics3d import (
    BRANCHES,
    L2,
    L3,
    TABLE_3D,
    forward_kinematics_3d,
    inverse_kinematics_3d,
    jacobian_3d,
    workspace_3d,
)

RNG = np.random.default_rng(11)


def _reachable_points(n: int) -> np.ndarray:
    """Random points in the workspace, away from its singular edges and the vertical axis."""
    q = RNG.uniform(-np.pi, np.pi, (n, 3))
    p = forward_kinematics_3d(q)[1]
    keep = (np.abs(np.sin(q[:, 2])) > 0.1) & (np.hypot(p[:, 0], p[:, 1]) > 10)
    return p[keep]


def test_the_closed_forms_are_the_dh_chain():
    for q in RNG.uniform(-np.pi, np.pi, (50, 3)):
        frames = dh_chain(q, TABLE_3D)
        p_elbow, p_tip = forward_kinematics_3d(q)
        np.testing.assert_allclose(frames[2][:3, 3], p_elbow, atol=1e-9)
        np.testing.assert_allclose(frames[3][:3, 3], p_tip, atol=1e-9)
        np.testing.assert_allclose(frames[1][:3, 3], 0.0, atol=1e-12)  # the shoulder sits at the base
    q = RNG.uniform(-np.pi, np.pi, (4, 5, 3))  # leading axes broadcast
    assert forward_kinematics_3d(q)[1].shape == (4, 5, 3)
    assert TABLE_3D[0].alpha == TABLE_1_PAPER[0].alpha == np.pi / 2  # the paper's alpha_1, on a link of no length


def test_every_branch_of_the_inverse_kinematics_reaches_the_point_and_is_the_branch_it_names():
    p = _reachable_points(300)
    solutions = inverse_kinematics_3d(p)
    assert solutions.shape == (len(p), 4, 3) and len(BRANCHES) == 4
    facing = np.arctan2(p[:, 1], p[:, 0])
    u = np.stack([np.cos(facing), np.sin(facing)], axis=-1)  # the horizontal direction toward the target
    for b, name in enumerate(BRANCHES):
        q = solutions[:, b]
        p_elbow, p_tip = forward_kinematics_3d(q)
        np.testing.assert_allclose(p_tip, p, atol=1e-9, err_msg=name)
        front = np.cos(q[:, 0] - facing) > 0
        assert np.all(front == name.startswith("front")), name
        # in the arm's vertical plane, the elbow above or below the line from the shoulder to the tip
        e_x, e_z = np.sum(p_elbow[:, :2] * u, axis=-1), p_elbow[:, 2]
        t_x, t_z = np.sum(p_tip[:, :2] * u, axis=-1), p_tip[:, 2]
        above = e_z * t_x - t_z * e_x > 0  # t_x > 0: the cross product's sign says which side
        assert np.all(above == name.endswith("up")), name
    differ = np.abs(solutions[:, :, None, :] - solutions[:, None, :, :]).max(axis=-1)
    assert np.all(differ[:, ~np.eye(4, dtype=bool)] > 1e-3)  # four distinct solutions away from the singularities


def test_the_singular_points_have_solutions_and_the_branches_that_coincide_there():
    on_axis = np.array([0.0, 0.0, 150.0])  # every base angle reaches it
    for q in inverse_kinematics_3d(on_axis):
        np.testing.assert_allclose(forward_kinematics_3d(q)[1], on_axis, atol=1e-9)
    stretched = np.array([120.0, -90.0, 106.0]) * (L2 + L3) / np.linalg.norm([120.0, -90.0, 106.0])
    up, down = inverse_kinematics_3d(stretched)[:2]
    np.testing.assert_allclose(up, down, atol=1e-6)  # at the edge, elbow up is elbow down
    np.testing.assert_allclose(forward_kinematics_3d(up)[1], stretched, atol=1e-6)


@pytest.mark.parametrize("p", [[250.0, 0.0, 0.0], [0.0, 0.0, np.nan], [1.0, 2.0]])
def test_points_out_of_reach_or_malformed_are_an_error(p):
    with pytest.raises(ValueError, match="out of reach|shape"):
        inverse_kinematics_3d(np.array(p))


def test_an_arm_of_unequal_links_has_a_hollow_core():
    with pytest.raises(ValueError, match="10 to 190"):
        inverse_kinematics_3d(np.array([5.0, 0.0, 0.0]), l2=100.0, l3=90.0)
    tips = workspace_3d(l2=100.0, l3=90.0, n=12)
    assert np.linalg.norm(tips, axis=-1).min() >= 10.0 - 1e-9


def test_the_jacobian_is_the_derivative_of_the_tip_and_its_determinant_has_the_closed_form():
    h = 1e-6
    for q in RNG.uniform(-np.pi, np.pi, (30, 3)):
        jac = jacobian_3d(q)
        numeric = np.stack(
            [(forward_kinematics_3d(q + h * e)[1] - forward_kinematics_3d(q - h * e)[1]) / (2 * h) for e in np.eye(3)],
            axis=-1,
        )
        np.testing.assert_allclose(jac, numeric, atol=1e-6)
        horizontal = L2 * np.cos(q[1]) + L3 * np.cos(q[1] + q[2])
        np.testing.assert_allclose(np.linalg.det(jac), -L2 * L3 * np.sin(q[2]) * horizontal, atol=1e-6)
    assert abs(np.linalg.det(jacobian_3d(np.array([0.3, 0.4, 0.0])))) < 1e-9  # stretched: singular
    assert abs(np.linalg.det(jacobian_3d(np.array([0.3, np.pi / 3, np.pi / 3])))) < 1e-9  # tip on the axis (l2 = l3)


def test_the_workspace_is_the_ball_of_radius_200():
    tips = workspace_3d(n=24)
    radius = np.linalg.norm(tips, axis=-1)
    assert radius.max() <= L2 + L3 + 1e-9 and radius.max() > 0.99 * (L2 + L3)
    assert radius.min() < 1e-6  # folded onto itself, the tip reaches the shoulder
    octants = {tuple(s) for s in np.sign(tips[radius > 1]).astype(int).tolist() if 0 not in s}
    assert len(octants) == 8


def test_joint_angles_from_elbow_tip_and_heading_invert_the_forward_kinematics():
    from twolink_edu.kinematics import wrap_angle
    from twolink_edu.kinematics3d import joint_angles_3d

    q = RNG.uniform(-np.pi, np.pi, (200, 3))
    p_elbow, p_tip = forward_kinematics_3d(q)
    np.testing.assert_allclose(wrap_angle(joint_angles_3d(p_elbow, p_tip, q[:, 0]) - q), 0.0, atol=1e-9)
