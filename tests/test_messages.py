"""Every mistake a user can make at the command line gets one line that says what is wrong and what to do."""

from __future__ import annotations

import subprocess
import sys

import pytest

from twolink_edu.cli import main
from twolink_edu.envs import ENVS


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("twolink-edu: error:") and "\n" not in err and "Traceback" not in err, err
    return err


def test_an_unknown_mujoco_gl_is_one_line(monkeypatch, capsys):
    monkeypatch.setenv("MUJOCO_GL", "bogus")
    assert main(["evaluate", "--episodes", "1"]) == 2
    assert "MUJOCO_GL='bogus' is not a value MuJoCo knows: set MUJOCO_GL=egl" in _one_line_error(capsys)


def test_evaluate_refuses_a_negative_seed_and_its_help_lists_the_arms(capsys):
    assert main(["evaluate", "--seed", "-1"]) == 2
    assert "--seed must be a whole number >= 0, got -1" in _one_line_error(capsys)
    with pytest.raises(SystemExit):
        main(["evaluate", "--help"])
    shown = " ".join(capsys.readouterr().out.split())
    assert all(e.id in shown for e in ENVS) and "--env ID one of the package's arms" in shown


def test_folders_that_cannot_be_made_say_so_without_an_errno(tmp_path, capsys):
    assert main(["reproduce", "sound", "--seeds", "1", "--episodes", "2", "--results", "/proc/1",
                 "--out", str(tmp_path / "f"), "--no-progress"]) == 2  # fmt: skip
    err = _one_line_error(capsys)
    assert "cannot write /proc/1" in err and "--results folder" in err and "checkpoint" not in err
    assert "Errno" not in err
    assert main(["reproduce", "fig4", "--out", "/proc/none/figs", "--no-progress"]) == 2
    err = _one_line_error(capsys)
    assert "/proc/none/figs (No such file or directory): choose" in err and "Errno" not in err
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "gone")
    assert main(["reproduce", "fig4", "--out", str(dangling), "--no-progress"]) == 2
    assert "is a symbolic link" in _one_line_error(capsys) and not (tmp_path / "gone").exists()


def test_grading_as_an_unknown_exercise_is_refused(capsys, monkeypatch, tmp_path):
    from pathlib import Path

    notebook = Path(__file__).resolve().parents[1] / "exercises" / "01_two_link_arm" / "01_two_link_arm.ipynb"
    monkeypatch.chdir(tmp_path)
    assert main(["grade", str(notebook), "--exercise", "99_nope"]) == 2
    assert "unknown exercise '99_nope': the course's exercises are 01_two_link_arm" in _one_line_error(capsys)


def test_a_damaged_checkpoint_under_resume_is_moved_aside_and_the_run_trained_anew(tmp_path, monkeypatch, capsys):
    from twolink_edu import experiments
    from twolink_edu.algos import ddpg
    from twolink_edu.envs import REACH_SOUND_ID

    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    monkeypatch.setitem(experiments.EXPERIMENTS, "sound", {"DDPG": experiments.Curve(ddpg, cfg, env=REACH_SOUND_ID)})
    results = tmp_path / "runs"
    (results / ".checkpoints").mkdir(parents=True)
    damaged = results / ".checkpoints" / "sound_ddpg_seed0_2.npz"
    damaged.write_bytes(b"half a checkpoint")
    args = ["reproduce", "sound", "--seeds", "1", "--episodes", "2", "--results", str(results), "--no-progress"]
    assert main([*args, "--resume", "--out", str(tmp_path / "figs")]) == 0
    assert (results / "damaged" / damaged.name).read_bytes() == b"half a checkpoint"
    assert (results / "sound_ddpg_seed0.json").is_file()


def test_piped_figure_paths_stand_on_lines_of_their_own(tmp_path):
    out = tmp_path / "figs"
    done = subprocess.run(
        [sys.executable, "-m", "twolink_edu", "reproduce", "fig4", "table1", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout
    assert done.stdout.splitlines() == [str(out / f"{n}.{e}") for n in ("fig4", "table1") for e in ("png", "pdf")]


def test_evaluate_scores_a_saved_agent_on_any_env_it_acts_in(tmp_path, capsys):
    from twolink_edu.algos import a3c, ddpg

    pendulum = ddpg.train("Pendulum-v1", ddpg.Config(hidden_sizes=(8,), learning_starts=50), seed=0, episodes=1)
    pendulum.save(tmp_path / "pendulum.npz")
    arm = a3c.train(
        "twolink_edu/Reach-v0", a3c.Config(hidden_sizes=(8,), workers=2, parallel=False), seed=0, episodes=1
    )
    arm.save(tmp_path / "arm.npz")
    capsys.readouterr()
    assert main(["evaluate", "--agent", str(tmp_path / "pendulum.npz"), "--env", "Pendulum-v1", "--episodes", "2"]) == 0
    assert "pendulum.npz on Pendulum-v1: mean return" in capsys.readouterr().out
    assert main(["evaluate", "--agent", str(tmp_path / "arm.npz"), "--episodes", "2"]) == 0
    assert "arm.npz on twolink_edu/Reach-v0: mean return" in capsys.readouterr().out
    assert main(["evaluate", "--agent", str(tmp_path / "pendulum.npz")]) == 2  # the arm by default: other spaces
    assert "acts on 3 observed values with 1 actions; twolink_edu/Reach-v0 observes (7,)" in _one_line_error(capsys)
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["evaluate", "--agent", str(tmp_path / "notes.txt")]) == 2
    assert "is not an agent saved by twolink-edu" in _one_line_error(capsys)
    assert main(["evaluate", "--agent", str(tmp_path / "arm.npz"), "--run", "fig6_ddpg_seed0"]) == 2
    assert "give one of them" in _one_line_error(capsys)


def test_sigterm_ends_a_command_as_ctrl_c_does_leaving_no_lock_behind(tmp_path):
    """``kill``, ``timeout`` or a cancelled job sends SIGTERM to the command alone: it stops as at Ctrl-C, passing it on
    to its workers, and lets go of every lock (none is left beside the results or in the checkpoints' folder)."""
    import signal
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "twolink_edu", "reproduce", "sound", "--seeds", "1", "--episodes", "30",
         "--results", str(tmp_path / "runs"), "--out", str(tmp_path / "figs"), "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    while not (tmp_path / ".runs.twolink-edu-lock").exists() and time.monotonic() < deadline:
        time.sleep(0.2)  # training has begun: the results folder is locked
    time.sleep(2)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM and "twolink-edu: terminated" in err, err[-2000:]
    assert not [p for p in tmp_path.rglob("*") if p.name.endswith("twolink-edu-lock")]
