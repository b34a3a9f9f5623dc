"""Nothing a user made is replaced or deleted, and every error that suggests a command suggests one that works.

Each command that writes (``book build``, ``reproduce``, ``exercises``, ``grade --csv``, a learner's checkpoint) is
tried on a folder or file that holds someone else's work: it is refused in one line and the work is left as it was.
"""

from __future__ import annotations

import hashlib
import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from twolink_edu.cli import main
from twolink_edu.files import MARKER, NotOurs, own_folder, replace_folder

ROOT = Path(__file__).resolve().parents[1]


def _someones_work(folder: Path) -> dict[str, bytes]:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "thesis.tex").write_text("\\chapter{Results}")
    (folder / "data.csv").write_bytes(b"x,y\n1,2\n")
    return _contents(folder)


def _contents(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("twolink-edu: error: ") and "\n" not in err and "Traceback" not in err, err
    return err


# --- folders ----------------------------------------------------------------------------------------
def test_book_build_refuses_a_folder_of_someone_elses_files(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    work = _someones_work(tmp_path / "mine")
    assert main(["book", "build", "--quick", "--out", str(tmp_path / "mine")]) == 2
    err = _one_line_error(capsys)
    assert "did not make" in err and "thesis.tex" in err and "--out" in err and "delete" not in err
    assert _contents(tmp_path / "mine") == work


@pytest.mark.parametrize("where", [".", "home", "checkout", "parent"])
def test_the_current_folder_home_and_checkouts_are_refused(tmp_path, capsys, monkeypatch, where):
    monkeypatch.chdir(ROOT)
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    out = {".": ".", "home": str(home), "checkout": str(ROOT), "parent": str(ROOT.parent)}[where]
    before = sorted(p.name for p in Path(out).iterdir())
    assert main(["book", "build", "--quick", "--out", out]) == 2
    err = _one_line_error(capsys)
    assert any(w in err for w in ("current folder", "holds the current one", "home folder", "git checkout")), err
    assert sorted(p.name for p in Path(out).iterdir()) == before


def test_a_folder_we_made_is_replaced_whole_and_nothing_else(tmp_path):
    site = tmp_path / "site"
    staged = tmp_path / "staged"
    staged.mkdir()
    (staged / "index.html").write_text("one")
    (staged / "old-page.html").write_text("from the first build")
    replace_folder(staged, site, "the site")
    assert (site / MARKER).is_file() and (site / "index.html").read_text() == "one"
    again = tmp_path / "again"
    again.mkdir()
    (again / "index.html").write_text("two")
    replace_folder(again, site, "the site")  # ours, every file listed by its marker: replaced whole
    assert sorted(p.name for p in site.iterdir()) == [MARKER, "index.html"]
    assert (site / "index.html").read_text() == "two"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging left beside it
    (site / "my-notes.txt").write_text("written into the site after it was built")
    third = tmp_path / "third"
    third.mkdir()
    with pytest.raises(NotOurs, match=r"did not make, or changed since it made them \(my-notes.txt\)"):
        replace_folder(third, site, "the site")
    assert (site / "my-notes.txt").is_file() and (site / "index.html").read_text() == "two"
    figures = own_folder(tmp_path / "figures", "figures")
    (figures / "fig4.png").write_bytes(b"png")
    with pytest.raises(NotOurs, match="did not make for the site"):
        replace_folder(third, figures, "the site")  # ours, but made for something else
    assert (figures / "fig4.png").read_bytes() == b"png"
    foreign = tmp_path / "foreign"
    work = _someones_work(foreign)
    with pytest.raises(NotOurs):
        replace_folder(tmp_path / "none", foreign, "the site")
    assert _contents(foreign) == work


def test_an_empty_or_new_folder_is_ours_a_file_is_not(tmp_path):
    (tmp_path / "empty").mkdir()
    assert (own_folder(tmp_path / "empty", "figures") / MARKER).is_file()
    assert (own_folder(tmp_path / "new" / "deeper", "figures") / MARKER).is_file()
    (tmp_path / "a-file").write_text("keep")
    with pytest.raises(NotOurs, match="is a file"):
        own_folder(tmp_path / "a-file", "figures")
    assert (tmp_path / "a-file").read_text() == "keep"


def test_reproduce_refuses_a_figures_folder_of_someone_elses(tmp_path, capsys):
    work = _someones_work(tmp_path / "figs")
    assert main(["reproduce", "fig4", "--out", str(tmp_path / "figs"), "--no-progress"]) == 2
    assert "did not make" in _one_line_error(capsys)
    assert _contents(tmp_path / "figs") == work


# --- trial runs never replace the full-scale figures -------------------------------------------------
def _tiny_sound(monkeypatch):
    """The `sound` experiment as one tiny DDPG curve (a few seconds to train)."""
    from twolink_edu import experiments
    from twolink_edu.algos import ddpg
    from twolink_edu.envs import REACH_SOUND_ID
    from twolink_edu.experiments import Curve

    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    monkeypatch.setitem(experiments.EXPERIMENTS, "sound", {"DDPG": Curve(ddpg, cfg, env=REACH_SOUND_ID)})


@pytest.mark.slow(seconds=15)
def test_a_trial_run_draws_into_a_folder_of_its_own(tmp_path, monkeypatch, capsys):
    _tiny_sound(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "fig4", "--no-progress"]) == 0  # a full-scale figure, drawn without training
    full = (tmp_path / "figures" / "fig4.png").read_bytes()
    capsys.readouterr()
    assert main(["reproduce", "sound", "fig4", "--results", "runs", "--seeds", "1", "--episodes", "2",
                 "--no-progress"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "figures/trial-1x2/sound.png" in printed and (tmp_path / "figures" / "trial-1x2" / "fig4.png").is_file()
    assert not (tmp_path / "figures" / "sound.png").exists()
    assert (tmp_path / "figures" / "fig4.png").read_bytes() == full


# --- damaged runs: the suggested command works ---------------------------------------------------------
@pytest.mark.slow(seconds=15)
def test_the_command_a_damaged_run_suggests_trains_it_again(tmp_path, monkeypatch, capsys):
    _tiny_sound(monkeypatch)
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "sound", "--results", "runs", "--seeds", "1", "--episodes", "2", "--no-progress"]) == 0
    history = tmp_path / "runs" / "sound_ddpg_seed0.npz"
    damaged = b"not a zip file"
    history.write_bytes(damaged)
    capsys.readouterr()
    assert main(["evaluate", "--run", "sound_ddpg_seed0", "--results", "runs"]) == 2
    err = _one_line_error(capsys)
    assert "delete it" not in err
    (suggested,) = re.findall(r"`(twolink-edu [^`]*)`", err)
    assert suggested == "twolink-edu reproduce sound --results runs --resume --seeds 1 --episodes 2", err
    assert main([*shlex.split(suggested)[1:], "--no-progress"]) == 0  # as suggested: it works
    assert (tmp_path / "runs" / "damaged" / "sound_ddpg_seed0.npz").read_bytes() == damaged  # kept, aside
    assert main(["evaluate", "--run", "sound_ddpg_seed0", "--results", "runs"]) == 0


def test_a_damaged_shipped_run_suggests_reinstalling(tmp_path, monkeypatch):
    from twolink_edu import runs

    shipped = tmp_path / "results"
    shipped.mkdir()
    (shipped / "fig6_ddpg_seed0.json").write_text("{broken")
    monkeypatch.setattr(runs, "RESULTS_DIR", shipped)
    with pytest.raises(runs.DamagedRun, match="reinstall") as err:
        runs.load(shipped / "fig6_ddpg_seed0.json")
    assert "reproduce" not in str(err.value) and "delete" not in str(err.value)


def test_a_file_that_is_no_figures_run_suggests_no_figure(tmp_path):
    from twolink_edu import runs

    (tmp_path / "adir_seed0.json").write_text("{broken")
    with pytest.raises(runs.DamagedRun) as err:
        runs.load(tmp_path / "adir_seed0.json")
    assert "reproduce" not in str(err.value) and "not one of twolink-edu's runs" in str(err.value)


def test_evaluate_names_a_folder_as_a_folder(tmp_path, capsys):
    (tmp_path / "adir.json").mkdir()
    assert main(["evaluate", "--run", str(tmp_path / "adir.json")]) == 2
    err = _one_line_error(capsys)
    assert "is a folder" in err and "reproduce" not in err


# --- checkpoints ------------------------------------------------------------------------------------
def test_a_checkpoint_path_that_is_a_folder_or_someone_elses_file(tmp_path):
    from twolink_edu.algos import ddpg

    cfg = ddpg.Config(hidden_sizes=(8,), learning_starts=20, max_episode_steps=10)
    work = _someones_work(tmp_path / "runs")
    with pytest.raises(ValueError, match="is a folder: give the path of a checkpoint file") as err:
        ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=1, checkpoint=tmp_path / "runs")
    assert "delete" not in str(err.value)
    with pytest.raises(ValueError, match="not one of its own") as err:
        ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=1, checkpoint=tmp_path / "runs" / "data.csv")
    assert "delete" not in str(err.value)
    assert _contents(tmp_path / "runs") == work


# --- grade --csv ------------------------------------------------------------------------------------
def test_grade_csv_never_overwrites_a_file_that_is_not_a_grades_csv(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    sheet = tmp_path / "marks.csv"
    sheet.write_text("student,mark\nada,20\n")
    notebook = ROOT / "exercises" / "01_two_link_arm" / "01_two_link_arm.ipynb"
    assert main(["grade", str(notebook), "--csv", str(sheet)]) == 2
    assert "not a CSV of grades" in _one_line_error(capsys)
    assert sheet.read_text() == "student,mark\nada,20\n"
    assert main(["grade", str(notebook), "--csv", str(tmp_path)]) == 2
    assert "is a folder" in _one_line_error(capsys)


def test_a_grades_csv_written_before_may_be_written_again(tmp_path):
    from twolink_edu.grading.class_run import check_csv_target, write_csv
    from twolink_edu.grading.report import Report

    path = tmp_path / "grades.csv"
    write_csv([Report("a.ipynb", [])], path)
    check_csv_target(path)  # ours: no error
    write_csv([Report("b.ipynb", [])], path)
    assert "b.ipynb" in path.read_text()


# --- exercises ---------------------------------------------------------------------------------------
@pytest.mark.slow(seconds=30)
def test_exercises_keeps_a_students_files_and_removes_only_what_it_made(tmp_path, capsys):
    course = tmp_path / "course"
    shutil.copytree(ROOT / "solutions", course / "solutions")
    shutil.copytree(ROOT / "exercises", course / "exercises")
    folder = course / "exercises" / "05_ddpg"
    (folder / "my-notes.md").write_text("the critic's target: remember the (1 - d)")
    (folder / ".ipynb_checkpoints").mkdir(exist_ok=True)
    (folder / ".ipynb_checkpoints" / "05_ddpg-checkpoint.ipynb").write_text("{}")
    made = json.loads((folder / MARKER).read_text())["files"]
    stale = folder / "tests" / "q99.py"  # as if an earlier build had made a question no master has now
    stale.write_text("OK_FORMAT = True\n")
    made["tests/q99.py"] = hashlib.sha256(stale.read_bytes()).hexdigest()
    (folder / MARKER).write_text(json.dumps({"made_by": "twolink-edu", "what": "x", "files": made}))
    assert main(["exercises", "--root", str(course)]) == 0
    assert (folder / "my-notes.md").read_text().startswith("the critic's")
    assert (folder / ".ipynb_checkpoints" / "05_ddpg-checkpoint.ipynb").is_file()
    assert not stale.exists()  # ours, and no longer made
    assert main(["exercises", "--root", str(course), "--check"]) == 1  # the notes are not made from a master
    assert "my-notes.md is not made from any master" in capsys.readouterr().out


# --- a fast, clean start ------------------------------------------------------------------------------
def _cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    import os

    return subprocess.run(
        [sys.executable, "-c", "import sys; from twolink_edu.cli import main; sys.exit(main(sys.argv[1:]))", *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=120,
    )


def test_a_bad_quick_flag_is_one_line_and_version_still_answers():
    out = _cli("--version", env={"TWOLINK_EDU_QUICK": "maybe"})
    assert out.returncode == 0 and out.stdout.startswith("twolink-edu "), out.stderr
    out = _cli("evaluate", "--episodes", "1", env={"TWOLINK_EDU_QUICK": "maybe"})
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
    assert "TWOLINK_EDU_QUICK='maybe' is not understood" in out.stderr


def test_version_help_and_a_missing_notebook_do_not_load_the_figure_code():
    probe = (
        "import sys\nfrom twolink_edu.cli import main\n"
        "for argv in (['--version'], ['--help'], ['reproduce', '--help']):\n"
        "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
        "assert main(['grade', 'nowhere.ipynb']) == 2\n"
        "print(sorted(m for m in sys.modules if m.startswith(('matplotlib', 'otter', 'twolink_edu.book.fig'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout
    assert "nowhere.ipynb: no such file" in out.stderr


def test_the_catalogue_names_every_figure_the_figures_module_draws():
    from twolink_edu.book import catalogue, figures

    assert list(figures.FIGURES) == list(catalogue.DRAWN) and list(figures.EXPERIMENT_FIGURES) == list(
        catalogue.FROM_RUNS
    )
    assert figures.FIGURES["fig4"] is figures.figure_4


# --- re-scoring on another machine -----------------------------------------------------------------------
class _Result:
    def __init__(self, mean_return: float, success_rate: float):
        self.mean_return, self.success_rate = mean_return, success_rate


def test_a_rescore_knows_the_machine(monkeypatch):
    from twolink_edu import cli, runs

    stored = runs.StoredRun(
        {"evaluation": {"mean_return": 50.86, "success_rate": 0.96}, "provenance": {"platform": {"cpu": "Xeon"}}},
        history=None,
    )
    monkeypatch.setattr(runs, "platform_fingerprint", lambda: {"cpu": "EPYC"})
    assert cli.rescore_verdict(stored, _Result(50.85, 0.96)).startswith("within rounding on another CPU (trained on")
    assert cli.rescore_verdict(stored, _Result(40.0, 0.80)).startswith("DIFFERENT (the file or the code changed")
    monkeypatch.setattr(runs, "platform_fingerprint", lambda: {"cpu": "Xeon"})
    assert cli.rescore_verdict(stored, _Result(50.86, 0.96)) == "the same"
    assert cli.rescore_verdict(stored, _Result(50.85, 0.96)).startswith("DIFFERENT (the file or the code changed")
    assert np.isclose(cli.RESCORE_SUCCESS_TOLERANCE, 0.03)


def test_a_folder_that_holds_only_folders_we_made_is_ours(tmp_path):
    own_folder(tmp_path / "figures" / "quick", "figures")  # figures/ made for it: marked too
    own_folder(tmp_path / "figures", "figures")
    (tmp_path / "mixed" / "quick").mkdir(parents=True)
    own_folder(tmp_path / "mixed" / "quick", "figures")
    (tmp_path / "mixed" / "notes.txt").write_text("mine")
    with pytest.raises(NotOurs, match=r"notes.txt"):
        own_folder(tmp_path / "mixed", "figures")


# --- what a newcomer hit: missing extras, argparse's errors, the shipped runs' budget -----------------------------
def test_grade_without_the_grading_extra_says_what_to_install(capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "otter" else real(name, *a))
    notebook = ROOT / "exercises" / "01_two_link_arm" / "01_two_link_arm.ipynb"
    assert main(["grade", str(notebook)]) == 2
    assert "pip install 'twolink-edu[grading]'" in _one_line_error(capsys)


def test_book_build_checks_what_it_needs_before_running_any_chapter(tmp_path, capsys, monkeypatch):
    from twolink_edu.book import site

    monkeypatch.chdir(ROOT)
    monkeypatch.setitem(site.SITE_MODULES, "no_such_module_here", "no-such-package")
    monkeypatch.setattr(site, "_execute", lambda *a: pytest.fail("a chapter ran before the check"))
    assert main(["book", "build", "--quick", "--out", str(tmp_path / "site")]) == 2
    assert "needs no-such-package: pip install 'twolink-edu[site]'" in _one_line_error(capsys)
    assert not (tmp_path / "site").exists()


@pytest.mark.parametrize("missing", ["chromium", "playwright"])
def test_book_build_pdf_without_chromium_or_playwright_says_so_before_running_any_chapter(
    tmp_path, capsys, monkeypatch, missing
):
    import importlib.util

    from twolink_edu.book import site, site_pdf

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(site, "check_requirements", lambda: None)  # the site's own packages: not what is tested
    if missing == "chromium":
        monkeypatch.setattr(site_pdf.shutil, "which", lambda name: None)
    else:
        real = importlib.util.find_spec
        monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == missing else real(name, *a))
    monkeypatch.setattr(site, "_execute", lambda *a: pytest.fail("a chapter ran before the check"))
    assert main(["book", "build", "--quick", "--pdf", "--out", str(tmp_path / "site")]) == 2
    err = _one_line_error(capsys)
    assert f"printing the book needs {'Chromium' if missing == 'chromium' else missing}" in err, err
    assert not (tmp_path / "site").exists()


def test_argparse_errors_are_one_line_too(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["reproduce", "fig99"])
    assert exit_.value.code == 2
    err = _one_line_error(capsys)
    assert "unknown figure 'fig99'" in err and "twolink-edu reproduce --help" in err


def test_a_trial_budget_without_results_says_to_pass_results(capsys):
    assert main(["reproduce", "fig6", "--seeds", "1", "--episodes", "3"]) == 2
    err = _one_line_error(capsys)
    assert "shipped with twolink-edu are 5 seeds x 2000 episodes" in err and "pass --results DIR" in err
    assert "another --results" not in err and "never overwritten" not in err
    assert main(["reproduce", "fig6", "--seeds", "0"]) == 2
    assert _one_line_error(capsys).endswith("--seeds must be >= 1, got 0")
    assert main(["reproduce", "fig6", "--quick", "--seeds", "5"]) == 2  # typed, though it is the default
    assert _one_line_error(capsys).endswith("--quick sets 2 seeds x 20 episodes: leave out --seeds and --episodes")


def test_an_unknown_run_is_named_in_a_short_line(capsys):
    assert main(["evaluate", "--run", "nonexistent"]) == 2
    err = _one_line_error(capsys)
    assert "no stored run 'nonexistent'" in err and "in all)" in err and len(err) < 400
    assert "e.g. fig6_" in err and "fig6_3d_" in err  # a run of each figure, the paper's first


def test_evaluating_a_run_names_what_is_wrong_with_its_options_and_paths(tmp_path, capsys):
    run = ["evaluate", "--run", "fig6_ddpg_seed0"]
    assert main([*run, "--env", "twolink_edu/Reach-v0", "--seed", "10000"]) == 2  # typed, though equal to defaults
    assert _one_line_error(capsys).endswith("leave out --env, --seed")
    assert main([*run, "--results", str(tmp_path / "none")]) == 2
    assert "is not a folder of stored runs" in _one_line_error(capsys)
    assert main(["evaluate", "--run", str(tmp_path / "mine.json")]) == 2
    assert f"no file {tmp_path / 'mine.json'}" in _one_line_error(capsys)
    (tmp_path / "notes.txt").write_text("mine")
    assert (
        main(["reproduce", "fig6", "--quick", "--results", str(tmp_path / "notes.txt"), "--out", str(tmp_path / "f")])
        == 2
    )
    assert "is a file, not a folder" in _one_line_error(capsys)
    assert (tmp_path / "notes.txt").read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == [
        "notes.txt"
    ]


def test_replacing_a_folder_deletes_only_what_its_marker_lists(tmp_path, capsys):
    """The swapped-out folder goes file by file from its marker's list: a file that appears there between the check
    and the swap (the check cannot see the future) is kept, with its folder, and said so."""
    from twolink_edu.files import _remove_ours, digest, mark

    ours = tmp_path / "site"
    (ours / "sub").mkdir(parents=True)
    for name in ("index.html", "sub/page.html"):
        (ours / name).write_text("made by a build")
    mark(ours, "the web edition", {n: digest(ours / n) for n in ("index.html", "sub/page.html")}, ["sub"])
    _remove_ours(ours)
    assert not ours.exists()  # all of it ours: gone
    (ours / "sub").mkdir(parents=True)
    (ours / "index.html").write_text("made by a build")
    (ours / "sub" / "notes.txt").write_text("a reader's")
    mark(ours, "the web edition", {"index.html": digest(ours / "index.html")}, ["sub"])
    _remove_ours(ours)
    assert sorted(p.relative_to(ours).as_posix() for p in ours.rglob("*")) == ["sub", "sub/notes.txt"]
    assert f"kept {ours}" in capsys.readouterr().err
