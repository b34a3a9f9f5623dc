"""The spatial arm's mass matrix and holding torques (chapter 11), derived from its energies.

The links are the planar arm's square bars (:class:`~twolink_edu.dynamics.ArmParameters`: mass ``m_i``, length
``l_i``, width ``w``), now free to turn about the vertical: a link's centre lies at ``l_i / 2`` along it, its
moment about that centre is ``P_i = m_i (l_i^2 + w^2) / 12`` across the link (about either axis) and
``A_i = m_i w^2 / 6`` along it.  With ``q = (q1, q2, q3)`` (base yaw, shoulder and elbow pitch), the links'
elevations ``theta_1 = q2`` and ``theta_2 = q2 + q3``, and ``rho_i`` the distance of link ``i``'s centre from the
vertical axis. The upper arm and forearm are ``arm.l1`` and ``arm.l2`` here (``ArmParameters``' names, those of the
planar arm), the ``l2`` and ``l3`` of :mod:`~twolink_edu.kinematics3d` and chapter 11, which number the links from
the base joint's: ``rho_1 = (arm.l1 / 2) cos q2``, ``rho_2 = arm.l1 cos q2 + (arm.l2 / 2) cos(q2 + q3)``.

* The base's turn ``q1'`` moves each centre across the arm's plane at speed ``rho_i q1'``, and turns each link
  about the vertical, which lies ``sin theta_i`` along the link and ``cos theta_i`` across it:
  ``M11 = sum_i m_i rho_i^2 + A_i sin^2 theta_i + P_i cos^2 theta_i``.
* The pitch joints move the centres within the plane and turn the links about the plane's normal: the planar
  arm's energy with its angles ``(q2, q3)``, so the pitch block of ``M`` is the planar arm's mass matrix there.
* Motion across the plane and within it are orthogonal; and each link lies in the plane, so the plane's normal is
  a principal axis of it, perpendicular to the vertical the base turns it about (the vertical itself is no
  principal axis of an inclined link): ``M12 = M13 = 0``.
* Gravity ``g0`` along ``-z`` acts within the plane: the holding torques are the planar arm's at ``(q2, q3)``,
  and none at the base.

A test checks ``M`` against MuJoCo's ``mj_fullM`` and the holding torques against its ``qfrc_bias`` at rest.
"""

from __future__ import annotations

import numpy as np

from twolink_edu.dynamics import ArmParameters, gravity_torque, mass_matrix

ARM = ArmParameters()
"""The default links: the planar arm's (masses 1, lengths 100, width 5; gravity 981 when it is on)."""


def axial_inertias(arm: ArmParameters = ARM) -> tuple[float, float]:
    """Each link's moment about its own axis, ``m w^2 / 6`` (a square bar of side ``w``)."""
    return arm.m1 * arm.width**2 / 6.0, arm.m2 * arm.width**2 / 6.0


def mass_matrix_3d(q: np.ndarray, arm: ArmParameters = ARM) -> np.ndarray:
    """The spatial arm's 3x3 mass matrix ``M(q)`` (see the module docstring)."""
    q = np.asarray(q, dtype=float)
    theta = np.array([q[1], q[1] + q[2]])  # the links' elevations
    rho = np.array([arm.l1 / 2 * np.cos(q[1]), arm.l1 * np.cos(q[1]) + arm.l2 / 2 * np.cos(theta[1])])
    masses, across, along = np.array([arm.m1, arm.m2]), np.array(arm.inertias), np.array(axial_inertias(arm))
    m = np.zeros((3, 3))
    m[0, 0] = np.sum(masses * rho**2 + along * np.sin(theta) ** 2 + across * np.cos(theta) ** 2)
    m[1:, 1:] = mass_matrix(q[1:], arm)  # the pitch joints: the planar arm at (q2, q3)
    return m


def gravity_torque_3d(q: np.ndarray, arm: ArmParameters = ARM) -> np.ndarray:
    """The torques that hold the spatial arm still against gravity (none at the base)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([[0.0], gravity_torque(q[1:], arm)])
