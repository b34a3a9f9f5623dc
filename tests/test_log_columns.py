"""What the episode log and the history hold beside the returns: every learner's actor loss (and the on-policy
learners' policy entropy), and a success only where the env reports one."""

import csv
import json

import numpy as np
import pytest

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo
from twolink_edu.algos.onpolicy import n_step_returns
from twolink_edu.policies import gaussian_entropy

REACH = "twolink_edu/Reach-v0"
DDPG_CFG = ddpg.Config(hidden_sizes=(16,), learning_starts=40, max_episode_steps=30)
ONPOLICY = {
    a3c: a3c.Config(hidden_sizes=(16,), workers=2, parallel=False, max_episode_steps=30),
    ppo: ppo.Config(hidden_sizes=(16,), workers=2, parallel=False, max_episode_steps=30, rollout_steps=32, epochs=2),
}


def test_ddpg_records_the_actor_loss_of_each_episodes_last_learning_step(tmp_path):
    log = tmp_path / "episodes.csv"
    agent = ddpg.train(REACH, DDPG_CFG, seed=0, episodes=4, log=log)
    h = agent.history
    learned = h["steps"] > DDPG_CFG.learning_starts
    assert np.isnan(h["actor_loss"][~learned]).all() and np.isfinite(h["actor_loss"][learned]).all()
    assert learned.sum() >= 2
    np.testing.assert_array_equal(h["actor_loss"][-1], agent.last_actor_loss[0])
    with log.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert "actor_loss" in rows[0]
    np.testing.assert_allclose([float(r["actor_loss"] or "nan") for r in rows], h["actor_loss"])


def test_ddpgs_actor_loss_is_minus_the_mean_q_of_the_actors_actions():
    agent = ddpg.train(REACH, DDPG_CFG, seed=1, episodes=2)
    batch = agent.sample()
    q = agent.critic.forward(np.concatenate([batch["obs"], agent.act(batch["obs"])], axis=-1))
    loss, grad = agent.actor_gradient(batch["obs"])
    assert loss == pytest.approx(-float(np.mean(q)), rel=1e-12)
    assert grad.shape == agent.actor.net.theta.shape
    agent.learn(batch)
    assert np.isfinite(agent.last_actor_loss).all()


@pytest.mark.parametrize("learner", list(ONPOLICY), ids=["a3c", "ppo"])
def test_the_onpolicy_learners_record_the_policy_loss_and_entropy_of_each_episode(learner, tmp_path):
    log = tmp_path / "episodes.csv"
    agent = learner.train(REACH, ONPOLICY[learner], seed=0, episodes=4, log=log)
    h = agent.history
    assert np.isfinite(h["actor_loss"]).all() and np.isfinite(h["entropy"]).all()
    k = agent.ac.bounds.low.size  # a Gaussian of std s has entropy k (1/2 + log(2 pi)/2) + sum log s
    assert (np.abs(h["entropy"] - k * (0.5 + 0.5 * np.log(2 * np.pi))) < 5 * k).all()
    with log.open(newline="") as f:
        rows = list(csv.DictReader(f))
    np.testing.assert_allclose([float(r["entropy"]) for r in rows], h["entropy"])
    np.testing.assert_allclose([float(r["actor_loss"]) for r in rows], h["actor_loss"])


def test_an_a3c_episodes_losses_are_those_of_the_update_in_which_it_ended(monkeypatch):
    """-mean(A log pi(a|s)) and the mean entropy over the update's states, at the parameters the worker pulled."""
    cfg = ONPOLICY[a3c]
    ac, arrays, _ = a3c.global_networks(
        __import__("gymnasium").make(REACH), cfg, np.random.SeedSequence(0), processes=False
    )
    worker = a3c.Worker(0, REACH, cfg, np.random.SeedSequence(1), arrays)
    rollouts = []
    collect = worker.collect
    monkeypatch.setattr(worker, "collect", lambda *a, **kw: rollouts.append(collect(*a, **kw)) or rollouts[-1])
    episodes = []
    while not episodes:
        episodes = worker.work()
    ro, local = rollouts[-1], worker.local  # the local networks are as pulled: the push changes the global ones
    v, v_next = local.value.forward(ro.obs)[:, 0], local.value.forward(ro.next_obs)[:, 0]
    advantage = n_step_returns(ro.rew, ro.terminated, ro.done, v_next, cfg.gamma) - v
    (e,) = episodes
    assert e["actor_loss"] == pytest.approx(-np.mean(advantage * ro.logp), rel=1e-12)
    assert e["entropy"] == pytest.approx(np.mean(gaussian_entropy(local.policy.forward(ro.obs)[1])), rel=1e-12)


def test_the_episodes_of_one_ppo_round_have_the_losses_of_its_update():
    cfg = ONPOLICY[ppo]
    h = ppo.train(REACH, cfg, seed=0, episodes=3).history
    first = h["steps"] <= cfg.n_workers * cfg.rollout_steps  # the episodes that ended in the first round
    assert first.sum() == 2 and not first.all()
    for field in ("actor_loss", "entropy"):
        assert len(set(h[field][first])) == 1 and h[field][~first][0] != h[field][0], field


@pytest.mark.parametrize("learner", ["ddpg", "ppo"])
def test_an_agent_file_saved_before_the_losses_were_recorded_reads_them_as_nan(learner, tmp_path):
    module, cfg = (ddpg, DDPG_CFG) if learner == "ddpg" else (ppo, ONPOLICY[ppo])
    path = module.train(REACH, cfg, seed=0, episodes=2).save(tmp_path / "agent.npz")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files if k not in ("history_actor_loss", "history_entropy")}
    np.savez(path, **arrays)  # as an earlier version wrote it
    back = module.Agent.load(path)
    assert np.isnan(back.history["actor_loss"]).all() and len(back.history) == 2
    np.testing.assert_array_equal(back.history["return"], arrays["history_return"])
    assert json.loads(str(arrays["__agent__"]))["learner"] == learner


PENDULUM = "Pendulum-v1"  # its info has no is_success
PENDULUM_CFGS = {
    "ddpg": (ddpg, ddpg.Config(hidden_sizes=(8,), learning_starts=150, max_episode_steps=100)),
    "a3c": (a3c, a3c.Config(hidden_sizes=(8,), workers=1, parallel=False, max_episode_steps=100)),
    "ppo": (ppo, ppo.Config(hidden_sizes=(8,), workers=1, parallel=False, max_episode_steps=100, rollout_steps=64)),
}


@pytest.mark.parametrize("name", list(PENDULUM_CFGS))
def test_an_env_that_reports_no_success_leaves_the_success_cell_empty_and_the_history_nan(name, tmp_path):
    learner, cfg = PENDULUM_CFGS[name]
    log = tmp_path / "episodes.csv"
    agent = learner.train(PENDULUM, cfg, seed=0, episodes=2, log=log)
    assert agent.history["success"].dtype == float and np.isnan(agent.history["success"]).all()
    with log.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["success"] for r in rows] == ["", ""]
    assert all(float(r["return"]) < 0 for r in rows)  # the rest of the row is there


def test_the_reaching_arm_still_records_its_successes_as_0_or_1_and_the_stack_too(tmp_path):
    log = tmp_path / "episodes.csv"
    agents = ddpg.train_seeds(REACH, DDPG_CFG, seeds=[0, 1], episodes=2, log=log)
    for agent in agents:
        assert set(agent.history["success"]) <= {0.0, 1.0}
    with log.open(newline="") as f:
        assert {r["success"] for r in csv.DictReader(f)} <= {"0", "1"}
    stack = ddpg.train_seeds(PENDULUM, PENDULUM_CFGS["ddpg"][1], seeds=[0, 1], episodes=2)
    assert all(np.isnan(a.history["success"]).all() for a in stack)


def test_the_progress_bar_leaves_out_a_success_the_env_does_not_report(capsys):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ddpg.train(PENDULUM, PENDULUM_CFGS["ddpg"][1], seed=0, episodes=2, progress=True)
    bar = capsys.readouterr().err
    assert "ret=" in bar and "success" not in bar and "nan" not in bar
