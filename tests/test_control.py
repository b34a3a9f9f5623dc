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


def test_the_jacobian_is_the_derivative_of_the_tip():
    from twolink_edu.control import jacobian

    q, eps = np.array([0.7, -1.1]), 1e-6
    numeric = np.stack(
        [(forward_kinematics(q + eps * e, 90, 110)[1] - forward_kinematics(q - eps * e, 90, 110)[1]) / (2 * eps)
         for e in np.eye(2)], axis=-1
    )  # fmt: skip
    np.testing.assert_allclose(jacobian(q, 90, 110), numeric, atol=1e-6)
    assert jacobian(np.zeros((4, 2)), 100, 100).shape == (4, 2, 2)


def test_the_task_space_controller_reaches_on_the_nominal_arm_and_on_a_wrong_model():
    from twolink_edu.control import TaskSpaceController
    from twolink_edu.envs import REACH_ID, env_spec

    nominal = evaluate(TaskSpaceController(), REACH_ID, episodes=30)
    assert nominal.success_rate >= 0.95
    wrong = env_spec(REACH_ID, {"task": {"l1": 90.0, "l2": 110.0}})  # the controller keeps links of 100
    assert evaluate(IKController(), wrong, episodes=30).success_rate == 0.0  # open loop in task space: misses
    assert evaluate(TaskSpaceController(), wrong, episodes=30).success_rate >= 0.95  # closed on the tip: reaches


def test_the_task_space_controller_takes_batches_and_keeps_its_direction_when_it_saturates():
    from twolink_edu.control import TaskSpaceController

    env = ReachEnv()
    obs = np.stack([env.reset(seed=s)[0] for s in range(5)])
    a = TaskSpaceController()(obs)
    assert a.shape == (5, 2) and np.all(np.abs(a) <= 1.0 + 1e-12)
    np.testing.assert_allclose(TaskSpaceController()(obs[2]), a[2])
    with pytest.raises(ValueError, match="gain"):
        TaskSpaceController(gain=1.5)
    with pytest.raises(ValueError, match="damping"):
        TaskSpaceController(damping=-1.0)


@pytest.mark.slow(seconds=20)
def test_the_readmes_baselines_are_measured():
    """The README's table of baselines on the evaluation set: each row evaluated again here."""
    from pathlib import Path

    from twolink_edu.control import TaskSpaceController
    from twolink_edu.envs import REACH_ID, REACH_PHYSICS_ID, env_spec

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    table = readme[readme.index("| policy | arm |") :].split("\n\n")[0].splitlines()[2:]
    policies = {"random actions": lambda env: RandomPolicy(make_env(env).action_space, seed=0),
                "IK + saturated P control (the ceiling)": lambda env: IKController(),
                "IK + saturated P control": lambda env: IKController(),
                "task-space control": lambda env: TaskSpaceController()}  # fmt: skip
    weak = env_spec(REACH_PHYSICS_ID, {"gravity": 981.0, "max_torque": 1.5e5})
    arms = {"kinematic": REACH_ID, "physics, defaults": REACH_PHYSICS_ID, "physics, gravity 981, torque ≤ 1.5e5": weak}
    assert len(table) == 7
    for row in table:
        policy, arm, ret, success, steps = (cell.strip() for cell in row.strip("|").split("|"))
        found = evaluate(policies[policy](arms[arm]), arms[arm])
        shown_steps = "—" if np.isnan(found.mean_steps_to_success) else f"{found.mean_steps_to_success:.1f}"
        measured = (f"{found.mean_return:.2f}".replace("-", "−"), f"{100 * found.success_rate:.0f} %", shown_steps)
        assert (ret, success, steps) == measured, row
