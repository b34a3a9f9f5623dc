"""A trained or loaded agent goes on training: ``train(env, cfg, seed, episodes=N, agent=a)`` trains ``N`` episodes
more from its networks, optimiser statistics, noise and history (DDPG: and its replay, if it kept one)."""

import csv

import numpy as np
import pytest

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo

REACH = "twolink_edu/Reach-v0"
LEARNERS = {
    "ddpg": (ddpg, ddpg.Config(hidden_sizes=(16,), learning_starts=40, max_episode_steps=30)),
    "a3c": (a3c, a3c.Config(hidden_sizes=(16,), workers=2, parallel=False, max_episode_steps=30)),
    "ppo": (ppo, ppo.Config(hidden_sizes=(16,), workers=2, parallel=False, max_episode_steps=30, rollout_steps=32)),
}


def optimiser_steps(agent) -> int:
    """How many steps the agent's policy optimiser has taken."""
    if isinstance(agent, ddpg.DDPG):
        return agent.opt_actor.t
    return int(agent.optimiser_state["opt_pi"][-1])


def weights(agent) -> dict[str, np.ndarray]:
    return {k: v.copy() for k, v in agent.weights().items()}


@pytest.mark.parametrize("name", list(LEARNERS))
def test_three_episodes_and_three_more_make_six(name):
    learner, cfg = LEARNERS[name]
    first = learner.train(REACH, cfg, seed=0, episodes=3)
    before, steps_before = weights(first), optimiser_steps(first)
    more = learner.train(REACH, cfg, seed=0, episodes=3, agent=first)
    h = more.history
    assert len(h) == 6 and len(first.history) == 3  # episodes counts what is trained more; the agent given stays
    for key in h.keys():
        np.testing.assert_array_equal(h[key][:3], first.history[key], err_msg=key)
    assert np.all(np.diff(h["steps"]) > 0) and np.all(np.diff(h["wall_time"]) >= 0)  # the counts go on
    assert optimiser_steps(more) > steps_before == optimiser_steps(first)  # the optimiser's statistics go on
    for k, theta in more.weights().items():
        assert not np.array_equal(theta, before[k]), k
        np.testing.assert_array_equal(first.weights()[k], before[k], err_msg=k)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_a_saved_and_loaded_agent_goes_on_too_and_a_step_budget_counts_what_is_trained_more(name, tmp_path):
    learner, cfg = LEARNERS[name]
    path = learner.train(REACH, cfg, seed=0, episodes=2).save(tmp_path / "agent.npz")
    loaded = learner.Agent.load(path)
    assert optimiser_steps(loaded) > 0  # the optimiser's statistics are in the file
    more = learner.train(REACH, None, seed=1, episodes=2, agent=loaded)
    assert len(more.history) == 4 and more.cfg == cfg  # cfg None: the agent's
    np.testing.assert_array_equal(more.history["return"][:2], loaded.history["return"])
    steps = more.history["steps"][-1]
    again = learner.train(REACH, cfg, seed=2, total_steps=50, agent=more)
    assert again.history["steps"][-1] >= steps + 50 and len(again.history) > 4


def test_ddpg_goes_on_with_its_replay_and_learns_again_after_learning_starts_without_one(tmp_path):
    _, cfg = LEARNERS["ddpg"]
    agent = ddpg.train(REACH, cfg, seed=0, episodes=3)  # 90 steps: learning began at step 41
    with_replay = ddpg.Agent.load(agent.save(tmp_path / "with.npz", replay=True))
    without = ddpg.Agent.load(agent.save(tmp_path / "without.npz"))
    assert len(with_replay.replay) == 90 and len(without.replay) == 0
    on = ddpg.train(REACH, cfg, seed=0, episodes=3, agent=with_replay)
    assert np.isfinite(on.history["critic_loss"][3:]).all()  # it learns at once
    anew = ddpg.train(REACH, cfg, seed=0, episodes=3, agent=without)
    fresh = anew.history["steps"][3:] - agent.history["steps"][-1]  # new transitions at each episode's end
    assert len(anew.replay) == 90
    assert np.isnan(anew.history["critic_loss"][3:][fresh <= cfg.learning_starts]).all()
    assert np.isfinite(anew.history["critic_loss"][3:][fresh > cfg.learning_starts + cfg.max_episode_steps]).all()
    assert anew.learn_steps == agent.learn_steps + (fresh[-1] - cfg.learning_starts)


def test_a_continued_run_logs_on_in_the_log_of_the_run_that_made_the_agent(tmp_path):
    learner, cfg = LEARNERS["ppo"]
    log = tmp_path / "episodes.csv"
    agent = learner.train(REACH, cfg, seed=0, episodes=2, log=log)
    more = learner.train(REACH, cfg, seed=0, episodes=2, agent=agent, log=log)
    with log.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["episode"]) for r in rows] == [1, 2, 3, 4]
    np.testing.assert_allclose([float(r["return"]) for r in rows], more.history["return"])


def test_an_agent_that_cannot_go_on_here_is_refused_in_one_line(tmp_path):
    agent = ddpg.train(REACH, LEARNERS["ddpg"][1], seed=0, episodes=2)
    refusals = {
        "agent is an agent of ddpg: ppo.train continues an agent of ppo; continue it with twolink_edu.algos.ddpg.train":
            lambda: ppo.train(REACH, None, episodes=1, agent=agent),
        "agent is a dict: ddpg.train continues an agent of ddpg; pass a ddpg agent":
            lambda: ddpg.train(REACH, None, episodes=1, agent={}),
        "cfg differs from the agent's config in tau: pass cfg=None":
            lambda: ddpg.train(REACH, ddpg.Config(**{**agent.cfg.as_dict(), "tau": 0.5}), episodes=1, agent=agent),
        r"the env's spaces \(observations of 3, .*\) are not the agent's \(7, .*continue it on an env like":
            lambda: ddpg.train("Pendulum-v1", None, episodes=1, agent=agent),
        "give agent= .* or checkpoint= .*, not both":
            lambda: ddpg.train(REACH, None, episodes=1, agent=agent, checkpoint=tmp_path / "run.npz"),
        r"agent is a stack of agents: continue one of them, taken out with select\(k\)":
            lambda: ddpg.train(REACH, None, episodes=1, agent=ddpg.DDPG(7, agent_space(), agent.cfg, seed=[0, 1])),
    }  # fmt: skip
    for message, call in refusals.items():
        with pytest.raises(ValueError, match=message) as err:
            call()
        assert "\n" not in str(err.value)
    assert not (tmp_path / "run.npz").exists()
    other = a3c.train(REACH, LEARNERS["a3c"][1], episodes=1)
    with pytest.raises(ValueError, match=r"ppo.Config: a3c goes on with the agent.s twolink_edu.algos.a3c.Config"):
        a3c.train(REACH, ppo.Config(), episodes=1, agent=other)
    with pytest.raises(ValueError, match="cfg differs from the agent's config in hidden_sizes, max_episode_steps"):
        a3c.train(REACH, a3c.Config(hidden_sizes=(8,)), episodes=1, agent=other)


def agent_space():
    import gymnasium as gym

    return gym.make(REACH).action_space


class Starts:
    """Envs that note the first observation of each episode they start."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def __call__(self):
        import gymnasium as gym

        starts = self

        class Noting(gym.Wrapper):
            def reset(self, **kwargs):
                obs, info = self.env.reset(**kwargs)
                starts.seen.append(np.array(obs))
                return obs, info

        return Noting(gym.make(REACH))


@pytest.mark.parametrize("name", list(LEARNERS))
def test_a_continued_run_draws_episodes_other_than_those_of_the_run_that_made_the_agent(name):
    learner, cfg = LEARNERS[name]
    before, after = Starts(), Starts()
    agent = learner.train(before, cfg, seed=0, episodes=2)
    learner.train(after, cfg, seed=0, episodes=2, agent=agent)
    firsts = {tuple(s) for s in before.seen}
    assert not any(tuple(s) in firsts for s in after.seen)
