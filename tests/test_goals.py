"""The arms as goal-conditioned envs: Gymnasium's and SB3's checks, compute_reward as the step's reward (for any goal
put in the target's place), the sparse reward, and SB3's DDPG with its HerReplayBuffer training on them."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

from twolink_edu.envs import GOALS, GoalReachEnv, ReachEnv
from twolink_edu.envs.kinematic import KinematicArms
from twolink_edu.task import ReachTask

PLANAR, PLANAR_SPARSE = "twolink_edu/ReachGoal-v0", "twolink_edu/ReachGoalSparse-v0"
SPATIAL = "twolink_edu/Reach3DGoal-v0"


def test_every_arm_is_registered_as_a_dense_and_a_sparse_goal_env():
    ids = [g.id for g in GOALS]
    for arm in ("Reach", "ReachPhysics", "Reach3D", "Reach3DPhysics"):
        assert f"twolink_edu/{arm}Goal-v0" in ids and f"twolink_edu/{arm}GoalSparse-v0" in ids
    env = gym.make(PLANAR_SPARSE)
    assert isinstance(env.unwrapped, GoalReachEnv) and env.unwrapped.reward == "sparse"
    assert env.spec.max_episode_steps == 300
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"} and obs["achieved_goal"].dtype == np.float64


@pytest.mark.parametrize("env_id", [g.id for g in GOALS])
def test_gymnasiums_and_sb3s_env_checkers_pass(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning of either checker fails the test
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)
        sb3_check_env(gym.make(env_id).unwrapped, warn=True)  # it checks compute_reward, single and batched


def _episode(env: gym.Env, seed: int, actions: np.ndarray, options: dict | None = None):
    """Reset with ``seed`` (and ``options``), step ``actions`` until the episode ends; what each step returned."""
    obs, _ = env.reset(seed=seed, options=options)
    steps = []
    for a in actions:
        obs, r, terminated, truncated, info = env.step(a)
        steps.append((obs, r, terminated, info))
        if terminated or truncated:
            break
    return steps


def _holding_episode(rng, dims: int, n: int = 40) -> tuple[np.ndarray, dict]:
    """Small rates that wander around the start pose, and a target at the start tip: holds that complete or break."""
    q = rng.uniform(-np.pi, np.pi, dims)
    q[-1] = rng.choice([-1, 1]) * rng.uniform(0.8, 2.4)  # the elbow bent: the target within the arm's reach
    _, tip = ReachTask(dims=dims).forward_kinematics(q)
    target = tip + rng.uniform(-6, 6, dims)
    return rng.uniform(-0.6, 0.6, (n, dims)), {"q": q, "target": target}


@pytest.mark.parametrize("dims", [2, 3])
def test_the_dense_reward_and_the_end_are_the_arms_bit_for_bit(dims):
    task = ReachTask(dims=dims, hold_steps=4)
    rng = np.random.default_rng(dims)
    ends = 0
    for seed in range(30):
        actions, options = _holding_episode(rng, dims)
        goal, arm = GoalReachEnv(ReachEnv(task=task)), ReachEnv(task=task)
        ours, theirs = _episode(goal, seed, actions, options), _episode(arm, seed, actions, options)
        assert len(ours) == len(theirs)
        for (obs, r, terminated, info), (_, r_arm, terminated_arm, _) in zip(ours, theirs, strict=True):
            assert r == r_arm and terminated == terminated_arm  # exactly Eqs. 14-16 and the hold rule
            assert r == goal.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
            assert terminated == goal.compute_terminated(obs["achieved_goal"], obs["desired_goal"], info)
        ends += ours[-1][2]
        achieved = np.stack([s[0]["achieved_goal"] for s in ours])
        desired = np.stack([s[0]["desired_goal"] for s in ours])
        batch = goal.compute_reward(achieved, desired, [s[3] for s in ours])  # a batch: the same numbers
        assert np.array_equal(batch, [s[1] for s in ours])
    assert 5 <= ends <= 25, ends  # holds both completed and broken were checked


@pytest.mark.parametrize("env_id", [PLANAR, PLANAR_SPARSE, SPATIAL])
def test_a_relabelled_goal_gets_what_the_arm_would_have_paid_with_that_target(env_id):
    """A goal the episode achieved later, put in the target's place: compute_reward and compute_terminated on the
    stored steps give the rewards and end of the same actions replayed with that target (the motion does not depend
    on it) -- what hindsight replay relies on."""
    dims = 3 if "3D" in env_id else 2
    rng = np.random.default_rng(7)
    checked, ends = 0, 0
    for seed in range(12):
        env = gym.make(env_id, task=ReachTask(dims=dims, hold_steps=4), max_episode_steps=None).unwrapped
        actions, options = _holding_episode(rng, dims, n=30)
        steps = _episode(env, seed, actions, options)
        j = int(rng.integers(0, len(steps)))
        g = steps[j][0]["achieved_goal"]  # the tip after step j: a future goal for the steps before it
        replayed = _episode(env, seed, actions, {**options, "target": g})
        for (obs, _, _, info), (_, r, terminated, _) in zip(steps, replayed, strict=False):
            assert env.compute_reward(obs["achieved_goal"], g, info) == r
            assert env.compute_terminated(obs["achieved_goal"], g, info) == terminated
            checked, ends = checked + 1, ends + terminated
    assert checked > 60 and ends > 0, (checked, ends)  # rewards, and the ends of holds completed with the new target


def test_the_sparse_reward_is_minus_one_outside_and_zero_inside_and_needs_no_info():
    env = GoalReachEnv(ReachEnv(), reward="sparse")
    g = np.array([50.0, 50.0])
    achieved = np.array([[50.0, 50.0], [59.9, 40.1], [60.1, 50.0], [-50.0, -50.0]])
    assert env.compute_reward(achieved, np.tile(g, (4, 1)), {}).tolist() == [0.0, 0.0, -1.0, -1.0]
    assert env.compute_reward(achieved[2], g, None) == -1.0


def test_the_dense_reward_without_the_steps_info_says_what_to_pass():
    env = GoalReachEnv(ReachEnv())
    with pytest.raises(ValueError, match="copy_info_dict=True"):
        env.compute_reward(np.zeros((2, 2)), np.ones((2, 2)), [{}, {}])


def test_a_goal_env_refuses_what_is_not_an_arm_and_the_sound_reward():
    with pytest.raises(ValueError, match="ArmEnv"):
        GoalReachEnv(KinematicArms(1, ReachTask()))
    with pytest.raises(ValueError, match="not a function of the goals"):
        GoalReachEnv(ReachEnv(task=ReachTask(refund_broken_holds=True)))
    with pytest.raises(ValueError, match="reward must be one of"):
        GoalReachEnv(ReachEnv(), reward="shaped")


@pytest.mark.parametrize(("env_id", "info"), [(PLANAR, True), (PLANAR_SPARSE, False)])
def test_sb3s_ddpg_with_its_her_replay_trains_on_the_goal_envs(env_id, info):
    import torch
    from stable_baselines3 import DDPG, HerReplayBuffer

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small networks: threads only contend with the other test processes
    model = DDPG(
        "MultiInputPolicy",
        gym.make(env_id, max_episode_steps=50),
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future", "copy_info_dict": info},
        learning_starts=100,
        batch_size=32,
        policy_kwargs={"net_arch": [32, 32]},
        seed=0,
    )
    try:
        model.learn(total_timesteps=300)
    finally:
        torch.set_num_threads(threads)
    assert model.num_timesteps == 300 and model.replay_buffer.size() == 300
    batch = model.replay_buffer.sample(64)
    assert np.isfinite(batch.rewards.numpy()).all()
