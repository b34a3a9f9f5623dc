"""A learner told something it cannot do says so in one line: a budget that never passes learning_starts, a bad
progress flag, an env factory that worker processes cannot be sent."""

import warnings

import gymnasium as gym
import pytest

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo

REACH = "twolink_edu/Reach-v0"
CFG = ddpg.Config(hidden_sizes=(8,), max_episode_steps=20, learning_starts=40)


@pytest.mark.parametrize("budget", [dict(episodes=2), dict(total_steps=40)])
def test_a_budget_that_never_passes_learning_starts_warns_in_one_line(budget):
    """2 episodes of at most 20 steps, or 40 steps, never take the replay past learning_starts = 40."""
    with pytest.warns(UserWarning, match=r"not more than learning_starts=40.*give") as caught:
        agent = ddpg.train(REACH, CFG, seed=0, **budget)
    assert len(caught) == 1 and "\n" not in str(caught[0].message)
    assert agent.learn_steps == 0


def test_the_env_limit_counts_and_a_budget_that_learns_does_not_warn():
    """Pendulum-v1 ends its episodes at 200 steps: 5 of them are 1000 steps, the default learning_starts."""
    with pytest.warns(UserWarning, match=r"5 episodes of at most 200 steps"):
        ddpg.train("Pendulum-v1", ddpg.Config(hidden_sizes=(8,)), seed=0, episodes=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ddpg.train(REACH, CFG, seed=0, episodes=3)  # 60 steps can pass 40
        ddpg.train(REACH, CFG, seed=0, total_steps=41)


@pytest.mark.parametrize("learner", [ddpg, a3c, ppo], ids=["ddpg", "a3c", "ppo"])
@pytest.mark.parametrize("progress", ["no", 1, None])
def test_progress_must_be_a_bool(learner, progress):
    cfg = ddpg.Config(hidden_sizes=(8,), learning_starts=5) if learner is ddpg else learner.Config(hidden_sizes=(8,))
    with pytest.raises(ValueError, match=r"^progress must be True or False .*got"):
        learner.train(REACH, cfg, seed=0, episodes=1, progress=progress)


@pytest.mark.parametrize("learner", [a3c, ppo], ids=["a3c", "dppo"])
def test_a_factory_worker_processes_cannot_be_sent_is_refused_in_one_line(learner):
    cfg = learner.Config(hidden_sizes=(8,), workers=2, parallel=True)
    with pytest.raises(ValueError, match=r"cannot be sent the env factory .*lambda.*env id.*parallel=False") as err:
        learner.train(lambda: gym.make(REACH), cfg, seed=0, episodes=1)
    assert "\n" not in str(err.value)
