"""Kinematics: DH transforms, forward and inverse kinematics, workspace (chapter 01)."""

import numpy as np
import pytest

from twolink_edu.kinematics import (
    TABLE_1_PAPER,
    TABLE_1_PLANAR,
    dh_chain,
    dh_transform,
    forward_kinematics,
    inverse_kinematics,
    joint_angles,
    workspace,
    wrap_angle,
)


def rot_z(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rot_x(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def trans(x, y, z):
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


@pytest.mark.parametrize(
    "theta,d,a,alpha", [(0.3, 0.0, 100.0, 0.0), (-2.0, 5.0, 40.0, np.pi / 2), (3.1, -1.0, 7.0, 1.0)]
)
def test_dh_transform_is_the_product_of_its_four_elementary_motions(theta, d, a, alpha):
    expected = rot_z(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)
    np.testing.assert_allclose(dh_transform(theta, d, a, alpha), expected, atol=1e-12)


def test_dh_transform_is_a_rigid_motion():
    T = dh_transform(0.7, 2.0, 3.0, 0.4)
    R = T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)


def test_forward_kinematics_matches_the_planar_dh_chain():
    rng = np.random.default_rng(0)
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        frames = dh_chain(q, TABLE_1_PLANAR)
        p_elbow, p_tip = forward_kinematics(q)
        np.testing.assert_allclose(frames[1][:3, 3], [*p_elbow, 0.0], atol=1e-9)
        np.testing.assert_allclose(frames[2][:3, 3], [*p_tip, 0.0], atol=1e-9)


def test_forward_kinematics_known_poses():
    p_elbow, p_tip = forward_kinematics(np.array([0.0, 0.0]))
    np.testing.assert_allclose(p_tip, [200.0, 0.0])
    p_elbow, p_tip = forward_kinematics(np.array([np.pi / 2, -np.pi / 2]))
    np.testing.assert_allclose(p_elbow, [0.0, 100.0], atol=1e-12)
    np.testing.assert_allclose(p_tip, [100.0, 100.0], atol=1e-12)


def test_forward_kinematics_broadcasts_and_a_batch_equals_one_at_a_time():
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, size=(4, 3, 2))
    p_elbow, p_tip = forward_kinematics(q)
    assert p_elbow.shape == p_tip.shape == (4, 3, 2)
    assert np.array_equal(p_tip[2, 1], forward_kinematics(q[2, 1])[1])


def test_table_1_as_printed_lifts_the_tip_out_of_the_plane():
    q = np.array([0.5, 1.1])
    tip = dh_chain(q, TABLE_1_PAPER)[-1][:3, 3]
    assert abs(tip[2]) == pytest.approx(100.0 * np.sin(1.1))  # link 2 turns about a horizontal axis
    planar_tip = dh_chain(q, TABLE_1_PLANAR)[-1][:3, 3]
    assert planar_tip[2] == 0.0


@pytest.mark.parametrize("l1,l2", [(100.0, 100.0), (120.0, 70.0)])
def test_inverse_kinematics_round_trip_both_solutions(l1, l2):
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, size=(200, 2))
    _, p = forward_kinematics(q, l1, l2)
    q_pos, q_neg = inverse_kinematics(p, l1, l2)
    assert np.all(q_pos[:, 1] >= 0) and np.all(q_neg[:, 1] <= 0)
    for sol in (q_pos, q_neg):
        np.testing.assert_allclose(forward_kinematics(sol, l1, l2)[1], p, atol=1e-8)
    # the original angles are one of the two solutions
    err = np.minimum(
        np.abs(wrap_angle(q_pos - q)).max(axis=1),
        np.abs(wrap_angle(q_neg - q)).max(axis=1),
    )
    assert err.max() < 1e-6


def test_inverse_kinematics_rejects_unreachable_points_by_name():
    with pytest.raises(ValueError, match=r"\[250.0, 0.0\] is out of reach"):
        inverse_kinematics(np.array([[10.0, 0.0], [250.0, 0.0]]))
    with pytest.raises(ValueError, match="out of reach"):
        inverse_kinematics(np.array([30.0, 0.0]), 120.0, 70.0)  # inside the inner hole
    with pytest.raises(ValueError, match="out of reach"):
        inverse_kinematics(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        inverse_kinematics(np.zeros(3))


def test_joint_angles_inverts_forward_kinematics():
    q = wrap_angle(np.random.default_rng(3).uniform(-np.pi, np.pi, size=(100, 2)))
    np.testing.assert_allclose(wrap_angle(joint_angles(*forward_kinematics(q)) - q), 0.0, atol=1e-9)


def test_wrap_angle_range():
    q = np.array([-np.pi, np.pi, 3 * np.pi, -7.0, 0.0])
    w = wrap_angle(q)
    assert np.all((w >= -np.pi) & (w < np.pi))
    np.testing.assert_allclose(np.sin(w), np.sin(q), atol=1e-12)
    np.testing.assert_allclose(np.cos(w), np.cos(q), atol=1e-12)


def test_dh_chain_checks_the_shape_of_q():
    with pytest.raises(ValueError, match="shape"):
        dh_chain(np.zeros(3), TABLE_1_PLANAR)


def test_workspace_is_the_disc_of_radius_200():
    r = np.hypot(*workspace(n=40).T)
    assert r.max() <= 200.0 + 1e-9
    assert r.max() > 199.0 and r.min() < 5.0
