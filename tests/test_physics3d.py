"""The spatial arm in MuJoCo (chapter 11): it follows the kinematic arm, and its dynamics are the derivation's."""

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import twolink_edu  # noqa: F401  (registers the environments)
from twolink_edu.dynamics3d import gravity_torque_3d, mass_matrix_3d
from twolink_edu.envs import REACH_3D_PHYSICS_ID, ReachEnv
from twolink_edu.envs.physics3d import SERVO_GAIN, Reach3DPhysicsEnv
from twolink_edu.kinematics import wrap_angle
from twolink_edu.kinematics3d import forward_kinematics_3d
from twolink_edu.task import ReachTask

FOLLOW_Q = 0.01
"""Bound on the joints' lag behind the kinematic arm (rad): the planar physics arm's, a full rate over a sub-step."""
FOLLOW_TIP = 2.0
"""Bound on the tip's distance from the kinematic arm's (a tenth of the target's side)."""


def test_check_env_passes_and_renders_offscreen():
    env = gym.make(REACH_3D_PHYSICS_ID, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8 and frame.std() > 10
    env.close()


@pytest.mark.parametrize("seed", range(4))
def test_without_gravity_and_with_ample_torque_it_follows_the_kinematic_arm_under_any_commands(seed):
    physical, kinematic = Reach3DPhysicsEnv(), ReachEnv(task=ReachTask(dims=3))
    physical.reset(seed=seed)
    kinematic.reset(seed=seed)
    rng = np.random.default_rng(seed)
    worst_q = worst_tip = 0.0
    for t in range(300):
        # stretches of random rates and of full rates that reverse: the hardest commands for a servo to follow
        a = rng.uniform(-1, 1, 3) if t % 20 < 10 else np.sign(rng.uniform(-1, 1, 3))
        info = physical.step(a)[4]
        kinematic.step(a)
        worst_q = max(worst_q, np.abs(wrap_angle(info["q"] - kinematic.q)).max())
        p_tip = physical.arms.positions()[1][0]
        worst_tip = max(worst_tip, np.linalg.norm(p_tip - kinematic.arms.positions()[1][0]))
        np.testing.assert_allclose(p_tip, forward_kinematics_3d(physical.data.qpos)[1], atol=1e-9)  # state = bodies
    assert worst_q <= FOLLOW_Q and worst_tip <= FOLLOW_TIP


def _at_rest(env: Reach3DPhysicsEnv, q: np.ndarray) -> None:
    env.data.qpos[:], env.data.qvel[:] = q, 0.0
    mujoco.mj_forward(env.model, env.data)


def test_the_derived_mass_matrix_is_mujocos():
    env = Reach3DPhysicsEnv()
    env.reset(seed=0)
    for q in np.random.default_rng(1).uniform(-np.pi, np.pi, (25, 3)):
        _at_rest(env, q)
        full = np.zeros((3, 3))
        mujoco.mj_fullM(env.model, env.data, full)
        np.testing.assert_allclose(mass_matrix_3d(q), full, rtol=1e-12, atol=1e-9)
        # the servos' time constant, inertia / kv, stays under a tenth of a sub-step (5 ms) in every pose
        assert np.linalg.eigvalsh(full).max() / SERVO_GAIN < 3e-4


def test_the_derived_holding_torques_are_mujocos_gravity_forces():
    env = Reach3DPhysicsEnv(gravity=981.0)
    env.reset(seed=0)
    for q in np.random.default_rng(2).uniform(-np.pi, np.pi, (25, 3)):
        _at_rest(env, q)
        np.testing.assert_allclose(gravity_torque_3d(q), env.data.qfrc_bias, rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("margin, holds", [(1.5, True), (0.5, False)])
def test_motors_hold_the_arm_out_level_exactly_when_they_exceed_the_derived_torque(margin, holds):
    level = np.array([0.3, 0.0, 0.0])  # both links horizontal: the shoulder carries the most
    needed = np.abs(gravity_torque_3d(level)).max()
    env = Reach3DPhysicsEnv(gravity=981.0, max_torque=margin * needed)
    env.reset(seed=0, options={"q": level, "target": (0.0, 100.0, 100.0)})
    for _ in range(20):  # a second: commanded to stay
        info = env.step(np.zeros(3))[4]
    sag = abs(wrap_angle(info["q"][1] - level[1]))
    assert (sag < 0.01) == holds, sag


def test_the_physical_arm_has_no_native_vector_form_but_sync_vectorisation_works():
    with pytest.raises(ValueError, match="no native vector form"):
        gym.make_vec(REACH_3D_PHYSICS_ID, num_envs=2)
    vec = gym.make_vec(REACH_3D_PHYSICS_ID, num_envs=2, vectorization_mode="sync")
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (2, 12)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"task": ReachTask()}, "dims=3"),
        ({"link_masses": (1.0, -1.0)}, "link_masses"),
        ({"max_torque": 0.0}, "max_torque"),
        ({"substeps": 0}, "substeps"),
    ],
)
def test_bad_options_are_clear_errors(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Reach3DPhysicsEnv(**kwargs)


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="the EGL default is Linux's")
def test_importing_the_package_first_lets_mujoco_render_without_a_display_and_keeps_a_users_choice():
    """A notebook that imports twolink_edu and then mujoco renders offscreen (MuJoCo reads MUJOCO_GL as it loads)."""
    import os
    import subprocess
    import sys

    probe = (
        "import os, twolink_edu, mujoco; print(os.environ['MUJOCO_GL']);"
        "from twolink_edu.envs.physics3d import Reach3DPhysicsEnv as E; e = E(render_mode='rgb_array');"
        "e.reset(seed=0); print(e.render().shape)"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.split() == ["egl", "(400,", "400,", "3)"], out.stdout + out.stderr
    mine = "import os, twolink_edu; print(os.environ['MUJOCO_GL'])"
    out = subprocess.run([sys.executable, "-c", mine], env={**env, "MUJOCO_GL": "osmesa"}, capture_output=True,
                         text=True, timeout=120)  # fmt: skip
    assert out.stdout.strip() == "osmesa", out.stdout + out.stderr
