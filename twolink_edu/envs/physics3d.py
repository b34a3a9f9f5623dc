"""The spatial arm as a physical system in MuJoCo (chapter 11): ``twolink_edu/Reach3DPhysics-v0``.

The model is written by :func:`arm_mjcf` as MJCF, MuJoCo's XML: two links, each the planar arm's square bar of
mass ``m``, length ``l`` and width ``w`` (its inertia given explicitly, as :mod:`twolink_edu.dynamics3d` derives
the arm's dynamics with it: ``m (l^2 + w^2) / 12`` across the link, ``m w^2 / 6`` along it), hinged as the DH
table of :mod:`twolink_edu.kinematics3d` says: the upper arm turns about the vertical axis (base yaw ``q1``) and
about a horizontal axis at the shoulder (``q2``), the forearm about a parallel axis at the elbow (``q3``).  The two
joints at the shoulder belong to one body, so no massless turret is needed.  Each joint has a velocity servo,
torque ``kv (rate - qdot)`` clipped to ``+-max_torque``, that drives it at the commanded rate
``a * delta_q / step_time`` (a full rate turns a joint by ``delta_q`` per env step, as on the kinematic arm);
MuJoCo's ``implicitfast`` integrator keeps the stiff servo stable.  One env step is ``substeps`` physics steps.
The links do not collide (with each other or anything).

Options: gravity (``-z``, 0 by default), the servos' torque limit, the link masses, sub-steps.  Defaults: no
gravity, ample torque -- then the arm moves like the kinematic one, a sub-step behind at most.

Rendering is offscreen (``render_mode="rgb_array"``): on Linux without a display, importing ``twolink_edu`` tells
MuJoCo to use EGL unless ``MUJOCO_GL`` says otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

try:
    import mujoco  # twolink_edu's own import has set MUJOCO_GL (offscreen rendering without a display)
except RuntimeError as err:  # MuJoCo refuses a MUJOCO_GL it does not know, as it is imported
    raise ValueError(
        f"MuJoCo cannot start: {err}; set MUJOCO_GL=egl (offscreen, the default), osmesa or glfw, or unset it"
    ) from None

from twolink_edu import config
from twolink_edu.dynamics import ArmParameters
from twolink_edu.dynamics3d import axial_inertias
from twolink_edu.envs.base import ArmEnv, Arms, check_physics
from twolink_edu.kinematics import wrap_angle
from twolink_edu.task import ReachTask

SERVO_GAIN = 1e8
"""The velocity servos' gain ``kv`` (torque per rad/s): with ample torque a joint reaches its rate within a sub-step
or two (its time constant, inertia / kv, is below 0.3 ms for every pose: under a tenth of a 5 ms sub-step)."""
JOINTS = ("yaw", "shoulder", "elbow")


def _num(x: float) -> str:
    """A number as MJCF reads it back exactly."""
    return f"{float(x):.17g}"


def arm_mjcf(
    task: ReachTask,
    masses: Sequence[float] = (config.LINK_MASS, config.LINK_MASS),
    gravity: float = 0.0,
    max_torque: float = config.MAX_TORQUE,
    timestep: float = config.STEP_TIME / config.SUBSTEPS,
) -> str:
    """The spatial arm as an MJCF document (lengths in the task's units, links along their body's x axis)."""
    arm = ArmParameters(m1=masses[0], m2=masses[1], l1=task.l1, l2=task.l2, width=config.LINK_WIDTH)
    links = []
    for length, mass, along, across in zip((task.l1, task.l2), masses, axial_inertias(arm), arm.inertias, strict=True):
        inertia = f"{_num(along)} {_num(across)} {_num(across)}"  # principal moments: the link lies along x
        centre = _num(length / 2)
        links.append((length, f'<inertial pos="{centre} 0 0" mass="{_num(mass)}" diaginertia="{inertia}"/>'))
    (l1, inertial1), (l2, inertial2) = links
    radius = config.LINK_WIDTH  # drawn twice as thick as the links are, to be seen from afar (no collisions)
    h = task.target_size / 2
    servos = "\n".join(
        f'    <velocity name="{j}" joint="{j}" kv="{_num(SERVO_GAIN)}" forcelimited="true" '
        f'forcerange="{_num(-max_torque)} {_num(max_torque)}"/>'
        for j in JOINTS
    )
    reach = task.reach
    return f"""<mujoco model="spatial arm">
  <compiler angle="radian" inertiafromgeom="false"/>
  <option timestep="{_num(timestep)}" gravity="0 0 {_num(-gravity)}" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual><global offwidth="640" offheight="640"/><map znear="0.01" zfar="50"/></visual>
  <statistic center="0 0 0" extent="{_num(reach)}"/>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.95 0.96 0.98" rgb2="0.7 0.75 0.82" width="64"
             height="64"/>
  </asset>
  <worldbody>
    <light pos="0 0 {_num(3 * reach)}" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" pos="0 0 {_num(-1.05 * reach)}" size="{_num(1.2 * reach)} {_num(1.2 * reach)} 1"
          rgba="0.92 0.92 0.92 1"/>
    <geom name="base" type="cylinder" pos="0 0 {_num(-radius)}" size="{_num(3 * radius)} {_num(radius)}"
          rgba="0.2 0.2 0.2 1"/>
    <geom name="pedestal" type="cylinder" fromto="0 0 {_num(-1.05 * reach)} 0 0 {_num(-2 * radius)}"
          size="{_num(1.5 * radius)}" rgba="0.45 0.45 0.45 1"/>
    <body name="upper_arm">
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <joint name="shoulder" type="hinge" axis="0 -1 0"/>
      {inertial1}
      <geom type="capsule" fromto="0 0 0 {_num(l1)} 0 0" size="{_num(radius)}" rgba="0.12 0.31 0.47 1"/>
      <body name="forearm" pos="{_num(l1)} 0 0">
        <joint name="elbow" type="hinge" axis="0 -1 0"/>
        {inertial2}
        <geom type="capsule" fromto="0 0 0 {_num(l2)} 0 0" size="{_num(radius)}" rgba="0.12 0.31 0.47 1"/>
        <site name="tip" pos="{_num(l2)} 0 0" size="{_num(1.2 * radius)}" rgba="0.86 0.08 0.24 1"/>
      </body>
    </body>
    <body name="target" mocap="true">
      <geom type="box" size="{_num(h)} {_num(h)} {_num(h)}" rgba="0.88 0.48 0.22 0.45"/>
    </body>
  </worldbody>
  <actuator>
{servos}
  </actuator>
</mujoco>
"""


class PhysicsArms3D(Arms):
    """N MuJoCo arms: one model, one ``MjData`` per arm.

    Parameters
    ----------
    gravity : downward acceleration along ``-z`` in units/s^2 (0: weightless).
    max_torque : the largest torque a joint's servo applies.
    link_masses : masses of the upper arm and the forearm.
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
        substeps: int = config.SUBSTEPS,
        step_time: float = config.STEP_TIME,
    ) -> None:
        if task.dims != 3:
            raise ValueError("Reach3DPhysics-v0 is the spatial arm: its task needs dims=3 (ReachTask(dims=3))")
        if task.action_delay:
            raise ValueError("Reach3DPhysics-v0 does not model a command delay")
        super().__init__(n, task, target_mode, target)
        gravity, max_torque, masses, self.substeps, self.step_time = check_physics(
            gravity, max_torque, link_masses, substeps, step_time
        )
        self.omega_max = task.delta_q / self.step_time
        self.model = mujoco.MjModel.from_xml_string(
            arm_mjcf(task, masses, gravity, max_torque, self.step_time / self.substeps)
        )
        self.data = [mujoco.MjData(self.model) for _ in range(n)]
        self._tip = self.model.site("tip").id
        self._forearm = self.model.body("forearm").id
        for i in range(n):
            self.place(i, np.zeros(3))

    def place(self, i: int, q: np.ndarray) -> None:
        """Put arm ``i`` at rest at joint angles ``q`` (and its target cube where the episode's target is)."""
        data = self.data[i]
        mujoco.mj_resetData(self.model, data)
        data.qpos[:] = q
        data.mocap_pos[0] = self.g[i]
        mujoco.mj_forward(self.model, data)

    def move(self, a: np.ndarray) -> None:
        """Command joint rates ``a * omega_max`` and run ``substeps`` physics steps."""
        for data, rates in zip(self.data, a, strict=True):
            data.ctrl[:] = rates * self.omega_max
            mujoco.mj_step(self.model, data, nstep=self.substeps)
            mujoco.mj_kinematics(self.model, data)  # mj_step leaves the bodies where its last step began

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Elbow and tip from the simulation: the forearm's origin and the tip's site."""
        p_elbow = np.array([data.xpos[self._forearm] for data in self.data])
        p_tip = np.array([data.site_xpos[self._tip] for data in self.data])
        return p_elbow, p_tip

    @property
    def q(self) -> np.ndarray:
        """Joint angles (wrapped to ``[-pi, pi)``; MuJoCo's hinges count turns)."""
        return wrap_angle(np.array([data.qpos.copy() for data in self.data]))


class Reach3DPhysicsEnv(ArmEnv):
    """The reaching task on the physical spatial arm in MuJoCo (``twolink_edu/Reach3DPhysics-v0``).

    Same spaces, state, reward and episode rules as ``twolink_edu/Reach3D-v0``; the action is the joints'
    commanded rates (a full rate: ``delta_q / step_time`` rad/s).  Keyword options as :class:`PhysicsArms3D`
    (gravity, max_torque, link_masses, substeps, step_time), plus ``render_mode``, ``target_mode``, ``target`` and
    ``task`` as ``Reach3D-v0``.
    """

    def __init__(
        self,
        render_mode: str | None = None,
        target_mode: str = "random",
        target: Any = None,
        task: ReachTask | None = None,
        **physics: Any,
    ) -> None:
        super().__init__(PhysicsArms3D(1, task or ReachTask(dims=3), target_mode, target, **physics), render_mode)
        self._renderer = None

    @property
    def model(self) -> mujoco.MjModel:
        return self.arms.model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo state of the present episode."""
        return self.arms.data[0]

    def frame(self, size: int = 400) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, size, size)
            self._camera = mujoco.MjvCamera()
            self._camera.lookat[:] = (0.0, 0.0, 0.0)
            self._camera.distance, self._camera.azimuth, self._camera.elevation = 2.8 * self.task.reach, 135.0, -25.0
        self._renderer.update_scene(self.data, self._camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
