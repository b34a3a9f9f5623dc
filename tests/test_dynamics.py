"""The arm's equations of motion (chapter 03): each term from the Lagrangian, and the whole against pymunk."""

import numpy as np
import pytest

from twolink_edu import config
from twolink_edu.dynamics import (
    ArmParameters,
    coriolis,
    gravity_torque,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    simulate,
)
from twolink_edu.envs.physics import pymunk_motion

ARM = ArmParameters(m1=1.3, m2=0.7)  # unequal masses: a swapped index would show
RNG = np.random.default_rng(0)
STATES = [(RNG.uniform(-np.pi, np.pi, 2), RNG.normal(0, 2, 2)) for _ in range(5)]


@pytest.mark.parametrize("q, qd", STATES)
def test_the_mass_matrix_is_the_kinetic_energy(q, qd):
    """``T = q'^T M(q) q' / 2``, T summed from each link's centre velocity and spin; M symmetric positive definite."""
    M = mass_matrix(q, ARM)
    assert qd @ M @ qd / 2 == pytest.approx(kinetic_energy(q, qd, ARM), rel=1e-12)
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)


@pytest.mark.parametrize("q, qd", STATES)
def test_gravity_torque_is_the_gradient_of_the_potential(q, qd):
    h = 1e-6
    dV = [(potential_energy(q + h * e, ARM) - potential_energy(q - h * e, ARM)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(gravity_torque(q, ARM), dV, rtol=1e-7, atol=1e-6)


@pytest.mark.parametrize("q, qd", STATES)
def test_coriolis_is_what_the_euler_lagrange_equations_leave(q, qd):
    """``d/dt (dT/dq') - dT/dq = M q'' + (dM/dt q' - dT/dq)``: the bracket is ``C(q, q') q'``."""
    h = 1e-6
    dM = [(mass_matrix(q + h * e, ARM) - mass_matrix(q - h * e, ARM)) / (2 * h) for e in np.eye(2)]
    M_dot = sum(dM[k] * qd[k] for k in range(2))
    dT_dq = [(kinetic_energy(q + h * e, qd, ARM) - kinetic_energy(q - h * e, qd, ARM)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(coriolis(q, qd, ARM), M_dot @ qd - dT_dq, rtol=1e-6, atol=1e-3)


Q_TOL, QD_TOL = 2e-3, 2e-2
"""How close pymunk (an iterative constraint solver, 3000 steps) and the equations (Runge-Kutta) agree after 0.3 s."""


@pytest.mark.parametrize("q0", [(0.0, 0.0), (0.4, 1.0), (-1.0, 2.0)])
def test_the_arm_falls_as_the_equations_of_motion_say(q0):
    """From rest under gravity, no torque: the arm swings about half a radian in 0.3 s."""
    q, qd = pymunk_motion(q0, 0.3)
    q_eq, qd_eq = simulate(q0, (0.0, 0.0), 0.3, arm=ArmParameters())
    assert np.abs(q - np.asarray(q0)).max() > 0.3  # it did move
    np.testing.assert_allclose(q, q_eq, atol=Q_TOL)
    np.testing.assert_allclose(qd, qd_eq, atol=QD_TOL)


def test_joint_torques_turn_the_arm_as_the_equations_of_motion_say():
    """No gravity, constant motor torques: the coupling of M(q) and the Coriolis terms at work."""
    tau = (4e4, -1.5e4)
    q, qd = pymunk_motion((0.3, 0.8), 0.3, tau=tau, gravity=0.0)
    q_eq, qd_eq = simulate((0.3, 0.8), (0.0, 0.0), 0.3, tau=tau, arm=ArmParameters(gravity=0.0))
    assert np.abs(qd).max() > 1.0
    np.testing.assert_allclose(q, q_eq, atol=Q_TOL)
    np.testing.assert_allclose(qd, qd_eq, atol=QD_TOL)


def test_the_holding_torque_of_the_stretched_arm():
    """Arm horizontal: ``g_1(0, 0) = g0 (m_1 l_1/2 + m_2 (l_1 + l_2/2))``, about 2e5 for the default arm."""
    g = config.GRAVITY
    assert gravity_torque(np.zeros(2))[0] == pytest.approx(g * (1.0 * 50 + 1.0 * (100 + 50)))
    assert gravity_torque(np.array([np.pi / 2, 0.0])) == pytest.approx([0.0, 0.0], abs=1e-9)  # upright: no load
