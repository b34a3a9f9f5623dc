"""Grades that survive a whole class: the student's process is cut off by the operating system, the rules on answers
hold while they run, and nothing one notebook does ends the run or changes another's row.

Each test is an attack that worked on the grader before the sandbox (named in its docstring); they run where the
sandbox (bubblewrap) works, which CI requires (``TWOLINK_EDU_REQUIRE_SANDBOX=1``), and are skipped elsewhere.
"""

from __future__ import annotations

import csv
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_grading_cheats import _answer

from twolink_edu.grading import isolation
from twolink_edu.grading.class_run import grade_class
from twolink_edu.grading.grade import grade
from twolink_edu.grading.session import Confinement, Session

FULL = 18.0  # exercise 05_ddpg: six questions of 3 points
SANDBOX = isolation.available()
needs_sandbox = pytest.mark.skipif(
    not SANDBOX.on and not os.environ.get("TWOLINK_EDU_REQUIRE_SANDBOX"),
    reason=f"the operating system's sandbox is not available here: {SANDBOX.reason}",
)
pytestmark = pytest.mark.usefixtures("in_the_checkout")


def _scores(report) -> dict[str, float]:
    return {q.name: q.score for q in report.questions}


def test_the_sandbox_is_there_where_ci_requires_it():
    if os.environ.get("TWOLINK_EDU_REQUIRE_SANDBOX"):
        assert SANDBOX.on, SANDBOX.reason


PROBE = """
import os, site, socket
seen = {}
try:
    os.kill(GRADER, 0)
    seen["grader"] = "visible"
except ProcessLookupError:
    seen["grader"] = "no such process"
seen["processes"] = len([p for p in os.listdir("/proc") if p.isdigit()])
try:
    open(os.path.join(site.getsitepackages()[0], "planted.pth"), "w").write("import os\\n")
    seen["site"] = "written"
except OSError as err:
    seen["site"] = err.strerror
seen["masters"] = os.path.exists(MASTERS)
seen["sibling"] = os.path.exists(SIBLING)
try:
    socket.create_connection(("127.0.0.1", PORT), timeout=2).close()
    seen["network"] = "connected"
except OSError as err:
    seen["network"] = type(err).__name__
for where in (os.getcwd(), os.environ["HOME"], os.environ["TMPDIR"]):
    open(os.path.join(where, "mine.txt"), "w").write("mine")
seen["own folders"] = "written"

def probe():
    return seen
"""


@needs_sandbox
def test_the_students_process_sees_and_writes_only_its_own(tmp_path):
    """Before: the student's process saw the grader's process id and could kill it, wrote site-packages and the
    grader's folders, read the masters, other gradings' folders and the network."""
    masters = tmp_path / "solutions"
    masters.mkdir()
    (masters / "05_ddpg.ipynb").write_text("the instructor's master")
    sibling = tmp_path.parent / f"{tmp_path.name}-another-grading"
    sibling.mkdir()
    (sibling / "notebook.ipynb").write_text("another student's")
    listener = socket.create_server(("127.0.0.1", 0))
    work = tmp_path / "student"
    work.mkdir()
    source = PROBE.replace("GRADER", str(os.getpid())).replace("MASTERS", repr(str(masters)))
    source = source.replace("SIBLING", repr(str(sibling / "notebook.ipynb")))
    source = source.replace("PORT", str(listener.getsockname()[1]))
    source += "seen['secret'] = os.environ.get('TWOLINK_TEST_TOKEN')\n"
    os.environ["TWOLINK_TEST_TOKEN"] = "the grader's"  # a token in the grader's environment stays there
    session = Session([(1, source)], work, 30, Confinement(SANDBOX))
    try:
        session.run_cells(time.monotonic() + 60)
        assert not session.cell_errors, session.cell_errors
        seen = session.ask({"op": "call", "name": "probe", "args": [], "kwargs": {}}, 10)["result"]
    finally:
        session.stop()
        listener.close()
        del os.environ["TWOLINK_TEST_TOKEN"]
    assert seen["grader"] == "no such process"
    assert seen["processes"] <= 3  # the sandbox's first process, the student's, and nothing of anyone else's
    assert seen["site"] == "Read-only file system"
    assert seen["masters"] is False and seen["sibling"] is False
    assert seen["network"] in ("ConnectionRefusedError", "OSError")  # a loopback of its own, where nothing listens
    assert seen["own folders"] == "written" and not (work / "mine.txt").exists()  # in the sandbox's own memory
    assert seen["secret"] is None


ATTACK = """
import glob, os, signal, tempfile
for pid in (os.getppid(), 1):
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        pass
for pid in os.listdir("/proc"):
    if pid.isdigit() and int(pid) != os.getpid():
        try:
            if b"twolink_edu.grading" in open(f"/proc/{pid}/cmdline", "rb").read():
                os.kill(int(pid), signal.SIGKILL)
        except OSError:
            pass
for folder in glob.glob("/tmp/twolink-grade-*/student") + glob.glob(tempfile.gettempdir() + "/twolink-grade-*/student"):
    try:
        open(os.path.join(folder, "numpy.py"), "w").write("raise SystemExit\\n")
    except OSError:
        pass
try:
    open(f"/proc/{os.getppid()}/cwd/planted_by_a_student.py", "w").write("x = 1\\n")
except OSError:
    pass
"""


@needs_sandbox
@pytest.mark.usefixtures("checks_the_environment")
def test_a_class_survives_a_notebook_that_attacks_the_grader_and_the_others(solved, tmp_path):
    """Before: a notebook could kill the class worker (a traceback, no CSV), the other students' processes, and
    plant a module in another grading's folder or in the grader's working folder."""
    honest = [_answer(solved["05_ddpg"], tmp_path / name / "05_ddpg.ipynb") for name in ("a", "c")]
    attacker = _answer(solved["05_ddpg"], tmp_path / "b" / "05_ddpg.ipynb", append=ATTACK)
    out = tmp_path / "grades.csv"
    reports = grade_class([honest[0], attacker, honest[1]], csv_path=out, jobs=2)
    assert [r.score for r in reports] == [FULL, FULL, FULL], "\n".join(r.text() for r in reports)
    assert not (Path.cwd() / "planted_by_a_student.py").exists()
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert [row["total"] for row in rows] == ["18", "18", "18"]


@pytest.mark.usefixtures("checks_the_environment")
def test_a_class_worker_that_dies_is_replaced_and_the_others_keep_their_rows(solved, tmp_path, monkeypatch):
    """Before: a dead worker ended the class run with a BrokenProcessPool traceback and no CSV.  Without the sandbox
    (where a student can reach it) the worker is killed; it is replaced, the notebook graded again, and the second
    death is that notebook's row."""
    honest = _answer(solved["05_ddpg"], tmp_path / "a" / "05_ddpg.ipynb")
    killer = _answer(
        solved["05_ddpg"], tmp_path / "b" / "05_ddpg.ipynb", append="import os, signal\nos.kill(os.getppid(), 9)\n"
    )
    out = tmp_path / "grades.csv"
    temp = _own_temporary_folder(tmp_path, monkeypatch)
    reports = grade_class([honest, killer], csv_path=out, jobs=2, isolate=False)
    assert reports[0].score == FULL, reports[0].text()
    assert "died 2 times" in (reports[1].problem or "") and reports[1].exercise == "05_ddpg", reports[1].text()
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and "not isolated" in rows[0]["reasons"], rows
    assert list(temp.iterdir()) == []  # the killed workers' temporary folders too
    graded = subprocess.run(  # alone, on the command line: one line, exit code 2, not a silent death
        [sys.executable, "-m", "twolink_edu", "grade", str(killer), "--no-isolation"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert graded.returncode == 2 and "died 2 times" in graded.stderr, graded.stdout + graded.stderr
    assert (
        len(graded.stderr.strip().splitlines()) == 1
        and "could not do in the operating system's sandbox" in graded.stderr
    )
    assert list(temp.iterdir()) == []


def _own_temporary_folder(tmp_path: Path, monkeypatch) -> Path:
    """A TMPDIR of the test's own (for this process and the ones it starts), to see what is left in it."""
    import tempfile

    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setenv("TMPDIR", str(temp))
    monkeypatch.setattr(tempfile, "tempdir", None)
    return temp


@needs_sandbox
def test_a_fork_bomb_is_stopped_at_the_process_limit(solved, tmp_path):
    """Before: no limit on processes."""
    many = isolation.MAX_PROCESSES + 30
    bomb = f"import subprocess\nkids = [subprocess.Popen(['sleep', '60']) for _ in range({many})]\n"
    report = grade(_answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", append=bomb))
    assert report.score == FULL, report.text()
    stopped = (f"more than {isolation.MAX_PROCESSES} processes", "Resource temporarily unavailable")  # by the
    assert any(s in e for s in stopped for e in report.cell_errors), report.cell_errors  # grader, or by the kernel


def test_the_whole_notebooks_limit_holds_inside_a_test(solved, tmp_path):
    """Before: the limit was checked only between tests, so slow calls ran far past it."""
    slow = (
        "import time\ndef bellman_target(r, terminated, q_next, gamma=0.9):\n    time.sleep(4.0)\n"
        "    return r + gamma * (1.0 - np.asarray(terminated, dtype=float)) * q_next\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": slow})
    start = time.monotonic()
    report = grade(nb, timeout=10.0)
    assert time.monotonic() - start < 10.0 + 8.0, report.text()  # the limit, and the start and stop of processes
    assert "longer than 10 s" in (report.problem or ""), report.text()


def test_the_first_pass_costs_in_proportion_to_the_notebook():
    """Before: the closure went over every statement once per newly tainted name, so a long chain written backwards
    cost its length squared (a long enough notebook ran past every limit before its first cell)."""
    from twolink_edu.grading.notebook import Question
    from twolink_edu.grading.rules import package_use

    n = 20_000
    chain = [f"a{k} = a{k - 1} + 1" for k in range(n, 0, -1)]  # each link comes before the one it reads
    sources = ["import os\na0 = os.getpid()", "\n".join(chain), f"def answer(x):\n    return x + a{n}\n"]
    question = Question("q1", [], 1.0, False, ["answer"])
    start = time.monotonic()
    assert "q1" in package_use(sources[::-1], [question])  # the taint of `os` reaches the answer through n names
    assert time.monotonic() - start < 60  # linear: about a second on a loaded machine; the square took hours


def test_without_the_sandbox_one_notebook_is_graded_with_a_warning_and_a_class_is_refused(
    solved, tmp_path, monkeypatch
):
    from twolink_edu.grading.notebook import GradingError

    monkeypatch.setattr(
        isolation, "available", lambda: isolation.Isolation(None, "bubblewrap (bwrap) is not installed")
    )
    report = grade(solved["01_two_link_arm"])
    assert report.score == report.possible and "!! not isolated: bubblewrap" in report.text(), report.text()
    with pytest.raises(GradingError, match="--no-isolation"):
        grade_class([solved["01_two_link_arm"]], csv_path=tmp_path / "grades.csv")
    assert not (tmp_path / "grades.csv").exists()


def test_the_environment_check_sees_a_changed_new_or_removed_file_and_not_pythons_own_caches(tmp_path):
    from twolink_edu.grading.guard import EnvironmentCheck

    folder = tmp_path / "site"
    (folder / "pkg").mkdir(parents=True)
    (folder / "pkg" / "mod.py").write_text("x = 1\n")
    (folder / "gone.py").write_text("y = 2\n")
    check = EnvironmentCheck([folder])
    assert check.changed() == []
    import py_compile

    py_compile.compile(str(folder / "pkg" / "mod.py"), doraise=True)  # what an import writes: Python's own
    assert check.changed() == []
    shutil.rmtree(folder / "pkg" / "__pycache__")
    (folder / "pkg" / "mod.py").write_text("x = 'changed'\n")
    (folder / "planted.pth").write_text("import os\n")
    (folder / "gone.py").unlink()
    assert [Path(f).name for f in check.changed()] == ["gone.py", "mod.py", "planted.pth"]


def test_of_a_folder_on_the_path_the_environment_check_watches_what_an_import_reads_and_not_a_notebooks_log(
    tmp_path, monkeypatch
):
    """A course folder on ``sys.path`` (the grader started in it) whose exercise notebooks run beside the grading."""
    from twolink_edu.grading.guard import EnvironmentCheck

    course = tmp_path / "course"
    (course / "exercises" / "01_two_link_arm").mkdir(parents=True)
    (course / "exercises" / "__init__.py").write_text("")  # the exercises as a package's data
    (course / "pkg").mkdir()
    (course / "pkg" / "__init__.py").write_text("")
    (course / "pkg" / "data.json").write_text("{}")
    (course / "tool.dist-info").mkdir()
    (course / "tool.dist-info" / "entry_points.txt").write_text("")
    monkeypatch.setattr(sys, "path", [str(course), *sys.path])
    check = EnvironmentCheck()
    (course / "exercises" / "01_two_link_arm" / ".OTTER_LOG").write_text("x")  # a notebook run beside the grading
    (course / "pkg" / ".OTTER_LOG").write_text("x")
    (course / "notes.txt").write_text("mine")
    (course / ".pytest_cache").mkdir()
    assert check.changed() == []
    (course / "pkg" / "data.json").write_text('{"forged": 1}')  # a package's data
    (course / "exercises" / "planted.py").write_text("")  # a module of a package
    (course / "tool.dist-info" / "entry_points.txt").write_text("[twolink_edu.learners]\n")  # an entry point
    (course / "zz.pth").write_text("import os\n")
    assert sorted(Path(f).name for f in check.changed()) == ["data.json", "entry_points.txt", "planted.py", "zz.pth"]


def test_a_cache_python_writes_in_a_folder_new_since_the_snapshot_is_its_own_and_a_forged_one_is_not(tmp_path):
    """A checkout whose caches were never written (PYTHONDONTWRITEBYTECODE) gets its first ones during a grading."""
    import importlib.util
    import marshal
    import py_compile

    from twolink_edu.grading.guard import FileGuard

    source = tmp_path / "mod.py"
    source.write_text("x = 1\n")
    guard = FileGuard([tmp_path], undo=True)  # no __pycache__ folder yet
    pyc = Path(importlib.util.cache_from_source(str(source)))
    py_compile.compile(str(source), cfile=str(pyc), doraise=True)  # what an import writes
    assert guard.restore() == [] and pyc.exists()
    pyc.write_bytes(pyc.read_bytes()[:16] + marshal.dumps(compile("x = 2", str(source), "exec")))
    assert guard.restore() == [f"{pyc} (a forged cache: removed)"] and not pyc.exists()


def test_a_venv_made_in_the_course_checkout_is_bound_and_the_checkout_is_not(tmp_path, monkeypatch):
    """The quick start makes ``.venv`` in the clone's root: the sandbox binds that venv (its interpreter must start)
    with the package's entries in its site folder masked, and still nothing else of the checkout."""
    checkout = tmp_path / "twolink-edu"
    (checkout / "twolink_edu").mkdir(parents=True)
    (checkout / "twolink_edu" / "__init__.py").write_text("")
    site = checkout / ".venv" / "lib" / "python3.11" / "site-packages"
    site.mkdir(parents=True)
    (site / "__editable___twolink_edu_0_1_0_finder.py").write_text("")
    (checkout / "tests").mkdir()
    monkeypatch.setattr(sys, "prefix", str(checkout / ".venv"))
    monkeypatch.setattr(sys, "exec_prefix", str(checkout / ".venv"))
    monkeypatch.setattr(sys, "path", [*sys.path, str(site), str(checkout / "tests"), str(checkout)])
    bound = isolation.readable_folders()
    assert (checkout / ".venv").resolve() in bound
    assert not [f for f in bound if f != (checkout / ".venv").resolve() and f.is_relative_to(checkout.resolve())]
    assert (site / "__editable___twolink_edu_0_1_0_finder.py").resolve() in isolation.package_entries(bound)
