"""The graded exercises: exercises/ is current, solutions score full marks, unmodified exercises zero,
and broken submissions get a clear per-question report without hanging the grader or touching the file."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import numpy as np
import psutil
import pytest

from twolink_edu.grading import assign, checks
from twolink_edu.grading.grade import grade
from twolink_edu.grading.notebook import GradingError
from twolink_edu.grading.wire import TEST_LIMIT, one_line

ROOT = Path(__file__).resolve().parents[1]  # the course checkout: solutions/ and exercises/
SOLUTIONS_DIR, EXERCISES_DIR = ROOT / "solutions", ROOT / "exercises"
MASTERS = assign.masters(SOLUTIONS_DIR)


@pytest.fixture(autouse=True)
def _in_the_checkout(in_the_checkout):
    """Every test here runs from the course checkout."""


def _grade_all(paths: list[Path], **kw):
    with ThreadPoolExecutor(2) as pool:  # each grading is a child process with its own kernel
        return list(pool.map(lambda p: grade(p, **kw), paths))


def test_exercise_set_is_big_enough():
    counts = {m.stem: len(list((EXERCISES_DIR / m.stem / "tests").glob("q*.py"))) for m in MASTERS}
    chapters = {name[:2] for name in counts}
    assert {f"{i:02d}" for i in range(1, 10)} <= chapters, f"chapters without exercises: {counts}"
    assert sum(counts.values()) >= 25, counts


def test_exercises_are_up_to_date():
    problems = assign.stale(SOLUTIONS_DIR, EXERCISES_DIR)
    assert not problems, "exercises/ is stale, run `twolink-edu exercises`:\n" + "\n".join(problems)


def test_solutions_score_full_marks(solved):
    for report in _grade_all([solved[n] for n in sorted(solved)]):
        assert not report.cell_errors and not report.problem, report.text()
        assert report.possible > 0 and report.score == report.possible, report.text()


def test_unmodified_exercises_score_zero():
    paths = [EXERCISES_DIR / m.stem / m.name for m in MASTERS]
    for report in _grade_all(paths):
        assert not report.cell_errors and not report.problem, report.text()  # they run without errors
        assert report.questions and all(q.score == 0 for q in report.questions), report.text()
        for q in report.questions:  # one line says the question is not attempted, not a line per test
            assert q.lines() == [q.lines()[0]] and q.lines()[0].startswith("    | not attempted: `"), report.text()
        assert all("not written yet" in " ".join(q.failures) for q in report.questions), report.text()


# --- broken submissions ------------------------------------------------------------------
def _edit(nb_path: Path, out: Path, replace: dict[str, str]) -> Path:
    """A copy of ``nb_path`` whose code cells starting with a key are replaced by its value."""
    nb = nbformat.read(nb_path, as_version=4)
    for cell in nb.cells:
        for start, source in replace.items():
            if cell.cell_type == "code" and cell.source.startswith(start):
                cell.source = source
    nbformat.write(nb, out)
    return out


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_broken_submission_gets_a_report_per_question(solved, tmp_path):
    """Syntax error, exception, endless loop, renamed function; the fifth question still passes."""
    nb = _edit(
        solved["02_reaching_mdp"],
        tmp_path / "02_reaching_mdp.ipynb",
        {
            "def distance_reward": "def distance_reward(p_tip, g)\n    return 0.0\n",  # syntax error
            "def is_inside": "def is_inside(p_tip, g, size=20.0):\n    return p_tip[7] > 0\n",  # IndexError
            "def step_reward": "def step_reward(d, inside, success):\n    while True:\n        pass\n",
            "def episode_end": "def end_of_episode(inside, hold_steps=50, max_steps=300):\n    return 1, True, False\n",
        },
    )
    before = _digest(nb)
    start = time.perf_counter()
    report = grade(nb, tests_dir=EXERCISES_DIR / "02_reaching_mdp" / "tests")
    took = time.perf_counter() - start
    assert _digest(nb) == before, "the grader changed the student's notebook"
    by_name = {q.name: q for q in report.questions}
    assert [q.score for q in report.questions] == [0, 0, 0, 0], report.text()
    text = report.text()
    assert "SyntaxError" in text  # listed as a cell error
    assert "`distance_reward` is not defined" in " ".join(by_name["q1"].failures)
    assert "IndexError" in " ".join(by_name["q2"].failures)
    assert "did not finish within" in " ".join(by_name["q3"].failures)
    assert "`episode_end` is not defined" in " ".join(by_name["q4"].failures)
    assert took < 4 * checks.TIME_LIMIT + 60, f"grading took {took:.0f} s"


def test_wrong_shapes_are_named(solved, tmp_path):
    nb = _edit(
        solved["01_two_link_arm"],
        tmp_path / "01_two_link_arm.ipynb",
        {"def tip_position": "def tip_position(q1, q2, l1=100.0, l2=100.0):\n    return np.zeros((1, 2))\n"},
    )
    report = grade(nb)  # the tests are found from the notebook's assignment name
    q2 = next(q for q in report.questions if q.name == "q2")
    assert q2.score == 0 and "has shape (1, 2), expected (2,)" in " ".join(q2.failures), report.text()
    assert all(q.score == q.possible for q in report.questions if q.name != "q2"), report.text()


def test_endless_top_level_loop_is_interrupted(solved, tmp_path):
    nb = _edit(
        solved["03_physical_arm"],
        tmp_path / "03_physical_arm.ipynb",
        {"import numpy": "import numpy as np\nwhile True:\n    pass\n"},
    )
    report = grade(nb, cell_timeout=5)
    assert any("ran too long" in e and "interrupted" in e for e in report.cell_errors), report.text()
    assert report.questions and report.score == report.possible, report.text()  # the cells after it ran on


def _with_extra_cell(nb_path: Path, out: Path, source: str, after: str) -> Path:
    """A copy of ``nb_path`` with a code cell ``source`` inserted after the code cell that starts with ``after``."""
    nb = nbformat.read(nb_path, as_version=4)
    k = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code" and c.source.startswith(after))
    nb.cells.insert(k + 1, nbformat.v4.new_code_cell(source))
    nbformat.write(nb, out)
    return out


def _scores(report) -> dict[str, float]:
    return {q.name: q.score for q in report.questions}


def test_a_cell_that_ignores_interrupts_costs_only_its_own_work(solved, tmp_path, own_gradings):
    stubborn = (
        "import time\nwhile True:\n    try:\n        time.sleep(0.1)\n    except KeyboardInterrupt:\n        pass\n"
    )
    nb = _with_extra_cell(solved["03_physical_arm"], tmp_path / "03_physical_arm.ipynb", stubborn, "import numpy")
    start = time.perf_counter()
    report = grade(nb, cell_timeout=3, timeout=120)
    assert time.perf_counter() - start < 60
    assert any("ignored the interrupt; skipped" in e for e in report.cell_errors), report.text()
    assert report.score == report.possible, report.text()  # the other cells ran again in a new process
    assert not _grading_processes(own_gradings), f"grading processes left: {_grading_processes(own_gradings)}"


def test_the_total_limit_stops_the_grading(solved, tmp_path, own_gradings):
    stubborn = (
        "import time\nwhile True:\n    try:\n        time.sleep(0.1)\n    except KeyboardInterrupt:\n        pass\n"
    )
    nb = _with_extra_cell(solved["03_physical_arm"], tmp_path / "03_physical_arm.ipynb", stubborn, "import numpy")
    report = grade(nb, cell_timeout=60, timeout=8)
    assert report.problem and "longer than 8 s" in report.problem, report.text()
    assert report.questions and all(q.score == 0 for q in report.questions), report.text()
    assert not _grading_processes(own_gradings), f"grading processes left: {_grading_processes(own_gradings)}"


@pytest.fixture
def own_gradings(tmp_path, monkeypatch) -> Path:
    """The folder this test's gradings work in: leftovers are looked for there only, not in another grading's on the
    machine (another test's, another user's)."""
    where = tmp_path / "gradings"
    where.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(where))
    return where


def _grading_processes(where: Path) -> list[str]:
    """Processes running in a grading folder under ``where`` (the child, its kernel, what they started), any parent."""
    found = []
    for p in psutil.process_iter(["pid", "cwd", "cmdline"]):
        cwd = p.info["cwd"] or ""
        if cwd.startswith(str(where)) and "twolink-grade-" in cwd and p.info["pid"] != psutil.Process().pid:
            found.append(f"{p.info['pid']}: {' '.join(p.info['cmdline'] or [])[:80]}")
    return found


def test_a_child_that_detaches_itself_is_stopped_with_the_grading(solved, tmp_path, own_gradings):
    """A process the student's code starts in a new session, whose parent then exits, is still stopped."""
    marker = f"twolink-detached-{tmp_path.name}"
    detach = (
        "import subprocess\n"
        f"subprocess.Popen(['setsid', 'sh', '-c', 'exec -a {marker} sleep 600 & exit'], start_new_session=True)\n"
    )
    nb = _with_extra_cell(solved["03_physical_arm"], tmp_path / "03_physical_arm.ipynb", detach, "import numpy")
    report = grade(nb, timeout=120)
    assert report.score == report.possible, report.text()
    left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True).stdout
    assert not left.strip(), f"a detached child of the student's code survived grading: {left}"
    assert not _grading_processes(own_gradings), _grading_processes(own_gradings)


def test_a_dying_kernel_costs_only_the_cell_that_killed_it(solved, tmp_path):
    nb = _with_extra_cell(
        solved["09_parameter_noise"], tmp_path / "09_parameter_noise.ipynb", "import os\nos._exit(3)\n", "import numpy"
    )
    report = grade(nb, timeout=120)
    assert any("stopped the student's process" in e and "code 3" in e for e in report.cell_errors), report.text()
    assert report.score == report.possible, report.text()


def test_unreadable_notebooks_get_a_clear_error(tmp_path):
    bad = tmp_path / "01_two_link_arm.ipynb"
    bad.write_text('{"cells": [')
    with pytest.raises(GradingError, match="not a readable notebook"):
        grade(bad)
    with pytest.raises(GradingError, match="no such file"):
        grade(tmp_path / "missing.ipynb")
    stray = tmp_path / "stray.ipynb"
    nbformat.write(nbformat.v4.new_notebook(), stray)
    with pytest.raises(GradingError, match="unknown exercise 'stray'"):
        grade(stray)


def test_grade_command_line(tmp_path):
    src = EXERCISES_DIR / "01_two_link_arm" / "01_two_link_arm.ipynb"
    copy = tmp_path / src.name
    shutil.copyfile(src, copy)
    out = subprocess.run(
        [sys.executable, "-m", "twolink_edu.cli", "grade", str(copy), "--quiet"], capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert "q1: 0 /" in out.stdout and "Total: 0 /" in out.stdout
    missing = subprocess.run(
        [sys.executable, "-m", "twolink_edu.cli", "grade", str(tmp_path / "nope.ipynb")], capture_output=True, text=True
    )
    assert missing.returncode == 2 and "nope.ipynb: no such file" in missing.stderr


# --- the checks the exercise tests use (no kernel) ------------------------------------------
FLIPPED_JACOBIAN = """def jacobian(q1, q2, q3, l2=100.0, l3=100.0):
    R = l2 * np.cos(q2) + l3 * np.cos(q2 + q3)
    dR2, dR3 = -l2 * np.sin(q2) - l3 * np.sin(q2 + q3), -l3 * np.sin(q2 + q3)
    c1, s1 = np.cos(q1), np.sin(q1)
    return np.array([[-s1 * R, c1 * dR2, c1 * dR3], [c1 * R, s1 * dR2, s1 * dR3],
                     [0.0, l2 * np.cos(q2) + l3 * np.cos(q2 + q3), -l3 * np.cos(q2 + q3)]])
"""


def test_a_wrong_entry_of_a_matrix_answer_reads_whole_in_the_report(tmp_path):
    """The command line's report shows the entry that is wrong and the student's whole matrix, with plain numbers."""
    course = tmp_path / "11_three_dimensions"
    shutil.copytree(EXERCISES_DIR / "11_three_dimensions", course)
    path = course / "11_three_dimensions.ipynb"
    nb = nbformat.read(path, as_version=4)
    (cell,) = [c for c in nb.cells if c.cell_type == "code" and c.source.startswith("def jacobian(")]
    cell.source = FLIPPED_JACOBIAN
    nbformat.write(nb, path)
    text = grade(path).text()
    (line,) = [line for line in text.splitlines() if "against central differences" in line]
    assert "is wrong at index (2, 2)" in line and line.rstrip().endswith("]]"), line  # the got array, whole
    assert "np.float64" not in text, text


def test_checks_messages():
    with pytest.raises(AssertionError, match="`f` is not defined"):
        checks.call(None, "f")
    with pytest.raises(AssertionError, match="should be a function, but it is a int"):
        checks.call(3, "f")
    with pytest.raises(AssertionError, match=r"f\(1\) raised ZeroDivisionError"):
        checks.call(lambda x: x / 0, "f", 1)
    with pytest.raises(AssertionError, match="not written yet"):
        checks.call(lambda: ..., "f")
    with pytest.raises(AssertionError, match=r"has shape \(1, 2\), expected \(2,\)"):
        checks.close([[1.0, 2.0]], [1.0, 2.0], "x")
    with pytest.raises(AssertionError, match="holds NaN"):
        checks.close([np.nan], [1.0], "x")
    with pytest.raises(AssertionError, match="at index \\(1,\\) \\(1 of 2 entries are wrong; largest error 0.5\\)"):
        checks.close([1.0, 2.5], [1.0, 2.0], "x")
    wrong = np.eye(6)
    wrong[4, 2] = 0.5
    with pytest.raises(AssertionError) as failed:
        checks.close(wrong, np.eye(6), "J")
    where = "at index (4, 2) (1 of 36 entries are wrong; largest error 0.5)"
    assert where in one_line(failed.value)  # kept where a report cuts a long line
    with pytest.raises(AssertionError, match=r"^det is wrong \(largest error 1\): expected"):
        checks.close(2.0, 1.0, "det")  # a single number: no index to name
    wrong3 = np.full((3, 3), -97.15234567)
    with pytest.raises(AssertionError) as failed:
        checks.close(wrong3, np.zeros((3, 3)), "jacobian(-2.603, -1.654, 1.893) against central differences")
    assert str(failed.value).endswith("]]") and len(str(failed.value)) <= TEST_LIMIT  # a report shows it whole
    with pytest.raises(AssertionError, match=r"f\(0\.5, n=3\) raised"):
        checks.call(lambda x, n: 1 / 0, "f", np.float64(0.5), n=np.int64(3))  # NumPy scalars shown as numbers
    checks.close([np.nan, 1.0], [np.nan, 1.0], "x")  # an expected NaN ("never") is matched
    with pytest.raises(AssertionError, match="should be True or False"):
        checks.same(1, True, "b")
    checks.same(np.bool_(True), True, "b")
    checks.same(3.0, 3, "n")
    with pytest.raises(AssertionError, match="should raise ValueError, but returned 1"):
        checks.raises(ValueError, lambda: 1, "f")
    with pytest.raises(AssertionError, match="not written yet"):
        checks.raises(ValueError, lambda: None, "f")
    checks.raises(ValueError, lambda: int("x"), "f")


def test_time_limit_stops_an_endless_call():
    start = time.perf_counter()
    with pytest.raises(checks.TimeLimitExceeded, match="did not finish within 0.2 s"):
        checks.call(lambda: [None for _ in iter(int, 1)], "f", seconds=0.2)
    assert time.perf_counter() - start < 2


def test_building_exercises_keeps_someones_work(tmp_path):
    solutions, exercises = tmp_path / "solutions", tmp_path / "exercises"
    solutions.mkdir()
    shutil.copyfile(MASTERS[0], solutions / MASTERS[0].name)
    (made,) = assign.build(solutions, exercises)
    assert not assign.stale(solutions, exercises)
    nb = nbformat.read(made, as_version=4)
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", text="a student's run")]
    nbformat.write(nb, made)
    before = _digest(made)
    with pytest.raises(ValueError, match="someone's work"):
        assign.build(solutions, exercises)
    assert _digest(made) == before
    assign.build(solutions, exercises, force=True)  # fresh files; the student's run kept beside them
    assert _digest(made.with_name(made.stem + ".mine.ipynb")) == before
    assert assign.stale(solutions, exercises) == [f"exercises/{made.parent.name}/{made.stem}.mine.ipynb is not made "
                                                  "from any master"]  # fmt: skip


def test_points_come_from_the_hidden_tests_and_the_report_says_how():
    from types import SimpleNamespace

    from twolink_edu.grading.grade import question_score
    from twolink_edu.grading.notebook import Question
    from twolink_edu.grading.report import QuestionResult, TestOutcome

    cases = [SimpleNamespace(points=0.75, hidden=h) for h in (False, False, True, True)]
    q = Question("q1", cases, 3.0, False, ["f"])
    public = [TestOutcome("test_a", True, False), TestOutcome("test_b", True, False)]
    outcome = [*public, TestOutcome("hidden test 1", True, True), TestOutcome("hidden test 2", False, True, "wrong")]
    assert question_score(q, outcome) == (1.5, "hidden")  # one of two hidden tests: half the points
    table = [*public, TestOutcome("hidden test 1", False, True, "x"), TestOutcome("hidden test 2", False, True, "x")]
    assert question_score(q, table) == (0.0, "hidden")  # every public test passed: still no points
    assert question_score(Question("q1", cases, 3.0, True, ["f"]), outcome) == (0.0, "hidden")  # all or nothing
    practice = Question("q1", cases[:2], 3.0, False, ["f"])  # no hidden tests: the public ones score
    assert question_score(practice, outcome[:2]) == (3.0, "public")
    lines = QuestionResult("q1", 1.5, 3.0, ["a hidden test: wrong"], outcome, "hidden").lines()
    assert lines[0] == ("    points from the hidden tests (inputs drawn for this grading): 1 of 2 passed; the public "
                        "tests give feedback only: 2 of 2 passed")  # fmt: skip
    assert lines[1:] == ["    passed  test_a", "    passed  test_b", "    passed  hidden test 1",
                         "    FAILED  hidden test 2: wrong"]  # fmt: skip
