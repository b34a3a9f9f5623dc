"""The traditional controller (chapter 02) and the evaluation helper."""

import numpy as np
import pytest

from twolink_edu.control import IKController, decode_state
from twolink_edu.envs import make_env
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.evaluation import RandomPolicy, evaluate, rollout
from twolink_edu.kinematics import forward_kinematics
from twolink_edu.task import ReachTask


def test_decode_state_inverts_observe():
    task = ReachTask()
    q, g = np.array([0.4, -1.3]), np.array([-20.0, 70.0])
    p_elbow, p_tip = forward_kinematics(q)
    obs = task.observe(p_elbow, p_tip, g, task.is_inside(p_tip, g))
    for got, want in zip(decode_state(obs, task), (p_elbow, p_tip, g), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-4)  # float32 state


def test_ik_controller_ceiling_on_the_evaluation_set():
    result = evaluate(IKController(), "twolink_edu/Reach-v0")
    assert result.success_rate >= 0.99
    assert 45.0 < result.mean_return < 61.0  # the best episode return is about 55-61
    assert result.mean_steps_to_success >= 50


def test_random_policy_is_far_below_the_controller():
    env = ReachEnv()
    random = evaluate(RandomPolicy(env.action_space, seed=0), env, episodes=10)
    ik = evaluate(IKController(), env, episodes=10)
    assert random.mean_return < ik.mean_return - 100
    assert random.success_rate == 0.0 and np.isnan(random.mean_steps_to_success)


def test_controller_takes_batches_and_saturates():
    env = ReachEnv()
    obs = np.stack([env.reset(seed=s)[0] for s in range(5)])
    a = IKController()(obs)
    assert a.shape == (5, 2) and np.all(np.abs(a) <= 1.0)


def test_evaluation_is_deterministic_and_uses_fixed_seeds():
    env = ReachEnv()
    a = evaluate(RandomPolicy(env.action_space, seed=1), env, episodes=3)
    b = evaluate(RandomPolicy(env.action_space, seed=1), env, episodes=3)
    assert np.array_equal(a.returns, b.returns)
    episode = rollout(env, IKController(), seed=10_000)
    assert episode.ret == pytest.approx(evaluate(IKController(), env, episodes=1).returns[0])
    assert episode.q.shape == (episode.length + 1, 2) and episode.obs.shape == (episode.length + 1, 7)


def test_bad_arguments():
    with pytest.raises(ValueError, match="episodes"):
        evaluate(IKController(), ReachEnv(), episodes=0)
    with pytest.raises(ValueError, match="gain"):
        IKController(gain=0.0)
    with pytest.raises(ValueError, match="7 values"):
        decode_state(np.zeros(6), ReachTask())
    with pytest.raises(TypeError, match="factory"):
        make_env(lambda: 3)
    with pytest.raises(ValueError, match="instance"):
        make_env(ReachEnv(), render_mode="rgb_array")
