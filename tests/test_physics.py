"""The pymunk arm (chapter 03): same interface and rules as Reach-v0, agreement with it, gravity, limits."""

import gymnasium as gym
import numpy as np
import pymunk
import pytest
from gymnasium.utils.env_checker import check_env

import twolink_edu  # noqa: F401
from twolink_edu.control import IKController
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.envs.physics import ReachPhysicsEnv
from twolink_edu.evaluation import evaluate
from twolink_edu.kinematics import forward_kinematics, inverse_kinematics, wrap_angle

# With the defaults (no gravity, ample torque, 10 sub-steps) the physics arm trails the kinematic one by at most
# one sub-step of motion, 0.1 rad / 10 at full rate, plus the constraint solver's slack.
JOINT_TOLERANCE = 0.011  # rad
TIP_TOLERANCE = 3.5  # units (the arm is 200 long)


def test_check_env_passes():
    check_env(gym.make("twolink_edu/ReachPhysics-v0", render_mode="rgb_array").unwrapped, skip_render_check=False)


def test_same_spaces_and_info_as_the_kinematic_arm():
    kin, phys = gym.make("twolink_edu/Reach-v0"), gym.make("twolink_edu/ReachPhysics-v0")
    assert kin.observation_space == phys.observation_space and kin.action_space == phys.action_space
    obs_k, info_k = kin.reset(seed=5)
    obs_p, info_p = phys.reset(seed=5)
    assert set(info_k) == set(info_p)
    np.testing.assert_allclose(obs_p, obs_k, atol=1e-6)  # same start: the same seed draws the same target and q


def test_pymunk_motor_sign_convention():
    """SimpleMotor(a, b, rate) drives b.angular_velocity - a.angular_velocity to -rate."""
    space = pymunk.Space()
    body = pymunk.Body(1.0, 100.0)
    space.add(body, pymunk.PivotJoint(space.static_body, body, (0, 0)))
    motor = pymunk.SimpleMotor(space.static_body, body, 1.5)
    space.add(motor)
    for _ in range(5):
        space.step(0.01)
    assert body.angular_velocity == pytest.approx(-1.5)


def test_physics_arm_follows_the_kinematic_arm_within_tolerance():
    worst_q, worst_tip = 0.0, 0.0
    for seed in range(3):
        kin, phys = ReachEnv(), ReachPhysicsEnv()
        kin.reset(seed=seed)
        phys.reset(seed=seed)
        rng, a = np.random.default_rng(seed), np.zeros(2)
        for _ in range(120):
            a = np.clip(a + rng.normal(0.0, 0.5, size=2), -1.0, 1.0)  # a random walk of commands
            *_, end_k, info_k = kin.step(a)
            *_, end_p, info_p = phys.step(a)
            worst_q = max(worst_q, np.abs(wrap_angle(info_k["q"] - info_p["q"])).max())
            tip_p = phys.arms.positions()[1][0]
            worst_tip = max(worst_tip, np.hypot(*(forward_kinematics(info_k["q"])[1] - tip_p)))
            assert not end_k and not end_p
    assert 0.0 < worst_q < JOINT_TOLERANCE
    assert worst_tip < TIP_TOLERANCE


def test_the_lag_does_not_accumulate():
    """Start, run at full rate, stop: the physics arm ends where the kinematic one does."""
    kin, phys = ReachEnv(), ReachPhysicsEnv()
    start = {"q": (0.2, -0.4), "target": (100.0, 0.0)}
    kin.reset(seed=0, options=start)
    phys.reset(seed=0, options=start)
    for a in [np.array([1.0, -1.0])] * 20 + [np.zeros(2)] * 3:
        *_, info_k = kin.step(a)
        *_, info_p = phys.step(a)
    assert np.abs(wrap_angle(info_k["q"] - info_p["q"])).max() < 2e-3


def test_gravity_with_a_small_torque_limit_makes_the_arm_sag():
    def tip_drop(**physics):
        env = ReachPhysicsEnv(**physics)
        env.reset(seed=0, options={"q": (0.0, 0.0), "target": (100.0, 50.0)})
        y0 = env.arms.positions()[1][0, 1]
        for _ in range(20):
            env.step(np.zeros(2))
        return y0 - env.arms.positions()[1][0, 1]

    assert abs(tip_drop()) < 0.5  # no gravity: holds still
    assert abs(tip_drop(gravity=981.0)) < 0.5  # gravity, ample torque: the motors hold it
    assert tip_drop(gravity=981.0, max_torque=1e5) > 50.0  # gravity, weak motors: it falls


def test_ik_controller_succeeds_on_the_physics_arm():
    result = evaluate(IKController(), "twolink_edu/ReachPhysics-v0")
    assert result.success_rate >= 0.95


def test_joint_limits_hold():
    limits = ((-1.0, 1.0), (-0.5, 0.5))
    env = ReachPhysicsEnv(joint_limits=limits)
    _, info = env.reset(seed=0, options={"q": (2.0, 0.0)})  # outside: clipped into the limits
    assert info["q"][0] == pytest.approx(1.0)
    for _ in range(30):
        *_, info = env.step(np.array([-1.0, 1.0]))
    assert info["q"][0] >= -1.0 - 0.02 and info["q"][1] <= 0.5 + 0.02


def test_success_and_rules_are_the_kinematic_ones():
    env = ReachPhysicsEnv()
    g = np.array([60.0, 90.0])
    env.reset(seed=0, options={"target": g, "q": inverse_kinematics(g)[0]})
    total, steps = 0.0, 0
    terminated = False
    while not terminated:
        _, r, terminated, truncated, info = env.step(np.zeros(2))
        total, steps = total + r, steps + 1
        assert not truncated
    assert steps == 50 and info["is_success"]
    assert total == pytest.approx(60.0, abs=0.05)


def test_seeded_runs_repeat_exactly():
    def run():
        env = ReachPhysicsEnv(gravity=981.0, max_torque=2e5)
        obs, _ = env.reset(seed=3)
        rng = np.random.default_rng(0)
        return np.array([obs] + [env.step(rng.uniform(-1, 1, size=2))[0] for _ in range(30)])

    assert np.array_equal(run(), run())


@pytest.mark.parametrize(
    "options,match",
    [
        ({"max_torque": 0.0}, "max_torque"),
        ({"gravity": np.nan}, "gravity"),
        ({"link_masses": (1.0, -1.0)}, "link_masses"),
        ({"substeps": 0}, "substeps"),
        ({"step_time": -0.1}, "step_time"),
        ({"joint_limits": ((1.0, -1.0), (0.0, 1.0))}, "min < max"),
        ({"joint_limits": (1.0, 2.0)}, "joint_limits"),
    ],
)
def test_bad_physics_options(options, match):
    with pytest.raises(ValueError, match=match):
        ReachPhysicsEnv(**options)


def test_bad_actions():
    env = ReachPhysicsEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
