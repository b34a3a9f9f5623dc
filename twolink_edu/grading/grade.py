"""Grade exercise notebooks: ``twolink-edu grade NOTEBOOK...`` (``--csv`` for a class).

What a grade guarantees.  The student's code runs in a child process (:mod:`~twolink_edu.grading.sandbox`)
that receives only the inputs of each test and returns only plain data (:mod:`~twolink_edu.grading.wire`).
The tests, their points, the list of questions, the expected values, the comparisons and the report
are all in this process, which runs no student code.  So patching NumPy or the checks in the
notebook, returning an object that claims to equal anything, editing a copied test file, printing a
fake total or renaming the notebook's exercise changes nothing here.

Where the tests come from, in this order: ``--tests DIR``; the instructor's masters
(``--solutions DIR``, else ``./solutions``), which add hidden tests whose inputs are drawn from a
seed the grader picks; the course's public tests (``./exercises/<name>/tests``); and only then a
``tests/`` folder beside the notebook (a practice grade, said so in the report).  A question's
points come from its hidden tests only (the public ones, whose inputs a student can read, give
feedback); a practice grade, which has none, scores the tests given (:func:`question_score`).

Where the student's code runs: in the operating system's sandbox (:mod:`.isolation`), cut off from
this process, the other gradings and the network, writing only its own folders, and seeing nothing of
the package: no answer can run the package's code, whatever the notebook's other cells do (a cell
that needs it fails, and the report says so).  Where the sandbox is not available a single notebook
is graded without it and the report says so (a class run refuses: :mod:`.class_run`).  The source is
read first for clear messages (:mod:`.rules`): an answer that names the package scores 0 and says why.

One question's failure costs that question: the notebook's cells run one at a time, a cell that
kills the process or runs past ``cell_timeout`` is skipped (the process is restarted and the cells
before it run again), every call of a student's function is stopped from outside after
``checks.TIME_LIMIT`` seconds of its CPU time or as long idle (time spent waiting for a CPU on a busy
machine does not count: :class:`~.session.Budget`), and the whole notebook's ``timeout`` holds inside a
test and through restarts too; when it runs out, the questions graded keep their points and the report
names those not graded.  Everything the student's code starts is stopped when grading ends; the
grader's own failure is said to be one, never given as the student's reason.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.grading import checks, isolation
from twolink_edu.grading.guard import TAMPERED, EnvironmentCheck, FileGuard
from twolink_edu.grading.notebook import (
    GradingError,
    Question,
    exercise_of,
    find_tests,
    load_questions,
    question_order,
    read_notebook,
    student_cells,
)
from twolink_edu.grading.report import QuestionResult, Report, TestOutcome
from twolink_edu.grading.rules import package_use
from twolink_edu.grading.session import (
    STARTUP_SECONDS,
    Confinement,
    NotebookTimeUp,
    Remote,
    Session,
    StudentProcessDied,
    StudentProcessHung,
    stop_adopted,
)
from twolink_edu.grading.wire import TEST_LIMIT, one_line


def choose_isolation(isolate: bool | None) -> isolation.Isolation:
    """The sandbox to grade in, or why there is none (a :class:`GradingError` if required and not available)."""
    if isolate is False:
        return isolation.Isolation(None, "graded without the operating system's sandbox, as asked (--no-isolation)")
    found = isolation.available()
    if isolate and not found.on:
        raise GradingError(
            f"{found.reason}; a class is graded only in the sandbox, where no student can reach the grader or the "
            "others: install it, or grade with --no-isolation to accept that risk"
        )
    return found


def check_limits(cell_timeout: float, timeout: float) -> None:
    for name, value in (
        ("the per-cell limit (--cell-timeout)", cell_timeout),
        ("the total limit (--timeout)", timeout),
    ):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise GradingError(f"{name} must be a number of seconds > 0, got {value!r}")


def grade(
    notebook: str | os.PathLike,
    tests_dir: str | os.PathLike | None = None,
    cell_timeout: float = 60.0,
    timeout: float = 600.0,
    solutions: str | os.PathLike | None = None,
    exercise: str | None = None,
    seed: int | None = None,
    isolate: bool | None = None,
    temp_root: str | os.PathLike | None = None,
) -> Report:
    """Grade ``notebook`` (never modified) against its exercise's tests; see the module docstring.

    ``isolate``: run the student's code in the operating system's sandbox (:mod:`.isolation`): True
    requires it (a :class:`GradingError` where it is not available), False goes without, None (the
    default) uses it where it is available and says in the report when it is not.  ``temp_root``: the
    folder to make the grading's temporary folder in (default: the system's), so that whoever made it can
    remove what a grading process killed mid-way leaves there.
    """
    check_limits(cell_timeout, timeout)
    sandbox = choose_isolation(isolate)
    path = Path(notebook)
    nb = read_notebook(path)
    name = exercise_of(path, exercise)
    hidden_seed = int(np.random.SeedSequence().entropy % 2**32) if seed is None else int(seed)
    start = time.monotonic()
    import psutil

    began, known = time.time() - 1.0, {c.pid for c in psutil.Process().children()}
    with tempfile.TemporaryDirectory(prefix="twolink-grade-", dir=temp_root) as work_dir:
        work = Path(work_dir)
        tests, tests_from = find_tests(name, path, tests_dir, solutions, work)
        questions = load_questions(tests)
        shutil.rmtree(work / "assign", ignore_errors=True)  # the tests are loaded: nothing of them is left to read
        masters = Path(solutions) if solutions else Path.cwd() / "solutions"
        guard = FileGuard([masters, *([] if tests.is_relative_to(work) else [tests])], undo=not sandbox.on)
        environment = None if sandbox.on else EnvironmentCheck([masters])  # where a student could write it all
        claimed = (nb.metadata.get("otter") or {}).get("assignment_name")
        report = Report(str(path), [], exercise=name, tests_from=tests_from, isolation=sandbox.reason, seed=hidden_seed)
        if claimed not in (None, name):
            report.problem = (
                f"the notebook says it is exercise {claimed!r}, not {name!r}: graded 0 (if it is {claimed}, grade it "
                f"as that: --exercise {claimed}; if it should be {name}, hand in the {name} notebook)"
            )
            report.questions = [QuestionResult(q.name, 0.0, q.possible, [report.problem]) for q in questions]
            return report
        sandbox_dir = work / "student"
        sandbox_dir.mkdir()
        shutil.copyfile(path, sandbox_dir / path.name)  # the student's code sees its own notebook, nothing else
        cells = student_cells(nb)
        flags = package_use([s for _, s in cells], questions)
        deadline = start + timeout
        confinement = Confinement(sandbox, timeout + STARTUP_SECONDS)
        session = Session(cells, sandbox_dir, cell_timeout, confinement)
        seed_token = checks.HIDDEN_SEED.set(hidden_seed)
        try:
            session.run_cells(deadline)
            for q in questions:  # one at a time: a limit reached later keeps the points of those graded
                report.questions.append(_grade_question(q, session, flags, deadline))
        except (TimeoutError, NotebookTimeUp):
            done = {q.name for q in report.questions}
            left = [q.name for q in questions if q.name not in done]
            kept = f"; {', '.join(sorted(done, key=question_order))} kept their points" if done else ""
            report.problem = (
                f"grading took longer than {timeout:g} s and was stopped (look for a loop that never ends): "
                f"{', '.join(left)} not graded{kept}"
            )
        except StudentProcessDied as died:
            report.problem = f"the student's process could not be started ({died})"
        except StudentProcessHung:
            report.problem = f"the student's process did not start within {STARTUP_SECONDS:g} s"
        except Exception as err:  # noqa: BLE001  (the grader's own failure: said to be, never the student's)
            report.problem = (
                f"the grader failed on this notebook, through no fault of the notebook's ({type(err).__name__}: "
                f"{one_line(err, 200)}): grade it again, and report this line if it happens again"
            )
        finally:
            session.stop()
            stop_adopted(began, known)  # what escaped a dying student process, if this process is a subreaper
            checks.HIDDEN_SEED.reset(seed_token)
        tampered = guard.restore() + (environment.changed() if environment is not None else [])
        if tampered:
            report.problem = (
                f"{TAMPERED} ({', '.join(tampered[:3])}"
                f"{', ...' if len(tampered) > 3 else ''}): graded 0; "
                + (
                    "they were left as they are: in the sandbox no student can write them, check the installation"
                    if sandbox.on
                    else "the files were restored"
                )
            )
            report.questions = [QuestionResult(q.name, 0.0, q.possible, [report.problem]) for q in questions]
        report.cell_errors = session.cell_errors
        graded = {q.name for q in report.questions}
        reason = report.problem or "not graded"
        report.questions += [
            QuestionResult(q.name, 0.0, q.possible, [reason]) for q in questions if q.name not in graded
        ]
        report.questions.sort(key=lambda q: question_order(q.name))
    return report


def _grade_question(q: Question, session: Session, flags: dict[str, str], deadline: float) -> QuestionResult:
    if time.monotonic() > deadline:
        raise TimeoutError
    try:
        found = session.ask({"op": "inspect", "names": q.answers}, STARTUP_SECONDS).get("names")
    except (StudentProcessDied, StudentProcessHung) as err:
        why = f"the student's process {err}" if isinstance(err, StudentProcessDied) else "the student's process hung"
        return QuestionResult(q.name, 0.0, q.possible, [f"not graded: {why}"])
    found = found if isinstance(found, dict) else {}
    env: dict[str, Any] = {}
    for answer in q.answers:
        info = found.get(answer) if isinstance(found.get(answer), dict) else {"kind": "missing"}
        if info.get("kind") == "function":
            if str(info.get("module", "")).split(".")[0] == "twolink_edu":
                flags.setdefault(q.name, f"`{answer}` is the package's own {info['module']}.{answer}, not yours")
            env[answer] = Remote(session, answer)
        elif info.get("kind") == "other":  # a stand-in of the same type name, so that the check can say what it is
            env[answer] = type(str(info.get("type", "object")), (), {})()
    outcomes, hidden_seen = [], 0
    for tc in q.cases:
        if time.monotonic() > deadline:
            raise TimeoutError
        hidden_seen += tc.hidden
        label = f"hidden test {hidden_seen}" if tc.hidden else getattr(tc.body.test_func, "__name__", tc.name)
        try:
            tc.body.call_func(env)
        except Exception as err:  # noqa: BLE001  (a failed check, or the student's error it reports)
            outcomes.append(
                TestOutcome(label, False, bool(tc.hidden), f"{type(err).__name__}: {one_line(err, TEST_LIMIT)}")
            )
        else:
            outcomes.append(TestOutcome(label, True, bool(tc.hidden)))
    score, scored_by = question_score(q, outcomes)
    failures = [f"{'a hidden test' if t.hidden else t.label}: {t.message}" for t in outcomes if not t.passed]
    if q.name in flags:
        return QuestionResult(q.name, 0.0, q.possible, [f"scored 0: {flags[q.name]}", *failures], outcomes, scored_by)
    return QuestionResult(q.name, score, q.possible, failures, outcomes, scored_by)


def question_score(q: Question, outcomes: list[TestOutcome]) -> tuple[float, str]:
    """``(points, scored_by)``: the question's points in the share of its hidden tests' points passed (their inputs
    are drawn for each grading, so an answer cannot be a table of them); the public tests, whose inputs a student
    can read, give feedback only.  A practice grade has no hidden tests: then the tests given score."""
    pairs = list(zip(q.cases, outcomes, strict=True))
    hidden = [(tc, t) for tc, t in pairs if tc.hidden]
    scoring, scored_by = (hidden, "hidden") if hidden else (pairs, "public")
    total = sum(float(tc.points) for tc, _ in scoring)
    earned = sum(float(tc.points) for tc, t in scoring if t.passed)
    if not total or (q.all_or_nothing and earned < total):
        return 0.0, scored_by
    return q.possible * earned / total, scored_by
