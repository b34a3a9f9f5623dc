"""The command line (`twolink-edu`, `python -m twolink_edu`) and the quick-mode flag."""

import subprocess
import sys

import pytest

from twolink_edu import config
from twolink_edu.cli import main
from twolink_edu.runs import RESULTS_DIR, load


def test_reproduce_writes_figures(tmp_path, capsys):
    assert main(["reproduce", "fig4", "table1", "--out", str(tmp_path), "--no-progress"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".twolink-edu",
        "fig4.pdf",
        "fig4.png",
        "table1.pdf",
        "table1.png",
    ]
    assert "fig4.png" in capsys.readouterr().out


def test_evaluate_prints_the_summary(capsys):
    assert main(["evaluate", "--policy", "ik", "--episodes", "3"]) == 0
    assert "success 100.0%" in capsys.readouterr().out


def test_errors_are_messages_not_tracebacks(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert main(["reproduce", "fig4", "--out", str(blocker / "sub"), "--no-progress"]) == 2
    assert "twolink-edu: error:" in capsys.readouterr().err
    assert main(["evaluate", "--episodes", "0"]) == 2
    with pytest.raises(SystemExit):
        main(["reproduce", "fig99"])
    assert main(["reproduce", "fig7", "--address", "ray://somewhere:10001", "--results", str(tmp_path)]) == 2
    assert "--executor ray" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["reproduce", "fig7", "--executor", "dask"])


def test_python_dash_m_runs():
    out = subprocess.run([sys.executable, "-m", "twolink_edu", "--help"], capture_output=True, text=True, check=True)
    assert "reproduce" in out.stdout and "evaluate" in out.stdout
    assert "``" not in out.stdout and ":func:" not in out.stdout  # plain text, not the module's docstring markup


def test_version(capsys):
    import twolink_edu

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"twolink-edu {twolink_edu.__version__}"


@pytest.mark.parametrize("extra", [[], ["--resume"], ["--no-progress"]])
def test_reproduce_without_a_figure_name_means_all(monkeypatch, tmp_path, extra):
    """The argparse default of a `nargs="*"` positional must not be checked against the figure names."""
    from twolink_edu import cli

    drawn = []
    monkeypatch.setattr(cli, "_reproduce", lambda args: drawn.append(args.what) or 0)
    assert main(["reproduce", *extra]) == 0 and drawn == [[]]
    args = cli.build_parser().parse_args(["reproduce", "fig4", "fig6"])
    assert args.what == ["fig4", "fig6"]


@pytest.mark.parametrize(
    "env_id,message",
    [("twolink_edu/NoSuch-v0", "unknown environment"), ("CartPole-v1", "unknown environment")],
)
def test_evaluate_refuses_other_environments_in_one_line(capsys, env_id, message):
    assert main(["evaluate", "--env", env_id, "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "twolink_edu/Reach-v0" in err[0], err


def test_evaluate_the_physical_arm(capsys):
    assert main(["evaluate", "--env", "twolink_edu/ReachPhysics-v0", "--episodes", "2"]) == 0
    assert "success 100.0%" in capsys.readouterr().out


def test_exercises_outside_a_course_checkout(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for argv in (["exercises", "--check"], ["exercises"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "no master notebooks" in err and "course checkout" in err
    assert list(tmp_path.iterdir()) == []  # no exercises/ made


@pytest.mark.parametrize("value,expected", [("1", True), ("0", False), ("", False), ("yes", True)])
def test_quick_flag_parsing(monkeypatch, value, expected):
    monkeypatch.setenv("TWOLINK_EDU_QUICK", value)
    assert config._flag("TWOLINK_EDU_QUICK") is expected


def test_quick_flag_rejects_junk(monkeypatch):
    monkeypatch.setenv("TWOLINK_EDU_QUICK", "maybe")
    with pytest.raises(ValueError, match="set it to 1"):
        config._flag("TWOLINK_EDU_QUICK")


def test_evaluate_a_stored_run_rescores_its_policy(tmp_path, capsys, monkeypatch):
    from twolink_edu import experiments
    from twolink_edu.algos import ddpg
    from twolink_edu.experiments import Curve

    tiny = Curve(ddpg, ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40))
    monkeypatch.setitem(experiments.EXPERIMENTS, "fig6", {"DDPG": tiny})
    experiments.run("fig6", "DDPG", seed=0, episodes=2, out_dir=tmp_path, eval_episodes=4)
    assert main(["evaluate", "--run", "fig6_ddpg_seed0", "--results", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "fig6_ddpg_seed0 (ddpg, seed 0, 2 episodes trained)" in out and "-> the same" in out
    assert main(["evaluate", "--run", "fig6_ddpg_seed9", "--results", str(tmp_path)]) == 2
    assert "give one of its runs, e.g. fig6_ddpg_seed0" in capsys.readouterr().err
    assert main(["evaluate", "--run", "fig6_ddpg_seed0", "--policy", "ik", "--results", str(tmp_path)]) == 2
    assert main(["evaluate", "--results", str(tmp_path)]) == 2


def test_evaluate_a_committed_run_scores_what_it_stored(capsys):
    """``twolink-edu evaluate --run NAME`` on a run shipped with the package: its stored evaluation, re-scored."""
    import re

    assert main(["evaluate", "--run", "fig6_ddpg_seed0"]) == 0
    out = capsys.readouterr().out
    kept = load(RESULTS_DIR / "fig6_ddpg_seed0.json").meta["evaluation"]
    measured = float(re.search(r"mean return\s+(-?\d+\.\d+)", out).group(1))
    assert measured == pytest.approx(kept["mean_return"], abs=0.02 * abs(kept["mean_return"]))  # another CPU: ~rounding
    assert "(100 episodes)" in out


def test_book_build_needs_chapters_and_says_what_went_wrong(tmp_path, capsys):
    assert main(["book", "build", "--quick", "--book", str(tmp_path / "nowhere"), "--out", str(tmp_path / "s")]) == 2
    assert "no chapters" in capsys.readouterr().err and not (tmp_path / "s").exists()
    broken = tmp_path / "book"
    broken.mkdir()
    (broken / "01_broken.ipynb").write_text(
        '{"cells": [{"cell_type": "code", "execution_count": null, "id": "c0", "metadata": {}, "outputs": [],'
        ' "source": "1 / 0"}], "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3",'
        ' "language": "python"}}, "nbformat": 4, "nbformat_minor": 5}'
    )
    assert main(["book", "build", "--quick", "--book", str(broken), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err
    assert "01_broken.ipynb failed to execute" in err and "ZeroDivisionError" in err and "Traceback" not in err
    assert "\x1b[" not in err  # no terminal colour codes in the message
    assert not (tmp_path / "s").exists()  # nothing half-built is left


@pytest.mark.slow(seconds=45)
def test_reproduce_trains_and_draws_the_chapter_10_experiments_when_named(tmp_path, monkeypatch):
    """`reproduce ablation sound mismatch --results DIR` trains what DIR lacks and draws each (tiny runs here)."""
    from twolink_edu import experiments
    from twolink_edu.algos import ddpg
    from twolink_edu.envs import REACH_SOUND_ID
    from twolink_edu.experiments import Curve

    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    tiny = {
        "ablation": {"fixed delta 0.1": Curve(ddpg, ddpg.Config(**{**cfg.as_dict(), "noise": "param"}))},
        "sound": {"DDPG": Curve(ddpg, cfg, env=REACH_SOUND_ID)},
        "mismatch": {"links 90-110": Curve(ddpg, cfg, env_kwargs={"task": {"l1": 90.0, "l2": 110.0}})},
    }
    for name, curves in tiny.items():
        monkeypatch.setitem(experiments.EXPERIMENTS, name, curves)
    results, out = tmp_path / "runs", tmp_path / "figs"
    args = ["reproduce", *tiny, "--results", str(results), "--seeds", "1", "--episodes", "2", "--out", str(out)]
    assert main([*args, "--no-progress"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["ablation.png", "mismatch.png", "sound.png"]
    assert (results / "mismatch_links-90-110_seed0.json").exists()


@pytest.mark.slow(seconds=45)
def test_reproduce_trains_and_draws_figs_6_and_7_in_three_dimensions_when_named(tmp_path, monkeypatch):
    """`reproduce fig6_3d fig7_3d --results DIR` trains the spatial arm's runs and draws both (tiny runs here)."""
    from twolink_edu import experiments
    from twolink_edu.algos import ddpg, ppo
    from twolink_edu.envs import REACH_3D_ID
    from twolink_edu.experiments import Curve
    from twolink_edu.runs import load

    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    tiny = {
        "fig6_3d": {"DPPO": Curve(ppo, ppo.Config(hidden_sizes=(16,), workers=1), env=REACH_3D_ID)},
        "fig7_3d": {
            "parameter noise": Curve(ddpg, ddpg.Config(**{**cfg.as_dict(), "noise": "param"}), env=REACH_3D_ID)
        },
    }
    for name, curves in tiny.items():
        monkeypatch.setitem(experiments.EXPERIMENTS, name, curves)
    results, out = tmp_path / "runs", tmp_path / "figs"
    args = ["reproduce", *tiny, "--results", str(results), "--seeds", "1", "--episodes", "2", "--out", str(out)]
    assert main([*args, "--no-progress"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["fig6_3d.png", "fig7_3d.png"]
    stored = load(results / "fig7_3d_parameter-noise_seed0.json")
    assert stored.env_record["id"] == REACH_3D_ID and stored.agent().act([0.0] * 12).shape == (3,)


@pytest.mark.slow(seconds=20)
def test_reproduce_draws_the_shipped_mismatch_runs_without_training(tmp_path, capsys):
    """`twolink-edu reproduce mismatch` (README): every seed of the experiment ships, so it draws without --results."""
    from twolink_edu import experiments

    assert len(experiments.complete("mismatch")) == len(experiments.EXPERIMENTS["mismatch"])
    assert main(["reproduce", "mismatch", "--out", str(tmp_path), "--no-progress"]) == 0
    assert (tmp_path / "mismatch.png").stat().st_size > 1000
