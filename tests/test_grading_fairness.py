"""Fair to honest answers: a busy machine costs no points, a notebook's time limit keeps what was graded, the grader's
own failures are never a student's reason, and the report says enough to act on and nothing forged.

Each test is a case that cost an honest student before (its docstring says how).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_grading_cheats import _answer

from twolink_edu.grading import checks
from twolink_edu.grading.grade import grade

pytestmark = pytest.mark.usefixtures("in_the_checkout")
FULL = 18.0  # exercise 05_ddpg: six questions of 3 points


def test_a_busy_machine_costs_no_points(solved, tmp_path):
    """Before: on a loaded machine an honest call passed its 5 s wall-clock limit and cost a point."""
    import os
    import shutil

    slow = (
        "import time\n"
        "_calls = []\n"
        "def soft_update(theta_target, theta, tau):\n"
        "    if not _calls:\n"  # the first call is slow: 2.5 s of CPU time, within the 5 s limit
        "        t = time.process_time()\n"
        "        while time.process_time() - t < 0.5 * 5:\n"
        "            pass\n"
        "    _calls.append(1)\n"
        "    return (1 - tau) * theta_target + tau * theta\n"
    )
    assert checks.TIME_LIMIT == 5
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": slow})
    tests = tmp_path / "tests"
    tests.mkdir()
    shutil.copyfile(Path("exercises/05_ddpg/tests/q2.py"), tests / "q2.py")  # that question alone
    busy = 3 * (os.cpu_count() or 1)  # three times as many busy processes as the machine has cores
    hogs = [  # each in a session of its own, as other users' work is (the scheduler shares by session)
        subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True) for _ in range(busy)
    ]
    try:
        report = grade(nb, tests_dir=tests)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    assert report.score == report.possible > 0, report.text()


def test_a_call_that_never_ends_still_fails_at_its_limit(solved, tmp_path):
    sleeper = "import time\ndef soft_update(theta_target, theta, tau):\n    while True:\n        time.sleep(0.05)\n"
    start = time.monotonic()
    report = grade(_answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def soft_update": sleeper}))
    q2 = next(q for q in report.questions if q.name == "q2")
    assert q2.score == 0 and "did not finish within 5 s" in " ".join(q2.failures), report.text()
    assert report.score == FULL - 3 and time.monotonic() - start < 120, report.text()


def test_a_notebooks_time_limit_keeps_the_points_of_the_questions_graded(solved, tmp_path):
    """Before: a notebook whose time ran out scored 0 on every question, those already graded included."""
    stuck = "import time\ndef critic_loss_grad(*args, **kwargs):\n    while True:\n        time.sleep(0.05)\n"
    nb = _answer(solved["05_ddpg"], tmp_path / "05_ddpg.ipynb", {"def critic_loss_grad": stuck})
    report = grade(nb, timeout=20)
    scores = {q.name: q.score for q in report.questions}
    assert scores["q1"] == scores["q2"] == 3 and scores["q3"] == 0, report.text()
    assert "q3" in (report.problem or "") and "not graded" in (report.problem or ""), report.text()
    assert "q1, q2 kept their points" in (report.problem or ""), report.text()


def test_a_replayed_cell_that_kills_the_process_is_left_out_not_a_reason(tmp_path):
    """Before: a notebook that poisoned its own restart surfaced an internal AssertionError as every question's
    reason.  Now the cell is left out of the replay, with a line, and the process answers again."""
    from twolink_edu.grading.session import Session

    cells = [(1, "import os\ndef die():\n    os._exit(1)\ndef fine():\n    return 7\n")]
    session = Session(cells, tmp_path, 30)
    try:
        session.run_cells(time.monotonic() + 60)
        session.replay.append((2, "import os\nos._exit(3)\n"))  # a cell that, run again, kills the process
        with pytest.raises(Exception):  # noqa: B017  (the process died during the call)
            session.ask({"op": "call", "name": "die", "args": [], "kwargs": {}}, 10)
        assert session.ask({"op": "call", "name": "fine", "args": [], "kwargs": {}}, 10)["result"] == 7
        assert any("cell 2 stopped the student's process when it ran again" in e for e in session.cell_errors)
    finally:
        session.stop()


def test_a_path_with_line_breaks_cannot_forge_the_report(tmp_path):
    """Before: a notebook whose path held newlines printed forged `q1:` and `Total:` lines."""
    folder = tmp_path / "x\nq1: 3 / 3  passed\nTotal: 18 / 18"  # folders, each with a line break in its name
    folder.mkdir(parents=True)
    nb = folder / "05_ddpg.ipynb"
    nb.write_bytes(Path("exercises/05_ddpg/05_ddpg.ipynb").read_bytes())
    lines = grade(nb).text().splitlines()
    assert [line for line in lines if line.startswith("Total:")] == ["Total: 0 / 18"], lines
    assert not [line for line in lines if line.startswith("q1: 3")], lines


def test_feedback_shows_the_difference_and_how_many_entries_are_wrong():
    """Before: "expected 0.1, got 0.1" for an error of 1.75e-6, and only the largest error's index."""
    with pytest.raises(AssertionError) as one:
        checks.close(0.1 + 1.75e-6, 0.1, "x")
    assert "expected 0.1, got 0.1000018" in str(one.value), one.value
    with pytest.raises(AssertionError) as many:
        checks.close([0.1 + 1.75e-6, 0.2, 0.3 + 1e-3], [0.1, 0.2, 0.3], "v")
    assert "2 of 3 entries are wrong" in str(many.value) and "at index (2,)" in str(many.value), many.value
    assert "0.1000018" in str(many.value), many.value
