"""A run stopped and resumed from its checkpoint gives the numbers of the run that was never stopped.

With the environment's own limit (the registered 300 steps) and the default episode cap: the
episode that ends the checkpointed part is ended by the env's ``TimeLimit``, the case in which an
env that restarts itself inside ``step`` has already drawn the next episode when the checkpoint
is written.  Small networks keep the tests fast; the env limits and the caps are the defaults.
"""

import numpy as np
import pytest

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo
from twolink_edu.noise import EXPLORATION

REACH = "twolink_edu/Reach-v0"
SMALL_DDPG = dict(hidden_sizes=(16, 16), learning_starts=400, checkpoint_every=2)


def ddpg_config(noise: str) -> ddpg.Config:
    return ddpg.Config(**SMALL_DDPG, noise=noise, layer_norm=noise == "param")


def assert_same_run(resumed, whole, what: str) -> None:
    """Every history field but the wall time, and every weight, bit for bit."""
    assert len(resumed.history) == len(whole.history), what
    for key in whole.history.keys():
        if key != "wall_time":
            np.testing.assert_array_equal(resumed.history[key], whole.history[key], err_msg=f"{what}: {key}")
    for name, theta in whole.weights().items():
        np.testing.assert_array_equal(resumed.weights()[name], theta, err_msg=f"{what}: {name}")


class Interrupt:
    """A log function that raises KeyboardInterrupt (Ctrl-C) when episode ``at`` is recorded."""

    def __init__(self, at: int) -> None:
        self.at = at

    def __call__(self, row: dict) -> None:
        if row["episode"] == self.at:
            raise KeyboardInterrupt


@pytest.mark.parametrize("noise", list(EXPLORATION))
def test_a_resumed_ddpg_run_is_the_uninterrupted_run_with_the_default_limits(noise, tmp_path):
    """3 episodes, then on to 6 from the checkpoint: the 6-episode run, bit for bit (every noise kind).

    Every episode here is 300 steps, ended by the env's ``TimeLimit``, and learning starts in the
    second episode, so the weights, the noise and the env's generator all go through the checkpoint.
    """
    cfg = ddpg_config(noise)
    whole = ddpg.train(REACH, cfg, seed=0, episodes=6)
    assert whole.history["length"][0] == 300  # ended by the env's limit, not by the learner's cap
    path = tmp_path / "run.npz"
    ddpg.train(REACH, cfg, seed=0, episodes=3, checkpoint=path)
    assert_same_run(ddpg.train(REACH, cfg, seed=0, episodes=6, checkpoint=path), whole, noise)


def test_a_resumed_ddpg_run_of_the_fig7_preset_is_the_uninterrupted_run(tmp_path):
    """The paper's Fig. 7 set-up (parameter noise, LayerNorm, batch 128), with small layers."""
    cfg = ddpg.Config.fig7(hidden_sizes=(16, 16), noise="param", learning_starts=400)
    whole = ddpg.train(REACH, cfg, seed=1, episodes=4)
    path = tmp_path / "run.npz"
    ddpg.train(REACH, cfg, seed=1, episodes=2, checkpoint=path)
    assert_same_run(ddpg.train(REACH, cfg, seed=1, episodes=4, checkpoint=path), whole, "fig7")


def test_a_ddpg_run_stopped_by_ctrl_c_resumes_from_its_last_checkpoint_as_if_never_stopped(tmp_path):
    """Ctrl-C in episode 5 writes no checkpoint: the run goes on from the one of episode 4 and ends as the
    uninterrupted run."""
    cfg = ddpg_config("gaussian")
    whole = ddpg.train(REACH, cfg, seed=2, episodes=6)
    path = tmp_path / "run.npz"
    with pytest.raises(KeyboardInterrupt):
        ddpg.train(REACH, cfg, seed=2, episodes=6, checkpoint=path, log=Interrupt(5))
    assert_same_run(ddpg.train(REACH, cfg, seed=2, episodes=6, checkpoint=path), whole, "after Ctrl-C")


def test_the_vector_arm_without_autoreset_waits_for_its_reset_and_then_draws_what_same_step_draws():
    """``AutoresetMode.DISABLED``: an ended arm refuses a step until it is reset, and its reset draws the episode a
    ``SAME_STEP`` env starts by itself (what lets a checkpoint fall between the end and the next draw)."""
    from gymnasium.vector import AutoresetMode

    from twolink_edu.envs.kinematic import ReachVectorEnv

    waits = ReachVectorEnv(2, max_episode_steps=3, autoreset_mode=AutoresetMode.DISABLED)
    resets = ReachVectorEnv(2, max_episode_steps=3, autoreset_mode=AutoresetMode.SAME_STEP)
    waits.reset(seed=[5, 6])
    resets.reset(seed=[5, 6])
    for _ in range(3):
        last, _, _, truncated, _ = waits.step(np.zeros((2, 2)))
        new, _, _, _, info = resets.step(np.zeros((2, 2)))
    assert truncated.all()
    np.testing.assert_array_equal(last, info["final_obs"])  # the episodes' last states, not new episodes' first
    with pytest.raises(RuntimeError, match=r"arms \[0, 1\] ended.*reset_mask"):
        waits.step(np.zeros((2, 2)))
    first, _ = waits.reset(options={"reset_mask": np.array([True, True])})
    np.testing.assert_array_equal(first, new)
    waits.step(np.zeros((2, 2)))  # steps again


ON_POLICY = [
    (a3c, dict(hidden_sizes=(16,), workers=2, parallel=False)),
    (ppo, dict(hidden_sizes=(16,), workers=2, parallel=False, rollout_steps=128, epochs=2)),
    (ppo, dict(hidden_sizes=(16,), workers=2, parallel=True, rollout_steps=128, epochs=2)),
]
ON_POLICY_IDS = ["a3c", "ppo", "dppo"]


@pytest.mark.parametrize("learner,settings", ON_POLICY, ids=ON_POLICY_IDS)
def test_a_resumed_on_policy_run_is_the_uninterrupted_run_with_the_default_limits(learner, settings, tmp_path):
    """A3C with ``parallel=False`` (its worker processes run unsynchronised, not repeatable step for step), PPO, and
    DPPO (its processes collect in lockstep, the numbers of PPO): checkpointed while every worker is in the middle of
    an episode, each worker's episode goes on where it was, and the run ends as the uninterrupted one."""
    cfg = learner.Config(**settings, checkpoint_every=2)
    whole = learner.train(REACH, cfg, seed=3, episodes=7)
    assert whole.history["length"].max() == 300  # episodes ended by the env's own limit
    path = tmp_path / "run.npz"
    learner.train(REACH, cfg, seed=3, episodes=3, checkpoint=path)
    assert_same_run(learner.train(REACH, cfg, seed=3, episodes=7, checkpoint=path), whole, learner.__name__)


@pytest.mark.parametrize("learner,settings", ON_POLICY[:2], ids=ON_POLICY_IDS[:2])
def test_an_on_policy_run_stopped_by_ctrl_c_resumes_from_its_last_checkpoint_as_if_never_stopped(
    learner, settings, tmp_path
):
    cfg = learner.Config(**settings, checkpoint_every=2)
    whole = learner.train(REACH, cfg, seed=4, episodes=7)
    path = tmp_path / "run.npz"
    with pytest.raises(KeyboardInterrupt):
        learner.train(REACH, cfg, seed=4, episodes=7, checkpoint=path, log=Interrupt(6))
    assert_same_run(learner.train(REACH, cfg, seed=4, episodes=7, checkpoint=path), whole, learner.__name__)


SMALL_EACH = [(ddpg, dict(hidden_sizes=(8,), learning_starts=100)), *ON_POLICY[:2]]


@pytest.mark.parametrize("learner,settings", SMALL_EACH, ids=["ddpg", "a3c", "ppo"])
def test_a_run_started_again_at_its_budget_is_returned_as_it_ended(learner, settings, tmp_path):
    """The same call twice with one checkpoint: the second trains no further (no episode, no update)."""
    cfg = learner.Config(**settings)
    path = tmp_path / "run.npz"
    first = learner.train(REACH, cfg, seed=0, episodes=2, checkpoint=path)
    assert_same_run(learner.train(REACH, cfg, seed=0, episodes=2, checkpoint=path), first, learner.__name__)
