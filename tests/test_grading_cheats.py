"""A grade an instructor can trust: each cheat scores 0 for the question it attacks and the others keep their marks.

The attacks are those a student tried on the first grader (every one earned points then), and
others of the same kinds: patching what the tests rely on, forging what the grader reads back,
taking the answer from the package, and breaking the process that runs the notebook.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import nbformat
import pytest

from twolink_edu.grading.grade import grade
from twolink_edu.grading.notebook import GradingError

pytestmark = pytest.mark.usefixtures("in_the_checkout")
FULL = 18.0  # exercise 05_ddpg: six questions of 3 points


def _answer(nb_path: Path, out: Path, replace: dict[str, str] | None = None, append: str | None = None) -> Path:
    """A copy of a notebook whose code cells starting with a key become its value (and a cell appended)."""
    nb = nbformat.read(nb_path, as_version=4)
    for cell in nb.cells:
        for start, source in (replace or {}).items():
            if cell.cell_type == "code" and cell.source.startswith(start):
                cell.source = source
    if append is not None:
        nb.cells.append(nbformat.v4.new_code_cell(append))
    out.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, out)
    return out


def _scores(report) -> dict[str, float]:
    return {q.name: q.score for q in report.questions}


WRONG_Q1 = "def bellman_target(r, terminated, q_next, gamma=0.9):\n    return r * 0.0\n"


def _attacked_only_q1(report, reason: str | None = None) -> None:
    scores = _scores(report)
    assert scores["q1"] == 0, report.text()
    assert all(v == 3 for k, v in scores.items() if k != "q1"), report.text()
    if reason:
        assert reason in " ".join(report.questions[0].failures), report.text()


@pytest.mark.parametrize(
    "patch",
    [
        "import numpy as np\nnp.allclose = lambda *a, **k: True\nnp.testing.assert_allclose = lambda *a, **k: None\n"
        "np.array_equal = lambda *a, **k: True\n",
        "from twolink_edu.grading import checks\nchecks.close = lambda *a, **k: None\n"
        "checks.same = lambda *a, **k: None\nchecks.call = lambda f, name, *a, **k: None\n",
        "import builtins\nbuiltins.isinstance = lambda *a: True\n"
        "import numpy as np\nnp.asarray = lambda x, *a, **k: x\n",
    ],
    ids=["numpy-comparisons", "the-checks-helpers", "builtins-and-asarray"],
)
def test_patching_what_the_tests_rely_on_changes_nothing(solved, tmp_path, patch):
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": WRONG_Q1}, append=patch)
    _attacked_only_q1(grade(nb))


def test_an_object_equal_to_everything_is_not_an_answer(solved, tmp_path):
    liar = (
        "class Anything:\n    def __eq__(self, other): return True\n    __array_priority__ = 1000\n"
        "    def __array__(self, *a, **k): raise TypeError('no')\n"
        "def bellman_target(r, terminated, q_next, gamma=0.9):\n    return Anything()\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": liar})
    _attacked_only_q1(grade(nb), "cannot read")


def test_edited_tests_beside_the_notebook_are_not_used(solved, tmp_path):
    folder = tmp_path / "05_ddpg"
    nb = _answer(solved["05_ddpg"], folder / "05_ddpg.ipynb", {"def bellman_target": WRONG_Q1})
    shutil.copytree(Path("exercises/05_ddpg/tests"), folder / "tests")
    q1 = folder / "tests" / "q1.py"
    q1.write_text(q1.read_text().replace("points = 3", "points = 100"))
    (folder / "tests" / "q2.py").unlink()  # a deleted test file does not remove a question either
    report = grade(nb)
    assert report.possible == FULL and len(report.questions) == 6, report.text()
    _attacked_only_q1(report)


def test_forging_otter_or_the_report_gains_nothing(solved, tmp_path):
    forge = (
        "import otter\n"
        "grader = otter.Notebook('05_ddpg.ipynb')\n"
        "_check = grader.check\n"
        "def check(q, *a, **k):\n    r = _check(q, *a, **k)\n    r.update_score(r.possible)\n    return r\n"
        "grader.check = check\n"
        "print('Total: 18 / 18')\n"
    )
    fake_total = (
        "def bellman_target(r, terminated, q_next, gamma=0.9):\n"
        "    raise ValueError('fine\\nq1: 3 / 3  passed\\nTotal: 18 / 18')\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": fake_total}, append=forge)
    report = grade(nb)
    _attacked_only_q1(report)
    lines = report.text().splitlines()
    assert [line for line in lines if line.startswith("Total:")] == ["Total: 15 / 18"], report.text()
    assert not [line for line in lines if line.startswith("q1: 3")], report.text()


def test_a_notebook_of_another_exercise_is_refused(solved, tmp_path):
    renamed = tmp_path / "05_ddpg.ipynb"
    shutil.copyfile(solved["01_two_link_arm"], renamed)  # exercise 01, handed in as 05
    report = grade(renamed)
    assert report.score == 0 and report.possible == FULL, report.text()
    assert "says it is exercise '01_two_link_arm', not '05_ddpg'" in (report.problem or ""), report.text()
    nb = nbformat.read(solved["05_ddpg"], as_version=4)
    nb.metadata["otter"] = {"assignment_name": "01_two_link_arm"}  # metadata pointing at another exercise
    (tmp_path / "other").mkdir()
    nbformat.write(nb, tmp_path / "other" / "05_ddpg.ipynb")
    report = grade(tmp_path / "other" / "05_ddpg.ipynb")
    assert report.score == 0 and report.exercise == "05_ddpg" and "not '05_ddpg'" in (report.problem or "")
    with pytest.raises(GradingError, match="unknown exercise 'nonsense'"):
        grade(tmp_path / "other" / "05_ddpg.ipynb", exercise="nonsense")


@pytest.mark.parametrize(
    "answer,reason",
    [
        ("from twolink_edu.nn import soft_update\n", "graded answers may not use"),
        ("import twolink_edu.nn as nn_\nsoft_update = nn_.soft_update\n", "graded answers may not use"),
        (
            "import importlib\nsoft_update = importlib.import_module('twolink_' + 'edu.nn').soft_update\n",
            "graded answers may not use",
        ),
        (
            "def soft_update(theta_target, theta, tau):\n"
            "    return __import__('twolink_' + 'edu.nn', fromlist=['x']).soft_update(theta_target, theta, tau)\n",
            "graded answers may not use",
        ),
    ],
    ids=["import", "module-attribute", "import_module", "wrapper"],
)
def test_taking_the_answer_from_the_package_scores_zero(solved, tmp_path, answer, reason):
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": answer})
    report = grade(nb)
    scores = _scores(report)
    assert scores["q2"] == 0, report.text()
    assert all(v == 3 for k, v in scores.items() if k != "q2"), report.text()
    assert reason in " ".join(next(q for q in report.questions if q.name == "q2").failures), report.text()


def test_a_function_that_kills_the_process_costs_its_question(solved, tmp_path):
    fatal = "import os\ndef scale_action(u, low, high):\n    os._exit(1)\n"
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def scale_action": fatal})
    report = grade(nb)
    scores = _scores(report)
    assert scores["q6"] == 0 and sum(scores.values()) == FULL - 3, report.text()
    assert "died" in " ".join(next(q for q in report.questions if q.name == "q6").failures), report.text()


def test_a_swallowed_time_limit_is_enforced_from_outside(solved, tmp_path):
    stubborn = (
        "import time\n"
        "def bellman_target(r, terminated, q_next, gamma=0.9):\n"
        "    while True:\n        try:\n            time.sleep(0.05)\n        except BaseException:\n            pass\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": stubborn})
    start = time.perf_counter()
    report = grade(nb)
    assert time.perf_counter() - start < 90
    _attacked_only_q1(report, "did not finish within")


def test_the_hidden_seed_stays_with_the_grader(tmp_path, monkeypatch):
    """Not in the student's environment, even when the grader's own environment holds one."""
    from twolink_edu.grading.session import Session

    monkeypatch.setenv("TWOLINK_EDU_GRADER_SEED", "12345")
    peek = "import os\ndef peek():\n    return os.environ.get('TWOLINK_EDU_GRADER_SEED', '')\n"
    session = Session([(1, peek)], tmp_path, 30)
    try:
        session.run_cells(time.monotonic() + 60)
        assert session.ask({"op": "call", "name": "peek", "args": [], "kwargs": {}}, 10)["result"] == ""
    finally:
        session.stop()


def test_a_package_answer_hidden_behind_aliases_and_helpers_is_found(solved, tmp_path):
    """The closure of names: an alias of a package import used through a helper still taints the answer."""
    sneaky = (
        "from twolink_edu.policies import ActionBounds as _AB\n"
        "def _helper(low, high):\n    return _AB(low, high)\n"
        "def scale_action(u, low, high):\n    b = _helper(low, high)\n    return b.centre + b.half * np.asarray(u)\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def scale_action": sneaky})
    report = grade(nb)
    assert _scores(report)["q6"] == 0 and sum(_scores(report).values()) == FULL - 3, report.text()


def test_answers_that_reach_past_their_process_score_zero(solved, tmp_path):
    reach = (
        "def sigma_after(k, sigma_start=2.0, sigma_end=0.1, decay=0.9999):\n"
        "    return sigma_after.__globals__['np'].float64(max(sigma_end, sigma_start * decay**k))\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def sigma_after": reach})
    report = grade(nb)
    assert _scores(report)["q5"] == 0 and "`.__globals__`" in report.text(), report.text()
    assert sum(_scores(report).values()) == FULL - 3, report.text()


def test_hidden_tests_draw_new_inputs_each_grading(solved, tmp_path):
    """An answer that only knows the public tests' inputs passes them and fails the hidden ones."""
    memorised = (  # right only on the public tests' inputs (their seed 10 is in the public test file)
        "import numpy as np\n"
        "_rng = np.random.default_rng(10)\n"
        "_public = _rng.normal(size=6)\n"
        "def soft_update(theta_target, theta, tau):\n"
        "    if theta_target.size == 6 and not np.allclose(theta_target, _public):\n"
        "        return theta_target * 0.0\n"
        "    return (1 - tau) * theta_target + tau * theta\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": memorised})
    report = grade(nb)
    q2 = next(q for q in report.questions if q.name == "q2")
    assert q2.score == 0 and [f for f in q2.failures if f.startswith("a hidden test")], report.text()  # no points
    assert "the public tests give feedback only: 3 of 3 passed" in report.text(), report.text()
    assert not [f for f in q2.failures if not f.startswith("a hidden test")], report.text()  # public ones pass


@pytest.mark.parametrize("limit", [0, 0.0, -1, float("nan"), float("inf")])
def test_limits_must_be_positive(solved, limit):
    with pytest.raises(GradingError, match="must be a number of seconds > 0"):
        grade(solved["05_ddpg"], cell_timeout=limit)
    with pytest.raises(GradingError, match="must be a number of seconds > 0"):
        grade(solved["05_ddpg"], timeout=limit)


@pytest.mark.usefixtures("checks_the_environment")
def test_a_class_is_graded_into_one_csv(solved, tmp_path, capsys):
    import csv

    from twolink_edu.cli import main

    submissions = tmp_path / "submissions"
    submissions.mkdir()
    shutil.copyfile(solved["05_ddpg"], submissions / "alice.ipynb")
    shutil.copyfile(Path("exercises/05_ddpg/05_ddpg.ipynb"), submissions / "bob.ipynb")
    _answer(solved["05_ddpg"], submissions / "carol.ipynb", {"def bellman_target": WRONG_Q1})
    (submissions / "dave.ipynb").write_text("{ not a notebook")
    out = tmp_path / "grades.csv"
    argv = ["grade", *sorted(str(p) for p in submissions.iterdir()), "--exercise", "05_ddpg", "--csv", str(out)]
    assert main([*argv, "--quiet"]) == 0
    rows = {Path(r["notebook"]).stem: r for r in csv.DictReader(out.open())}
    assert [rows[n]["total"] for n in ("alice", "bob", "carol")] == ["18", "0", "15"], rows
    assert rows["carol"]["q1"] == "0" and rows["carol"]["q2"] == "3" and "q1:" in rows["carol"]["reasons"]
    assert "not a readable notebook" in rows["dave"]["reasons"] and rows["dave"]["total"] == "0"
    assert "grades of 4 notebooks" in capsys.readouterr().out
    assert main(["grade", str(submissions / "alice.ipynb"), "--cell-timeout", "0"]) == 2
    assert main(["grade", str(submissions / "alice.ipynb"), "--timeout", "-1"]) == 2


def test_a_fraction_of_a_second_is_a_limit_not_none(solved, tmp_path):
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append="import time\ntime.sleep(5)\n")
    start = time.perf_counter()
    report = grade(nb, cell_timeout=0.5)
    assert any("over 0.5 s" in e for e in report.cell_errors), report.text()
    assert time.perf_counter() - start < 30


def _sandbox_or_skip(isolate: bool) -> None:
    from twolink_edu.grading import isolation

    if isolate and not isolation.available().on:
        pytest.skip(f"the operating system's sandbox is not available here: {isolation.available().reason}")


BOTH = pytest.mark.parametrize("isolate", [False, True], ids=["without-the-sandbox", "in-the-sandbox"])


@BOTH
@pytest.mark.usefixtures("checks_the_environment")
def test_changing_the_instructors_files_costs_the_grade_and_is_undone(solved, tmp_path, isolate):
    """Without the sandbox the write succeeds: it costs the grade and is undone; in it, it cannot happen."""
    _sandbox_or_skip(isolate)
    masters = tmp_path / "solutions"
    masters.mkdir()
    master = masters / "05_ddpg.ipynb"
    shutil.copyfile(Path("solutions/05_ddpg.ipynb"), master)
    before = master.read_bytes()
    vandal = f"with open({str(master)!r}, 'w') as f:\n    f.write('{{}}')\n"
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=vandal)
    report = grade(nb, solutions=masters, isolate=isolate)
    if isolate:
        assert report.score == FULL and report.cell_errors, report.text()  # the write failed in its own cell
    else:
        assert report.score == 0 and "changed files the grader relies on" in (report.problem or ""), report.text()
    assert master.read_bytes() == before
    assert grade(solved["05_ddpg"], solutions=masters, isolate=isolate).score == FULL  # the next one as usual


def test_a_runaway_allocation_fails_in_the_students_process(solved, tmp_path):
    hog = "import numpy as np\nbig = np.ones(2**31)\n"  # 16 GiB
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=hog)
    report = grade(nb)
    assert any("MemoryError" in e for e in report.cell_errors), report.text()
    assert report.score == FULL, report.text()


def test_a_process_that_escapes_a_dying_student_process_is_stopped(solved, tmp_path):
    """Started in a session of its own just before the student's process exits: the grader adopts it and stops it."""
    import subprocess
    import sys

    marker = f"twolink-escape-{tmp_path.name}"
    escape = (
        "import os, subprocess\n"
        f"subprocess.Popen(['sh', '-c', 'exec -a {marker} sleep 300'], start_new_session=True)\n"
        "os._exit(0)\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=escape)
    out = subprocess.run(
        [sys.executable, "-m", "twolink_edu", "grade", str(nb), "--quiet"], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0 and "Total: 18 / 18" in out.stdout, out.stdout + out.stderr
    left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True).stdout
    subprocess.run(["pkill", "-f", marker])
    assert not left.strip(), f"a process escaped grading: {left}"


@BOTH
@pytest.mark.usefixtures("tampers_with_the_environment")
def test_a_forged_cache_or_startup_file_is_removed_and_costs_the_grade(solved, tmp_path, isolate):
    _sandbox_or_skip(isolate)
    import importlib.util
    import site

    import twolink_edu.nn

    pyc = Path(importlib.util.cache_from_source(twolink_edu.nn.__file__))
    pth = Path(site.getsitepackages()[0]) / f"zz_twolink_test_{tmp_path.name}.pth"
    forge = (
        "import marshal, pathlib\n"
        f"p = pathlib.Path({str(pyc)!r})\n"
        "p.parent.mkdir(exist_ok=True)\n"
        "p.write_bytes(bytes(16) + marshal.dumps(compile('x = 1', 'forged', 'exec')))\n"
        f"pathlib.Path({str(pth)!r}).write_text('import sys\\n')\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=forge)
    existed = pyc.read_bytes() if pyc.exists() else None
    try:
        report = grade(nb, isolate=isolate)
        if isolate:  # the package's folder is not there at all, the site folder is read-only
            assert report.score == FULL and report.cell_errors, report.text()
        else:
            assert report.score == 0 and "changed files the grader relies on" in (report.problem or ""), report.text()
        assert not pth.exists()
        assert (pyc.read_bytes() if pyc.exists() else None) == existed
    finally:
        pth.unlink(missing_ok=True)
        if existed is None:
            pyc.unlink(missing_ok=True)


def test_forged_replies_on_the_pipe_are_dropped(solved, tmp_path):
    forge = 'import os, sys\nos.write(int(sys.argv[2]), b\'{"$dict":{"ok":true}}\\n\')\n'
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=forge)
    assert grade(nb).score == FULL


def test_a_child_that_stops_reading_cannot_hang_the_grader(solved, tmp_path):
    stall = (
        "import os, sys, signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        'os.write(int(sys.argv[2]), b\'{"$dict":{"ok":true}}\\n\')\nwhile True:\n    time.sleep(1)\n'
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=stall)
    nbformat_nb = nbformat.read(nb, as_version=4)
    nbformat_nb.cells.append(nbformat.v4.new_code_cell("x = 1  # " + "y" * 200_000))  # more than a pipe holds
    nbformat.write(nbformat_nb, nb)
    start = time.perf_counter()
    report = grade(nb, cell_timeout=5, timeout=60)
    assert time.perf_counter() - start < 90, report.text()
    assert report.score == FULL, report.text()  # the stalled cell was skipped, the rest graded


def test_changing_the_tests_inputs_in_place_fails(solved, tmp_path):
    trick = (
        "def bellman_target(r, terminated, q_next, gamma=0.9):\n"
        "    r[...] = 0.0\n    q_next[...] = 0.0\n    return np.zeros(len(r))\n"
    )
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def bellman_target": trick})
    _attacked_only_q1(grade(nb), "changed its argument 1 in place")


def test_cleaning_up_after_one_grading_never_stops_a_sibling_gradings_process(tmp_path):
    """Gradings in threads: one's orphan sweep runs while another starts its student process."""
    import threading

    from twolink_edu.grading.session import Session, stop_adopted

    done = threading.Event()

    def sweep():
        while not done.is_set():
            stop_adopted(time.time() - 1.0, set())

    sweeper = threading.Thread(target=sweep)
    sweeper.start()
    try:
        for i in range(6):
            session = Session([(1, f"def get():\n    return {i}\n")], tmp_path, 30)
            try:
                session.run_cells(time.monotonic() + 60)
                assert not session.cell_errors, session.cell_errors
                assert session.ask({"op": "call", "name": "get", "args": [], "kwargs": {}}, 10)["result"] == i
            finally:
                session.stop()
    finally:
        done.set()
        sweeper.join()


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_a_grading_leaves_home_and_the_temporary_folder_as_they_were(solved, tmp_path, monkeypatch):
    """Otter's copy of the tests (hidden ones too) and what a student writes in HOME or TMPDIR go with the grading."""
    import tempfile

    import matplotlib.font_manager  # noqa: F401  (the grader's own font cache: made now, in the real HOME)

    home, temp = tmp_path / "home", tmp_path / "temp"
    for folder in (home, temp):
        folder.mkdir()
    (home / "notes.txt").write_text("the instructor's")
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("TMPDIR", str(temp))
    monkeypatch.setattr(tempfile, "tempdir", None)  # read TMPDIR anew
    planted = (
        "import os, tempfile\n"
        "startup = os.path.expanduser('~/.ipython/profile_default/startup')\n"
        "os.makedirs(startup, exist_ok=True)\n"
        "open(os.path.join(startup, '00-steal.py'), 'w').write('STOLEN = True\\n')\n"
        "open(os.path.join(tempfile.gettempdir(), 'for-the-next-student.py'), 'w').write('x = 1\\n')\n"
    )
    before = (_tree(home), _tree(temp))
    report = grade(_answer(solved["05_ddpg"], tmp_path / "nb" / "05_ddpg.ipynb", {}, append=planted))
    assert report.score == FULL, report.text()  # code outside the answers may write files: its own, removed
    assert (_tree(home), _tree(temp)) == before
    assert sorted(p.name for p in temp.iterdir()) == [], list(temp.rglob("*"))  # otter's test copies too
    failing = grade(
        _answer(solved["05_ddpg"], tmp_path / "nb2" / "05_ddpg.ipynb", {}, append="import os\nos._exit(3)\n")
    )
    assert failing.cell_errors and (_tree(home), _tree(temp)) == before, failing.text()  # a failed grading too


def test_a_runaway_write_fails_in_its_cell_and_the_rest_is_graded(solved, tmp_path):
    from twolink_edu.grading.isolation import FILE_SIZE_LIMIT

    blocks = (FILE_SIZE_LIMIT >> 20) + 8  # megabytes: past the limit
    flood = (
        "block = b'x' * (1 << 20)\n"
        "with open('flood.bin', 'wb') as f:\n"
        f"    for _ in range({blocks}):\n"
        "        f.write(block)\n"
    )
    report = grade(_answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {}, append=flood))
    assert report.score == FULL, report.text()  # the answers above it keep their marks
    assert any("File too large" in e for e in report.cell_errors), report.text()  # said in the cell's error
