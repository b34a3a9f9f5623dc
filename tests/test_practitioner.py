"""What a Gymnasium / Stable-Baselines3 user expects of the learners: save and load, any Box env, a log of the
episodes, and bad arguments refused in one line that says what to pass instead."""

from __future__ import annotations

import csv

import gymnasium as gym
import numpy as np
import pytest

import twolink_edu  # noqa: F401  (registers the environments)
from twolink_edu.algos import a3c, ddpg, ppo
from twolink_edu.evaluation import evaluate

REACH = "twolink_edu/Reach-v0"
TINY = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
ONPOLICY = {a3c: a3c.Config(parallel=False, workers=1, hidden_sizes=(16,)), ppo: ppo.Config(parallel=False, workers=1)}


def _states(n: int = 5) -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, size=(n, 7))


# --- save and load -------------------------------------------------------------------------------
@pytest.mark.parametrize("replay", [False, True])
def test_a_ddpg_agent_saved_and_loaded_acts_and_learns_on_as_it_would(tmp_path, replay):
    agent = ddpg.train(REACH, TINY, seed=3, episodes=3)
    path = agent.save(tmp_path / "agent.npz", replay=replay)
    with np.load(path, allow_pickle=False) as data:  # plain arrays and JSON: nothing to unpickle
        assert "__agent__" in data.files and any(k.startswith("replay_") for k in data.files) == replay
    back = ddpg.Agent.load(path)
    assert np.array_equal(back.act(_states()), agent.act(_states()))
    assert np.array_equal(back.history["return"], agent.history["return"]) and back.cfg == agent.cfg
    assert back.learn_steps == agent.learn_steps and back.seeds == agent.seeds
    if replay:  # everything kept: the next learning step is the same
        assert np.isclose(back.learn(), agent.learn()) and np.array_equal(back.act(_states()), agent.act(_states()))


@pytest.mark.parametrize("learner", [a3c, ppo], ids=["a3c", "ppo"])
def test_an_on_policy_agent_saved_and_loaded_acts_as_it_did(tmp_path, learner):
    agent = learner.train(REACH, ONPOLICY[learner], seed=1, episodes=2)
    back = learner.Agent.load(agent.save(tmp_path / "agent.npz"))
    assert np.array_equal(back.act(_states()), agent.act(_states()))
    assert np.array_equal(back.history["return"], agent.history["return"]) and back.cfg == agent.cfg


def test_loading_another_learners_agent_or_a_foreign_file_says_what_to_do(tmp_path):
    path = ddpg.train(REACH, TINY, seed=0, episodes=1).save(tmp_path / "ddpg.npz")
    with pytest.raises(ValueError, match=r"holds an agent of ddpg, not of ppo: load it with twolink_edu.algos.ddpg"):
        ppo.Agent.load(path)
    (tmp_path / "notes.npz").write_bytes(b"my notes")
    with pytest.raises(ValueError, match="is not an agent saved by twolink-edu"):
        ddpg.Agent.load(tmp_path / "notes.npz")
    with pytest.raises(ValueError, match="is a folder"):
        ddpg.Agent.load(tmp_path)
    stack = ddpg.DDPG(7, gym.make(REACH).action_space, TINY, seed=[0, 1])
    with pytest.raises(ValueError, match=r"select\(k\) first"):
        stack.save(tmp_path / "stack.npz")
    stack.select(1).save(tmp_path / "one.npz")


# --- any Box env ---------------------------------------------------------------------------------
def test_evaluate_works_on_any_box_env_and_keeps_the_task_columns_for_the_arm():
    agent = ddpg.train("Pendulum-v1", TINY, seed=0, episodes=1)
    result = evaluate(agent.act, "Pendulum-v1", episodes=2)
    assert result.successes is None and np.isnan(result.success_rate)
    assert "success" not in result.summary() and "mean return" in result.summary()
    assert "success" in evaluate(lambda obs: np.zeros(2), REACH, episodes=1).summary()


# --- the episode log -----------------------------------------------------------------------------
def test_every_learner_logs_each_episode_to_a_function(tmp_path):
    rows = []
    ddpg.train_seeds(REACH, TINY, seeds=[3, 4], episodes=3, log=rows.append)
    assert sorted((r["seed"], r["episode"]) for r in rows) == [(s, e) for s in (3, 4) for e in (1, 2, 3)]
    for learner, cfg in ONPOLICY.items():
        rows = []
        agent = learner.train(REACH, cfg, seed=0, episodes=2, log=rows.append)
        assert [r["return"] for r in rows] == list(agent.history["return"])


def test_the_csv_log_is_written_as_episodes_end_and_refuses_a_file_of_someone_elses(tmp_path):
    path = tmp_path / "episodes.csv"
    agent = ddpg.train(REACH, TINY, seed=0, episodes=3, log=path)
    with path.open(newline="") as f:
        table = list(csv.DictReader(f))
    assert [int(r["episode"]) for r in table] == [1, 2, 3]
    np.testing.assert_allclose([float(r["return"]) for r in table], agent.history["return"])
    theirs = tmp_path / "theirs.csv"
    theirs.write_text("name,score\nada,1\n")
    with pytest.raises(ValueError, match="is not an episode log of twolink-edu: it is left as it is"):
        ddpg.train(REACH, TINY, seed=0, episodes=1, log=theirs)
    assert theirs.read_text() == "name,score\nada,1\n"


def test_the_progress_bar_stays_with_its_summary():
    from twolink_edu.algos.loop import progress_bar

    bar = progress_bar(3, True, "DDPG")
    assert bar.leave is True
    bar.close()


# --- bad arguments: one line, with what to pass -------------------------------------------------------
def test_a_config_of_another_learner_or_a_dict_is_refused():
    with pytest.raises(ValueError, match=r"a3c.Config: ddpg trains with twolink_edu.algos.ddpg.Config"):
        ddpg.train(REACH, a3c.Config(), episodes=1)
    with pytest.raises(ValueError, match=r"cfg is a dict: pass ppo.Config\(\*\*cfg\)"):
        ppo.train(REACH, {"workers": 1}, episodes=1)
    with pytest.raises(ValueError, match="ppo.Config: a3c trains with"):
        a3c.train(REACH, ppo.Config(), episodes=1)


def test_small_validation_gaps():
    with pytest.raises(ValueError, match=r"replay_size \(10\) must be >= batch_size \(16\)"):
        ddpg.Config(replay_size=10, batch_size=16)
    with pytest.raises(ValueError, match=r"^seed must be a whole number >= 0, got -1$"):
        ddpg.train(REACH, TINY, seed=-1, episodes=1)
    with pytest.raises(ValueError, match="each seed must be a whole number >= 0, got -2"):
        ppo.train_seeds(REACH, ONPOLICY[ppo], seeds=[0, -2], episodes=1)
    env = gym.make(REACH)
    with pytest.raises(ValueError, match=r"reset options must be a dict .* got list \[1, 2\]"):
        env.reset(options=[1, 2])
    vec = gym.make_vec(REACH, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="reset options must be a dict"):
        vec.reset(options="target")


def test_the_readmes_save_load_and_log_example_runs_as_written(tmp_path, monkeypatch, capsys):
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", readme, flags=re.S) if "Agent.load(" in b]
    monkeypatch.chdir(tmp_path)
    import csv
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a budget that never learns would warn
        exec(compile(block, "README.md", "exec"), {})
    assert "mean return" in capsys.readouterr().out
    with (tmp_path / "pendulum.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert (tmp_path / "pendulum.npz").is_file() and len(rows) == 20
    assert rows[-1]["critic_loss"] not in ("", "nan")  # it learned: the last episodes have a critic loss
