"""A CSV episode log belongs to one run, as its checkpoint does: a resumed run cuts it back to its checkpoint's
episodes (no episode twice), a run started anew starts it anew, and any other file is refused and left as it is."""

import csv

import gymnasium as gym
import numpy as np
import pytest

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg

REACH = "twolink_edu/Reach-v0"
CFG = ddpg.Config(hidden_sizes=(8,), learning_starts=30, max_episode_steps=25, checkpoint_every=3)


class CtrlC(gym.Wrapper):
    """The arm, with Ctrl-C pressed at its ``at``-th step."""

    def __init__(self, at: int) -> None:
        super().__init__(gym.make(REACH))
        self.at, self.steps = at, 0

    def step(self, action):
        self.steps += 1
        if self.steps == self.at:
            raise KeyboardInterrupt
        return self.env.step(action)


def arm() -> gym.Env:
    return gym.make(REACH)


def rows(path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_a_run_stopped_by_ctrl_c_and_resumed_logs_each_episode_once(tmp_path):
    """Stopped in episode 6, the log holds episodes 1-5 and the checkpoint episodes 1-3: the resumed run cuts the log
    back to 1-3 and logs 4-6 again, as the episodes are run again."""
    log, path = tmp_path / "episodes.csv", tmp_path / "run.npz"
    with pytest.raises(KeyboardInterrupt):
        ddpg.train(lambda: CtrlC(at=5 * 25 + 3), CFG, seed=0, episodes=6, checkpoint=path, log=log)
    assert [r["episode"] for r in rows(log)] == ["1", "2", "3", "4", "5"]
    agent = ddpg.train(arm, CFG, seed=0, episodes=6, checkpoint=path, log=log)
    table = rows(log)
    assert [int(r["episode"]) for r in table] == [1, 2, 3, 4, 5, 6]
    np.testing.assert_allclose([float(r["return"]) for r in table], agent.history["return"])
    assert (tmp_path / ".episodes.csv.twolink-edu").is_file()  # whose the log is, beside it; the CSV stays plain


def test_a_run_started_anew_starts_its_log_anew(tmp_path):
    log = tmp_path / "episodes.csv"
    ddpg.train(REACH, CFG, seed=0, episodes=3, log=log)
    agent = ddpg.train(REACH, CFG, seed=0, episodes=2, log=log)  # no checkpoint: the same run from its start
    assert [int(r["episode"]) for r in rows(log)] == [1, 2]
    np.testing.assert_allclose([float(r["return"]) for r in rows(log)], agent.history["return"])


@pytest.mark.parametrize("other", ["seed", "config", "learner"])
def test_another_runs_log_is_refused_and_left_as_it_is(tmp_path, other):
    log = tmp_path / "episodes.csv"
    ddpg.train(REACH, CFG, seed=0, episodes=2, log=log)
    before = log.read_bytes()
    with pytest.raises(ValueError, match="is the episode log of another run .*left as it is; give this run a new file"):
        if other == "seed":
            ddpg.train(REACH, CFG, seed=1, episodes=1, log=log)
        elif other == "config":
            ddpg.train(REACH, ddpg.Config(hidden_sizes=(8,), max_episode_steps=25), seed=0, episodes=1, log=log)
        else:  # an A3C run would drop the log's columns it lacks, and its own worker column
            a3c.train(REACH, a3c.Config(hidden_sizes=(8,), workers=1, parallel=False), seed=0, episodes=1, log=log)
    assert log.read_bytes() == before


def test_a_csv_we_did_not_write_or_one_changed_since_is_refused(tmp_path):
    theirs = tmp_path / "theirs.csv"
    theirs.write_text("seed,episode,score\n0,1,5\n")  # a header that happens to begin as ours
    with pytest.raises(ValueError, match="is not an episode log of twolink-edu: it is left as it is"):
        ddpg.train(REACH, CFG, seed=0, episodes=1, log=theirs)
    assert theirs.read_text() == "seed,episode,score\n0,1,5\n"
    log = tmp_path / "episodes.csv"
    ddpg.train(REACH, CFG, seed=0, episodes=1, log=log)
    log.write_text(log.read_text() + "0,2,my note\n")
    with pytest.raises(ValueError, match="nor is a log it wrote that was changed since"):
        ddpg.train(REACH, CFG, seed=0, episodes=1, log=log)
    assert log.read_text().endswith("0,2,my note\n")
