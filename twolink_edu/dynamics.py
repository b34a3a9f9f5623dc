"""The two-link arm's equations of motion (chapter 03), from its Lagrangian: ``M(q) q'' + C(q, q') q' + g(q) = tau``.

Link ``i`` is a uniform bar of mass ``m_i`` and length ``l_i`` (width ``w``): its centre of mass
lies at ``l_i / 2`` along it and its moment about that centre is ``I_i = m_i (l_i^2 + w^2) / 12``,
as the pymunk arm builds it.  With ``c = l_2 / 2`` the second link's centre distance, the kinetic
and potential energies give (Tedrake, *Underactuated Robotics*, ch. "The manipulator equations")

* ``M11 = I_1 + I_2 + m_1 l_1^2/4 + m_2 (l_1^2 + c^2 + 2 l_1 c cos q_2)``,
  ``M12 = M21 = I_2 + m_2 (c^2 + l_1 c cos q_2)``, ``M22 = I_2 + m_2 c^2``;
* ``C(q, q') q' = h (-(2 q_1' q_2' + q_2'^2), q_1'^2)`` with ``h = m_2 l_1 c sin q_2``;
* ``g(q) = g0 ((m_1 l_1/2 + m_2 l_1) cos q_1 + m_2 c cos(q_1 + q_2), m_2 c cos(q_1 + q_2))``.

``q_1`` is link 1's angle from the x axis, ``q_2`` link 2's angle relative to link 1, gravity
``g0`` points along -y; ``tau`` are the joint torques (the motors').  A test checks these against
what pymunk simulates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twolink_edu import config


@dataclass(frozen=True)
class ArmParameters:
    """Masses, lengths and width of the two links, and gravity (defaults: the pymunk arm's, gravity on)."""

    m1: float = config.LINK_MASS
    m2: float = config.LINK_MASS
    l1: float = config.LINK_LENGTHS[0]
    l2: float = config.LINK_LENGTHS[1]
    width: float = config.LINK_WIDTH
    gravity: float = config.GRAVITY

    @property
    def inertias(self) -> tuple[float, float]:
        """Each link's moment of inertia about its centre of mass, ``m (l^2 + w^2) / 12``."""
        return tuple(m * (l * l + self.width**2) / 12.0 for m, l in ((self.m1, self.l1), (self.m2, self.l2)))


def kinetic_energy(q: np.ndarray, qd: np.ndarray, arm: ArmParameters = ArmParameters()) -> float:
    """``T = sum_i (m_i |v_ci|^2 + I_i w_i^2) / 2``, from the links' centre velocities and angular velocities."""
    I1, I2 = arm.inertias
    c = arm.l2 / 2
    w1, w2 = qd[0], qd[0] + qd[1]  # the links' angular velocities
    v1 = (arm.l1 / 2) * w1 * np.array([-np.sin(q[0]), np.cos(q[0])])
    v2 = arm.l1 * w1 * np.array([-np.sin(q[0]), np.cos(q[0])]) + c * w2 * np.array(
        [-np.sin(q[0] + q[1]), np.cos(q[0] + q[1])]
    )
    return 0.5 * (arm.m1 * v1 @ v1 + I1 * w1**2 + arm.m2 * v2 @ v2 + I2 * w2**2)


def potential_energy(q: np.ndarray, arm: ArmParameters = ArmParameters()) -> float:
    """``V = g0 (m_1 y_c1 + m_2 y_c2)``, the heights of the links' centres of mass."""
    y1 = (arm.l1 / 2) * np.sin(q[0])
    y2 = arm.l1 * np.sin(q[0]) + (arm.l2 / 2) * np.sin(q[0] + q[1])
    return arm.gravity * (arm.m1 * y1 + arm.m2 * y2)


def mass_matrix(q: np.ndarray, arm: ArmParameters = ArmParameters()) -> np.ndarray:
    """``M(q)``, 2 x 2, symmetric positive definite: the kinetic energy is ``q'^T M(q) q' / 2``."""
    I1, I2 = arm.inertias
    c = arm.l2 / 2
    cos2 = np.cos(q[1])
    m11 = I1 + I2 + arm.m1 * (arm.l1 / 2) ** 2 + arm.m2 * (arm.l1**2 + c**2 + 2 * arm.l1 * c * cos2)
    m12 = I2 + arm.m2 * (c**2 + arm.l1 * c * cos2)
    m22 = I2 + arm.m2 * c**2
    return np.array([[m11, m12], [m12, m22]])


def coriolis(q: np.ndarray, qd: np.ndarray, arm: ArmParameters = ArmParameters()) -> np.ndarray:
    """``C(q, q') q'``: the Coriolis and centrifugal torques, ``dM/dt q' - dT/dq`` (only ``cos q_2`` varies)."""
    h = arm.m2 * arm.l1 * (arm.l2 / 2) * np.sin(q[1])
    return np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])


def gravity_torque(q: np.ndarray, arm: ArmParameters = ArmParameters()) -> np.ndarray:
    """``g(q) = dV/dq``: gravity's load on the joints, and so the torque the motors must apply to hold the arm still."""
    c = arm.l2 / 2
    outer = arm.m2 * c * np.cos(q[0] + q[1])
    return arm.gravity * np.array([(arm.m1 * arm.l1 / 2 + arm.m2 * arm.l1) * np.cos(q[0]) + outer, outer])


def forward_dynamics(q: np.ndarray, qd: np.ndarray, tau: np.ndarray, arm: ArmParameters = ArmParameters()):
    """``q'' = M(q)^-1 (tau - C(q, q') q' - g(q))``."""
    return np.linalg.solve(mass_matrix(q, arm), tau - coriolis(q, qd, arm) - gravity_torque(q, arm))


def simulate(q0, qd0, duration: float, dt: float = 1e-4, tau=(0.0, 0.0), arm: ArmParameters = ArmParameters()):
    """Integrate the equations of motion from ``(q0, q0')`` (classical Runge-Kutta); ``q`` and ``q'`` at the end."""
    x = np.concatenate([np.asarray(q0, float), np.asarray(qd0, float)])
    tau = np.asarray(tau, float)

    def f(x):
        return np.concatenate([x[2:], forward_dynamics(x[:2], x[2:], tau, arm)])

    for _ in range(round(duration / dt)):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x[:2], x[2:]
