"""The two-link arm as a physical system in pymunk (chapter 03): ``twolink_edu/ReachPhysics-v0``.

Each link is a rigid body (a thin box of mass ``m``, moment ``m (l^2 + w^2) / 12`` about its
centre); a ``PivotJoint`` pins link 1 to the base and link 2 to link 1's end.  Each joint is
driven by a ``SimpleMotor`` with a finite ``max_force`` (the torque limit) that holds the
joint's angular velocity at the commanded rate ``a * omega_max``, where
``omega_max = delta_q / step_time``, so a full rate turns a joint by at most ``delta_q``
(0.1 rad) per env step, as on the kinematic arm.  One env step is ``substeps`` physics steps.

pymunk facts this relies on (pymunk 7, checked in the tests):

* ``SimpleMotor(a, b, rate)`` drives ``b.angular_velocity - a.angular_velocity`` to **-rate**;
  so the rate given to the motor is minus the joint rate wanted.
* Positions are integrated before velocities inside a step: a change of joint rate shows up
  one sub-step late, and the joints trail the kinematic arm by at most ``|rate| * step_time /
  substeps`` (0.01 rad at full rate) -- a lag that does not accumulate.
* Constraints are solved iteratively: the links drift from exact forward kinematics by a
  fraction of a unit.  The state is computed from the bodies, the physical truth.
* Links get a common ``ShapeFilter(group=...)``, so they do not collide with each other.

Options: gravity (the arm in a vertical plane), the motors' torque limit, link masses,
joint limits, sub-steps.  Defaults: no gravity, ample torque -- then the arm moves like the
kinematic one.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pymunk

from twolink_edu import config
from twolink_edu.envs.base import ArmEnv, Arms, check_physics
from twolink_edu.kinematics import wrap_angle
from twolink_edu.task import ReachTask


class PhysicsArms(Arms):
    """N pymunk arms, each in its own ``pymunk.Space`` (rebuilt at every reset, for determinism).

    Parameters
    ----------
    gravity : downward acceleration in units/s^2 (0 = the arm lies in a horizontal plane).
    max_torque : the motors' ``max_force``, the largest torque a joint motor can apply.
    link_masses : mass of link 1 and link 2.
    joint_limits : ``((q1_min, q1_max), (q2_min, q2_max))`` in radians, or ``None``.
        Start angles outside the limits are clipped into them.
    substeps : physics steps per env step.
    step_time : simulated seconds per env step.
    """

    def __init__(
        self,
        n: int,
        task: ReachTask,
        target_mode: str = "random",
        target: Any = None,
        *,
        gravity: float = 0.0,
        max_torque: float = config.MAX_TORQUE,
        link_masses: Sequence[float] = (config.LINK_MASS, config.LINK_MASS),
        joint_limits: Any = None,
        substeps: int = config.SUBSTEPS,
        step_time: float = config.STEP_TIME,
    ) -> None:
        if task.dims != 2:
            raise ValueError("ReachPhysics-v0 is the planar pymunk arm: a task of dims=3 is the spatial arm's")
        super().__init__(n, task, target_mode, target)
        if task.action_delay:
            raise ValueError("ReachPhysics-v0 does not model a command delay: use twolink_edu/Reach-v0 with "
                             "ReachTask(action_delay=N)")  # fmt: skip
        if joint_limits is not None:
            joint_limits = np.asarray(joint_limits, dtype=float)
            if joint_limits.shape != (2, 2) or not np.all(np.isfinite(joint_limits)):
                raise ValueError(f"joint_limits must be ((q1_min, q1_max), (q2_min, q2_max)), got {joint_limits!r}")
            if not np.all(joint_limits[:, 0] < joint_limits[:, 1]):
                raise ValueError(f"each joint limit needs min < max, got {joint_limits.tolist()}")
        self.gravity, self.max_torque, self.masses, self.substeps, self.step_time = check_physics(
            gravity, max_torque, link_masses, substeps, step_time
        )
        self.joint_limits = joint_limits
        self.omega_max = task.delta_q / self.step_time
        self.spaces: list[pymunk.Space | None] = [None] * n
        self.bodies: list[tuple[pymunk.Body, pymunk.Body]] = [None] * n  # type: ignore[list-item]
        self.motors: list[tuple[pymunk.SimpleMotor, pymunk.SimpleMotor]] = [None] * n  # type: ignore[list-item]
        for i in range(n):
            self.place(i, np.zeros(2))

    def place(self, i: int, q: np.ndarray) -> None:
        """Build arm ``i``'s space with the arm at rest at joint angles ``q``.

        Shown in chapter 03.
        """
        if self.joint_limits is not None:
            q = np.clip(q, self.joint_limits[:, 0], self.joint_limits[:, 1])
        task = self.task
        space = pymunk.Space()
        space.gravity = (0.0, -self.gravity)
        p_elbow = task.l1 * np.array([np.cos(q[0]), np.sin(q[0])])
        links = []
        for length, mass, angle, start in (
            (task.l1, self.masses[0], q[0], np.zeros(2)),
            (task.l2, self.masses[1], q[0] + q[1], p_elbow),
        ):
            body = pymunk.Body(mass, pymunk.moment_for_box(mass, (length, config.LINK_WIDTH)))
            body.angle = float(angle)
            body.position = tuple(start + 0.5 * length * np.array([np.cos(angle), np.sin(angle)]))
            shape = pymunk.Segment(body, (-length / 2, 0), (length / 2, 0), config.LINK_WIDTH / 2)
            shape.filter = pymunk.ShapeFilter(group=1)  # the links pass through each other
            space.add(body, shape)
            links.append(body)
        link1, link2 = links
        motors = (pymunk.SimpleMotor(space.static_body, link1, 0.0), pymunk.SimpleMotor(link1, link2, 0.0))
        for motor in motors:
            motor.max_force = self.max_torque
        space.add(
            pymunk.PivotJoint(space.static_body, link1, (0.0, 0.0)), pymunk.PivotJoint(link1, link2, tuple(p_elbow))
        )
        space.add(*motors)
        if self.joint_limits is not None:
            (lo1, hi1), (lo2, hi2) = self.joint_limits
            space.add(
                pymunk.RotaryLimitJoint(space.static_body, link1, lo1, hi1),
                pymunk.RotaryLimitJoint(link1, link2, lo2, hi2),
            )
        self.spaces[i], self.bodies[i], self.motors[i] = space, (link1, link2), motors

    def move(self, a: np.ndarray) -> None:
        """Command joint rates ``a * omega_max`` and run ``substeps`` physics steps."""
        dt = self.step_time / self.substeps
        for space, motors, rates in zip(self.spaces, self.motors, a, strict=True):
            for motor, rate in zip(motors, rates, strict=True):
                motor.rate = -float(rate) * self.omega_max  # SimpleMotor drives b.w - a.w to -rate
            for _ in range(self.substeps):
                space.step(dt)

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Elbow and tip from the bodies themselves: the ends of link 1 and link 2."""
        p_elbow = np.array([link1.local_to_world((self.task.l1 / 2, 0.0)) for link1, _ in self.bodies])
        p_tip = np.array([link2.local_to_world((self.task.l2 / 2, 0.0)) for _, link2 in self.bodies])
        return p_elbow, p_tip

    @property
    def q(self) -> np.ndarray:
        """Joint angles from the bodies' angles: ``q1`` of link 1, ``q2`` of link 2 relative to link 1."""
        angles = np.array([[link1.angle, link2.angle] for link1, link2 in self.bodies])
        return wrap_angle(np.stack([angles[:, 0], angles[:, 1] - angles[:, 0]], axis=-1))


class ReachPhysicsEnv(ArmEnv):
    """The reaching task on a physical pymunk arm (``twolink_edu/ReachPhysics-v0``).

    Same spaces, state, reward and episode rules as ``twolink_edu/Reach-v0``; the action is
    the joints' commanded rates (a full rate: ``delta_q / step_time`` rad/s).  Keyword options
    as :class:`PhysicsArms` (gravity, max_torque, link_masses, joint_limits, substeps,
    step_time), plus ``render_mode``, ``target_mode``, ``target`` and ``task`` as ``Reach-v0``.
    """

    def __init__(
        self,
        render_mode: str | None = None,
        target_mode: str = "random",
        target: Any = None,
        task: ReachTask | None = None,
        **physics: Any,
    ) -> None:
        super().__init__(PhysicsArms(1, task or ReachTask(), target_mode, target, **physics), render_mode)

    @property
    def space(self) -> pymunk.Space:
        """The pymunk space of the present episode."""
        return self.arms.spaces[0]

    def frame(self) -> np.ndarray:
        from twolink_edu.drawing import render_space_rgb

        return render_space_rgb(self.space, self.arms.g[0], self.task)


def pymunk_motion(q0, duration: float, tau=(0.0, 0.0), gravity: float = config.GRAVITY, steps: int = 3000):
    """The same motion simulated by pymunk: the ``ReachPhysics-v0`` arm without its motors, torques ``tau`` applied.

    Starts at rest at ``q0`` and runs ``steps`` physics steps over ``duration`` seconds; returns ``q`` and ``q'``.
    The joint-2 torque turns link 2 and, as its reaction, link 1 back.
    """
    arms = PhysicsArms(1, ReachTask(), gravity=gravity)
    arms.place(0, np.asarray(q0, dtype=float))
    space, (link1, link2) = arms.spaces[0], arms.bodies[0]
    space.remove(*arms.motors[0])
    for _ in range(steps):
        link1.torque, link2.torque = tau[0] - tau[1], tau[1]
        space.step(duration / steps)
    q = np.array([link1.angle, link2.angle - link1.angle])
    qd = np.array([link1.angular_velocity, link2.angular_velocity - link1.angular_velocity])
    return q, qd
