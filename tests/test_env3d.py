"""The spatial reaching task (chapter 11): the planar task's rules in 3-D, behind the same Gymnasium interface."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import twolink_edu  # noqa: F401  (registers the environments)
from twolink_edu.envs import REACH_3D_ID, REACH_3D_SOUND_ID, ReachEnv
from twolink_edu.kinematics3d import forward_kinematics_3d, inverse_kinematics_3d
from twolink_edu.task import ReachTask

G = np.array([60.0, -80.0, 90.0])
SPATIAL = ReachTask(dims=3)


def start_at(env, target=G, q_offset=(0.0, 0.0, 0.0)):
    """Reset with the tip exactly on ``target`` (front shoulder, elbow up), or offset in joint space from there."""
    q_star = inverse_kinematics_3d(np.asarray(target))[0]
    return env.reset(seed=0, options={"target": target, "q": q_star + np.asarray(q_offset)})


@pytest.mark.parametrize("env_id", [REACH_3D_ID, REACH_3D_SOUND_ID])
def test_check_env_passes_and_the_spaces_are_three_joints_and_twelve_values(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    assert env.observation_space.shape == (12,) and env.action_space.shape == (3,)
    assert env.spec.max_episode_steps == 300
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8 and frame.std() > 0


def test_the_state_is_elbow_tip_and_base_relative_to_the_target_the_heading_and_the_inside_flag():
    env = ReachEnv(task=SPATIAL)
    q = np.array([0.4, -0.3, 1.1])
    obs, info = env.reset(seed=0, options={"target": G, "q": q})
    p_elbow, p_tip = forward_kinematics_3d(q)
    expected = np.concatenate([(p_elbow - G) / 200, (p_tip - G) / 200, -G / 200, [np.cos(0.4), np.sin(0.4), 0.0]])
    np.testing.assert_allclose(obs, expected.astype(np.float32))
    assert info["distance"] == pytest.approx(np.linalg.norm(p_tip - G))


def test_without_the_heading_two_poses_would_share_a_state_and_move_apart_under_one_command():
    """Why the state holds the heading: (q1, q2, q3) and (q1 + pi, pi - q2, -q3) put elbow and tip on the same
    points, and the same pitch command moves them apart."""
    q = np.array([0.4, -0.3, 1.1])
    mirrored = np.array([0.4 + np.pi, np.pi + 0.3, -1.1])
    env, twin = ReachEnv(task=SPATIAL), ReachEnv(task=SPATIAL)
    obs = env.reset(seed=0, options={"target": G, "q": q})[0]
    obs_twin = twin.reset(seed=0, options={"target": G, "q": mirrored})[0]
    np.testing.assert_allclose(obs[:9], obs_twin[:9], atol=1e-6)  # every position the same
    assert np.linalg.norm(obs[9:11] - obs_twin[9:11]) == pytest.approx(2.0)  # opposite headings tell them apart
    lift = np.array([0.0, 1.0, 0.0])
    assert np.abs(env.step(lift)[0][:9] - twin.step(lift)[0][:9]).max() > 0.05


def test_holding_the_tip_in_the_cube_for_50_steps_succeeds_with_the_planar_rewards():
    env = ReachEnv(task=SPATIAL)
    obs, info = start_at(env)
    assert info["inside"] and obs[-1] == 1.0 and info["distance"] < 1e-9
    rewards = []
    for t in range(1, 51):
        obs, r, terminated, truncated, info = env.step(np.zeros(3))
        rewards.append(r)
        assert terminated == (t == 50) and not truncated
    assert rewards[:-1] == [pytest.approx(1.0)] * 49 and rewards[-1] == pytest.approx(11.0)  # +1 a step, +10 once
    assert info["is_success"]


def test_a_tip_just_outside_a_face_of_the_cube_is_outside_and_each_joint_moves_by_its_rate():
    env = ReachEnv(task=SPATIAL)
    for axis in range(3):
        outside = G.copy()
        outside[axis] += 10.5
        q_star = inverse_kinematics_3d(G)[0]
        env.reset(seed=0, options={"target": outside, "q": q_star})
        assert not env.step(np.zeros(3))[4]["inside"]
    env.reset(seed=0, options={"target": G, "q": (0.0, 0.0, 0.0)})
    info = env.step(np.array([1.0, -0.5, 0.25]))[4]
    np.testing.assert_allclose(info["q"], [0.1, -0.05, 0.025])


def test_the_sound_variant_pays_back_a_broken_hold():
    sound = ReachEnv(task=ReachTask(dims=3, refund_broken_holds=True))
    start_at(sound)
    for _ in range(5):
        sound.step(np.zeros(3))
    r = sound.step(np.array([1.0, 1.0, 1.0]))[1]  # the tip leaves after 5 steps inside
    assert r < -5  # the five +1s paid back, beside the distance term


def test_every_target_cube_drawn_lies_inside_the_workspace():
    task = SPATIAL
    env = ReachEnv(task=task)
    h = task.target_size / 2
    corners = np.array([[i, j, k] for i in (-h, h) for j in (-h, h) for k in (-h, h)])
    for seed in range(200):
        target = env.reset(seed=seed)[1]["target"]
        assert np.linalg.norm(target + corners, axis=-1).max() <= task.reach


def test_the_vector_env_repeats_scalar_envs_number_for_number():
    vec = gym.make_vec(REACH_3D_ID, num_envs=3)
    obs, _ = vec.reset(seed=7)
    singles = [gym.make(REACH_3D_ID) for _ in range(3)]
    np.testing.assert_array_equal(obs, np.stack([e.reset(seed=7 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        obs, r, *_ = vec.step(a)
        steps = [e.step(a[i]) for i, e in enumerate(singles)]
        np.testing.assert_array_equal(obs, np.stack([s[0] for s in steps]))
        np.testing.assert_array_equal(r, [s[1] for s in steps])


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"target": (100.0, 50.0)}, r"3 finite numbers \(x, y, z\)"),
        ({"target": (150.0, 150.0, 0.0)}, "within that shell"),
        ({"q": (0.0, 0.0)}, "3 finite joint angles"),
    ],
)
def test_bad_targets_and_angles_are_clear_errors(bad, message):
    with pytest.raises(ValueError, match=message):
        ReachEnv(task=SPATIAL).reset(seed=0, options=bad)


def test_a_planar_action_is_an_error_that_names_three_joints():
    env = ReachEnv(task=SPATIAL)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"expected \(3,\)"):
        env.step(np.zeros(2))


def test_the_planar_physics_arm_refuses_a_spatial_task():
    with pytest.raises(ValueError, match="planar"):
        gym.make("twolink_edu/ReachPhysics-v0", task=SPATIAL)


@pytest.mark.parametrize("env_id", [REACH_3D_ID, "twolink_edu/Reach3DPhysics-v0"])
def test_stable_baselines3_checks_and_trains_on_the_spatial_arm_unchanged(env_id):
    """The field's own library takes the environments as they are (its env checker, and a few hundred steps of
    its DDPG and TD3)."""
    sb3 = pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    sb3_check_env(gym.make(env_id).unwrapped)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small networks: threads only contend with the other test processes
    try:
        for algo in (sb3.DDPG, sb3.TD3):
            small = {"net_arch": [32, 32]}
            model = algo("MlpPolicy", gym.make(env_id), learning_starts=50, batch_size=16, seed=0, policy_kwargs=small)
            model.learn(total_timesteps=150)
    finally:
        torch.set_num_threads(threads)
    action, _ = model.predict(model.get_env().reset(), deterministic=True)
    assert action.shape == (1, 3)


def test_the_readmes_example_of_the_spatial_arm_runs():
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", readme, flags=re.S) if "Reach3D-v0" in b]
    scope: dict = {}
    exec(block, scope)
    assert scope["obs"].shape == (12,) and scope["physical"].unwrapped.arms.model.opt.gravity[2] == -981.0


def test_the_fixed_target_mode_keeps_one_target_the_planes_at_the_shoulders_height_by_default():
    env = ReachEnv(target_mode="fixed", task=SPATIAL)
    targets = {tuple(env.reset(seed=s)[1]["target"]) for s in range(5)}
    assert targets == {(100.0, 100.0, 0.0)}
    assert tuple(ReachEnv(target_mode="fixed", target=G, task=SPATIAL).reset(seed=0)[1]["target"]) == tuple(G)
