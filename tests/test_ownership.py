"""Nothing a user made is lost: what a writing command owns is decided by content, never through a symbolic link.

Each command that writes (``exercises``, ``book build --out``, ``reproduce --results``/``--out``, ``grade --csv``)
replaces only what it wrote itself, unchanged since (its marker records each file's SHA-256), and a second writer of
the same target gets one line while the first holds its lock.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
from pathlib import Path

import pytest

from twolink_edu.cli import main
from twolink_edu.files import (
    MARKER,
    InUse,
    NotOurs,
    check_replaceable,
    locked,
    mark_made,
    own_folder,
    replace_folder,
    write_owned,
)

ROOT = Path(__file__).resolve().parents[1]


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("twolink-edu: error:") and "\n" not in err and "Traceback" not in err, err
    return err


def _tree(folder: Path) -> dict[str, bytes | str]:
    """Everything under ``folder``, links as their targets, never followed."""
    out: dict[str, bytes | str] = {}
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(folder).as_posix()
        out[rel] = f"-> {p.readlink()}" if p.is_symlink() else (p.read_bytes() if p.is_file() else "dir")
    return out


# --- exercises -----------------------------------------------------------------------------------------
@pytest.fixture
def course(tmp_path) -> Path:
    course = tmp_path / "course"
    shutil.copytree(ROOT / "solutions", course / "solutions")
    shutil.copytree(ROOT / "exercises", course / "exercises")
    return course


def _answer(notebook: Path) -> None:
    """Type an answer into the first ``...`` of a code cell and save the notebook, without running it."""
    nb = json.loads(notebook.read_text())
    cell = next(c for c in nb["cells"] if c["cell_type"] == "code" and "..." in "".join(c["source"]))
    cell["source"] = "".join(cell["source"]).replace("...", "my_answer = 42  # typed by a student", 1)
    notebook.write_text(json.dumps(nb, indent=1))


@pytest.mark.slow(seconds=45)
def test_exercises_never_replaces_a_saved_answer_and_force_keeps_it_beside(course, capsys):
    notebook = course / "exercises" / "01_two_link_arm" / "01_two_link_arm.ipynb"
    _answer(notebook)  # saved, never run: no outputs, as a cleared notebook has none
    saved = notebook.read_bytes()
    assert main(["exercises", "--root", str(course)]) == 2
    err = _one_line_error(capsys)
    assert "01_two_link_arm.ipynb has changed since twolink-edu made it" in err and "nothing was written" in err
    assert notebook.read_bytes() == saved
    (suggested,) = re.findall(r"`(twolink-edu [^`]*)`", err)
    assert suggested == f"twolink-edu exercises --root {course} --force"  # and it works on this situation:
    assert main(shlex.split(suggested)[1:]) == 0
    kept = notebook.with_name("01_two_link_arm.mine.ipynb")
    assert kept.read_bytes() == saved and "my_answer = 42" not in notebook.read_text()
    assert main(["exercises", "--root", str(course), "--check"]) == 1  # the kept work is not made from a master
    assert main(["exercises", "--root", str(course)]) == 0  # fresh files, vouched for by the marker: rewritten


@pytest.mark.slow(seconds=30)
def test_exercises_never_writes_through_a_symbolic_link(course, tmp_path, capsys):
    elsewhere = tmp_path / "my-own-tests"
    elsewhere.mkdir()
    (elsewhere / "q1.py").write_text("a file of mine")
    tests = course / "exercises" / "02_reaching_mdp" / "tests"
    shutil.rmtree(tests)
    tests.symlink_to(elsewhere, target_is_directory=True)
    assert main(["exercises", "--root", str(course)]) == 2
    assert "tests has changed since" in _one_line_error(capsys)
    assert _tree(elsewhere) == {"q1.py": b"a file of mine"}
    assert main(["exercises", "--root", str(course), "--force"]) == 0  # the link is renamed, not followed
    assert _tree(elsewhere) == {"q1.py": b"a file of mine"}
    assert (course / "exercises" / "02_reaching_mdp" / "tests.mine").is_symlink() and tests.is_dir()


# --- exercises --into: a student's course folder -------------------------------------------------------
@pytest.fixture
def shipped(tmp_path, monkeypatch) -> Path:
    """The exercises an installation carries (its package data), here a copy of the checkout's ``exercises/``."""
    from twolink_edu.grading import assign

    copy = tmp_path / "site-packages" / "twolink_edu" / "exercises"
    shutil.copytree(ROOT / "exercises", copy)
    monkeypatch.setattr(assign, "shipped", lambda: copy)
    return copy


def _stats(folder: Path) -> dict[str, tuple[int, int]]:
    return {p.relative_to(folder).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns) for p in folder.rglob("*")}


def _made(folder: Path) -> dict[str, bytes]:
    """Each exercise's files as ``twolink-edu exercises`` made them (its marker's list), by path under ``folder``."""
    from twolink_edu.files import made_files

    return {f"{d.name}/{rel}": (d / rel).read_bytes() for d in sorted(folder.iterdir()) if d.is_dir()
            for rel in made_files(d)}  # fmt: skip


def test_exercises_into_a_new_folder_puts_every_exercise_there_and_again_changes_nothing(shipped, tmp_path, capsys):
    course = tmp_path / "my course"
    assert main(["exercises", "--into", str(course)]) == 0
    out = capsys.readouterr().out
    assert f"wrote 10 exercises into {course}/" in out and shlex.quote(str(course)) in out.splitlines()[-1]
    assert _made(course) == _made(shipped) and len(_made(course)) > 40  # each notebook and its public tests
    assert sorted(p.name for p in course.iterdir()) == sorted(p.name for p in shipped.iterdir() if p.is_dir())
    before = _stats(course)
    assert main(["exercises", "--into", str(course)]) == 0  # again: nothing to do, nothing touched
    assert f"the exercises in {course}/ are up to date" in capsys.readouterr().out
    assert _stats(course) == before
    assert not list(course.parent.glob("*twolink-edu-lock"))  # the lock went with the command


def test_exercises_into_keeps_started_work_and_force_keeps_it_beside(shipped, tmp_path, capsys):
    course = tmp_path / "course"
    assert main(["exercises", "--into", str(course)]) == 0
    notebook = course / "05_ddpg" / "05_ddpg.ipynb"
    _answer(notebook)
    (course / "05_ddpg" / "my notes.txt").write_text("Eq. 4 first")
    before = _tree(course)
    assert main(["exercises", "--into", str(course)]) == 2
    err = _one_line_error(capsys)
    assert "05_ddpg.ipynb has changed since twolink-edu made it" in err and "nothing was written" in err
    assert _tree(course) == before
    (suggested,) = re.findall(r"`(twolink-edu [^`]*)`", err)
    assert suggested == f"twolink-edu exercises --into {course} --force"  # and it works on this situation:
    assert main(shlex.split(suggested)[1:]) == 0
    assert notebook.with_name("05_ddpg.mine.ipynb").read_bytes() == before["05_ddpg/05_ddpg.ipynb"]
    assert notebook.read_bytes() == (shipped / "05_ddpg" / "05_ddpg.ipynb").read_bytes()
    assert (course / "05_ddpg" / "my notes.txt").read_text() == "Eq. 4 first"
    assert main(["exercises", "--into", str(course)]) == 0  # the kept work stays beside the fresh copy
    assert notebook.with_name("05_ddpg.mine.ipynb").is_file()


def test_exercises_into_adopts_an_unzipped_exercise_and_refuses_changed_shipped_files(shipped, tmp_path, capsys):
    course = tmp_path / "course"
    shutil.copytree(shipped / "01_two_link_arm", course / "01_two_link_arm", ignore=shutil.ignore_patterns(MARKER))
    assert main(["exercises", "--into", str(course)]) == 0  # the same files, from the site's zip: no one's work
    assert _made(course) == _made(shipped)
    _answer(shipped / "02_reaching_mdp" / "02_reaching_mdp.ipynb")
    assert main(["exercises", "--into", str(tmp_path / "other")]) == 2
    assert "the exercises this installation carries were changed" in _one_line_error(capsys)
    assert not (tmp_path / "other").exists()
    assert main(["exercises", "--into", str(course), "--root", "."]) == 2
    assert "neither --root nor --check" in _one_line_error(capsys)


def test_exercises_into_never_writes_through_a_symbolic_link(shipped, tmp_path, capsys):
    course, elsewhere = tmp_path / "course", tmp_path / "my-own"
    elsewhere.mkdir()
    (elsewhere / "05_ddpg.ipynb").write_text("a notebook of mine")
    link = tmp_path / "link-to-course"
    link.symlink_to(elsewhere, target_is_directory=True)
    assert main(["exercises", "--into", str(link)]) == 2  # the course folder itself a link
    assert "is a symbolic link" in _one_line_error(capsys)
    course.mkdir()
    (course / "05_ddpg").symlink_to(elsewhere, target_is_directory=True)  # an exercise's folder a link
    assert main(["exercises", "--into", str(course)]) == 2
    assert f"{course / '05_ddpg'} has changed since" in _one_line_error(capsys)
    assert _tree(elsewhere) == {"05_ddpg.ipynb": b"a notebook of mine"} and list(course.iterdir()) == [
        course / "05_ddpg"
    ]
    assert main(["exercises", "--into", str(course), "--force"]) == 0  # the link is renamed, not followed
    assert _tree(elsewhere) == {"05_ddpg.ipynb": b"a notebook of mine"}
    assert (course / "05_ddpg.mine").is_symlink() and _made(course) == _made(shipped)
    assert f"kept the changed {course / '05_ddpg'} as {course / '05_ddpg.mine'}" in capsys.readouterr().err
    with locked(course, "folder for the exercises"):  # a second writer of the same course folder
        assert main(["exercises", "--into", str(course)]) == 2
    assert "being written by another twolink-edu command" in _one_line_error(capsys)


# --- a folder replaced whole (the site) ----------------------------------------------------------------------
def _built(path: Path, files: dict[str, str]) -> Path:
    staged = path.with_name(path.name + "-staged")
    for rel, text in files.items():
        (staged / rel).parent.mkdir(parents=True, exist_ok=True)
        (staged / rel).write_text(text)
    return replace_folder(staged, path, "the site")


SITE = {"index.html": "home", "_static/basic.css": "ours", "_static/js/x.js": "js"}


def test_a_site_whose_static_folder_is_a_link_to_the_users_is_refused_and_nothing_there_deleted(tmp_path):
    site = _built(tmp_path / "site", SITE)
    users = tmp_path / "my-styles"
    users.mkdir()
    (users / "basic.css").write_text("the user's own")
    shutil.rmtree(site / "_static")
    (site / "_static").symlink_to(users, target_is_directory=True)
    with pytest.raises(NotOurs, match="_static"):
        _built(site, SITE)
    assert _tree(users) == {"basic.css": b"the user's own"}


@pytest.mark.parametrize("added", ["link to a folder", "link to a file", "empty folder", "changed file"])
def test_what_a_user_added_or_changed_in_a_site_keeps_it(tmp_path, added):
    site = _built(tmp_path / "site", SITE)
    other = tmp_path / "other"
    other.mkdir()
    (other / "keep.txt").write_text("keep")
    if added == "link to a folder":
        (site / "_static" / "mine").symlink_to(other, target_is_directory=True)
    elif added == "link to a file":
        (site / "page.html").symlink_to(other / "keep.txt")
    elif added == "empty folder":
        (site / "drafts").mkdir()
    else:
        (site / "index.html").write_text("edited by hand")
    before = _tree(site)
    with pytest.raises(NotOurs, match="did not make, or changed since"):
        check_replaceable(site, "the site")
    with pytest.raises(NotOurs):
        _built(site, {"index.html": "new"})
    assert _tree(site) == before and _tree(other) == {"keep.txt": b"keep"}


def test_a_marker_listing_a_linked_folder_cannot_make_it_ours(tmp_path):
    """A forged or stale marker may list the files behind a link; they are still never deleted."""
    site = _built(tmp_path / "site", SITE)
    users = tmp_path / "users"
    users.mkdir()
    (users / "basic.css").write_text("the user's own")
    shutil.rmtree(site / "_static")
    (site / "_static").symlink_to(users, target_is_directory=True)
    mark_made(site, "the site")  # walks without following: the link is not listed as ours
    with pytest.raises(NotOurs, match="_static"):
        check_replaceable(site, "the site")
    from twolink_edu.files import _remove_ours

    record = json.loads((site / MARKER).read_text())
    record["files"]["_static/basic.css"] = "0" * 64
    (site / MARKER).write_text(json.dumps(record))
    _remove_ours(site)  # even asked to, it removes nothing through the link
    assert _tree(users) == {"basic.css": b"the user's own"}


def test_out_naming_a_link_to_a_built_site_is_refused(tmp_path, capsys):
    site = _built(tmp_path / "site", SITE)
    link = tmp_path / "published"
    link.symlink_to(site, target_is_directory=True)
    before = _tree(site)
    assert main(["book", "build", "--quick", "--out", str(link)]) == 2
    assert "is a symbolic link" in _one_line_error(capsys)
    assert _tree(site) == before and link.is_symlink()


def test_an_unchanged_site_is_replaced_whole_and_its_empty_folders_go(tmp_path):
    site = _built(tmp_path / "site", {**SITE, "_sources/empty/.keep": ""})
    (site / "_sources" / "empty" / ".keep").unlink()  # a folder the build made, now empty: still its own
    _built(site, {"index.html": "again"})
    assert sorted(_tree(site)) == [MARKER, "index.html"]


# --- figures written into a folder of ours ---------------------------------------------------------------
def test_a_figure_replaces_only_a_figure_it_wrote(tmp_path):
    out = own_folder(tmp_path / "figures", "figures")
    write_owned(out, "fig4.png", lambda f: f.write(b"one"))
    write_owned(out, "fig4.png", lambda f: f.write(b"two"))  # ours, unchanged since: replaced
    assert (out / "fig4.png").read_bytes() == b"two"
    (out / "fig5.png").write_bytes(b"a picture of mine")
    with pytest.raises(NotOurs, match="fig5.png was not made by twolink-edu"):
        write_owned(out, "fig5.png", lambda f: f.write(b"figure"))
    (out / "fig4.png").write_bytes(b"annotated by hand")
    with pytest.raises(NotOurs, match="changed since"):
        write_owned(out, "fig4.png", lambda f: f.write(b"three"))
    assert (out / "fig5.png").read_bytes() == b"a picture of mine"
    assert (out / "fig4.png").read_bytes() == b"annotated by hand"
    link = tmp_path / "linked"
    link.symlink_to(out, target_is_directory=True)
    with pytest.raises(NotOurs, match="symbolic link"):
        own_folder(link, "figures")


# --- locks ------------------------------------------------------------------------------------------------
def test_a_second_writer_of_a_locked_target_gets_one_line(tmp_path):
    target = tmp_path / "runs"
    with locked(target, "--results folder"):
        with pytest.raises(InUse, match=r"runs is being written by another twolink-edu command now"):
            with locked(target, "--results folder"):
                pass
    with locked(target, "--results folder"):  # released: free again, and no lock file is left
        pass
    assert list(tmp_path.iterdir()) == []


# --- runs: a results folder locked while written; no file of a run replaced -------------------------------------
@pytest.fixture
def tiny_sound(monkeypatch):
    """The `sound` experiment as one tiny DDPG curve (a few seconds to train)."""
    from twolink_edu import experiments
    from twolink_edu.algos import ddpg
    from twolink_edu.envs import REACH_SOUND_ID

    cfg = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    monkeypatch.setitem(experiments.EXPERIMENTS, "sound", {"DDPG": experiments.Curve(ddpg, cfg, env=REACH_SOUND_ID)})


def test_a_second_reproduce_into_a_results_folder_being_written_is_refused(tmp_path, tiny_sound, capsys):
    results, figs = tmp_path / "runs", tmp_path / "figs"
    common = ["reproduce", "sound", "--seeds", "1", "--results", str(results), "--no-progress"]
    with locked(results, "--results folder"):  # as a first reproduce holds it while it trains
        assert main([*common, "--episodes", "3", "--out", str(figs)]) == 2
        assert "is being written by another twolink-edu command now" in _one_line_error(capsys)
    assert not results.exists()
    assert main([*common, "--episodes", "2", "--out", str(figs)]) == 0
    stored = _tree(results)
    assert main([*common, "--episodes", "3", "--out", str(tmp_path / "figs3")]) == 2  # another budget: kept
    assert "never overwritten" in _one_line_error(capsys) and _tree(results) == stored


def test_a_lone_file_named_like_a_runs_weights_is_never_overwritten(tmp_path, tiny_sound, capsys):
    results = tmp_path / "runs"
    results.mkdir()
    mine = results / "sound_ddpg_seed0.weights.npz"
    mine.write_bytes(b"my own weights")
    common = ["reproduce", "sound", "--seeds", "1", "--episodes", "2", "--results", str(results), "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "f1")]) == 2
    err = _one_line_error(capsys)
    assert "cannot be read" in err and mine.read_bytes() == b"my own weights"
    (suggested,) = re.findall(r"`(twolink-edu [^`]*)`", err)  # the command as typed, resumed: the same budget
    assert shlex.split(suggested)[1:] == [*common, "--out", str(tmp_path / "f1"), "--resume"]
    assert main(shlex.split(suggested)[1:]) == 0  # moved aside, then trained anew
    assert (results / "damaged" / mine.name).read_bytes() == b"my own weights"
    from twolink_edu import runs

    with pytest.raises(NotOurs, match="is there already"):  # and the writer itself never replaces a file
        runs.write(results, "sound_ddpg_seed0", {}, runs.load(results / "sound_ddpg_seed0.json").history, {})


# --- grades: a CSV written before keeps every row and column it did not grade now ---------------------------
def _report(notebook: str, score: float):
    from twolink_edu.grading.report import QuestionResult, Report

    return Report(notebook, [QuestionResult("q1", score, 1.0), QuestionResult("q2", 0.0, 1.0, ["wrong"])])


def test_regrading_keeps_a_hand_added_row_and_column_and_other_sections(tmp_path):
    from twolink_edu.grading.class_run import write_csv

    path = tmp_path / "grades.csv"
    write_csv([_report("section-a/ada.ipynb", 1.0)], path)
    lines = path.read_text().splitlines()
    lines[0] += ",comment"
    lines[1] += ",checked"
    lines.append("section-a/late.ipynb,01_two_link_arm,,,,1,2,graded by hand: late hand-in,")
    path.write_text("\n".join(lines) + "\n")
    write_csv([_report("section-b/bob.ipynb", 0.0)], path)  # another section, in turn
    write_csv([_report("section-a/ada.ipynb", 0.0)], path)  # regraded
    import csv

    with path.open(newline="") as f:
        rows = {r["notebook"]: r for r in csv.DictReader(f)}
    assert sorted(rows) == ["section-a/ada.ipynb", "section-a/late.ipynb", "section-b/bob.ipynb"]
    assert rows["section-a/ada.ipynb"]["q1"] == "0" and rows["section-a/ada.ipynb"]["comment"] == "checked"
    assert rows["section-a/late.ipynb"]["reasons"] == "graded by hand: late hand-in"
    assert rows["section-b/bob.ipynb"]["total"] == "0"


def test_a_checkpoint_another_process_trains_on_is_refused_in_one_line(tmp_path):
    """Two runs on one checkpoint would each overwrite the other's state: the second, in another process, is refused;
    in one process, a run that ended by an exception (its traceback still holding its checkpoint) gives way."""
    import subprocess
    import sys

    from twolink_edu.algos import ddpg

    path = tmp_path / "run.npz"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from twolink_edu.files import Lock; "
         f"Lock({str(path)!r}, 'checkpoint path').acquire(); print('held', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(InUse, match="run.npz is being written by another twolink-edu command now"):
            ddpg.train("twolink_edu/Reach-v0", ddpg.Config(hidden_sizes=(8,)), seed=0, episodes=1, checkpoint=path)
    finally:
        holder.kill()
        holder.wait()
    cfg = ddpg.Config(hidden_sizes=(8,), learning_starts=10, max_episode_steps=20)

    def stop(row: dict) -> None:
        raise KeyboardInterrupt  # as Ctrl-C after the first episode

    with pytest.raises(KeyboardInterrupt) as kept:  # a run stopped mid-way, its traceback (and checkpoint) kept
        ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=3, checkpoint=path, log=stop)
    ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=1, checkpoint=path)  # the same process: not refused
    assert kept.value is not None and path.is_file()


def test_no_writer_follows_a_symbolic_link_out_of_what_it_owns(tmp_path, tiny_sound, capsys):
    """A checkpoint, a log, an agent file or a results folder's inner folders given as links to someone's files."""
    from twolink_edu.algos import ddpg

    theirs = tmp_path / "theirs"
    theirs.mkdir()
    (theirs / "keep.npz").write_bytes(b"mine")
    cfg = ddpg.Config(hidden_sizes=(8,), learning_starts=10, max_episode_steps=20)
    link = tmp_path / "run.npz"
    link.symlink_to(theirs / "keep.npz")
    for option in ("checkpoint", "log"):
        with pytest.raises(ValueError, match="is a symbolic link"):
            ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=1, **{option: link})
    agent = ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=1)
    with pytest.raises(ValueError, match="is a symbolic link"):
        agent.save(link)
    results = tmp_path / "runs"
    results.mkdir()
    (results / ".checkpoints").symlink_to(theirs, target_is_directory=True)
    args = ["reproduce", "sound", "--seeds", "1", "--episodes", "2", "--results", str(results), "--no-progress"]
    assert main([*args, "--out", str(tmp_path / "figs")]) == 2
    assert ".checkpoints is a symbolic link" in _one_line_error(capsys)
    assert _tree(theirs) == {"keep.npz": b"mine"}
