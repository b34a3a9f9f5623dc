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
``tests/`` folder beside the notebook (a practice grade, said so in the report).

One question's failure costs that question: the notebook's cells run one at a time, a cell that
kills the process or runs past ``cell_timeout`` is skipped (the process is restarted and the cells
before it run again), and every call of a student's function is stopped from outside after
``checks.TIME_LIMIT`` seconds.  An answer that imports or calls the package's own implementation
of the function asked for scores 0 for that question.  Everything the student's code starts is
stopped when grading ends.
"""

from __future__ import annotations

import ast
import builtins
import contextlib
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.grading import checks, references, wire
from twolink_edu.grading.sandbox import one_line

STARTUP_SECONDS = 60.0
"""How long the student's process may take to start (imports) before grading gives up on it."""
INTERRUPT_GRACE_SECONDS = 2.0
"""After a cell's time limit, how long an interrupted cell has to stop before its process is killed."""
CALL_GRACE_SECONDS = 1.0
"""A call may run this much past ``checks.TIME_LIMIT`` (the limit inside the test fires first)."""
TAMPERED = "the notebook's code changed files the grader relies on"
HIDDEN_SEED_ENV = checks.HIDDEN_SEED_ENV
"""The seed of the hidden tests' inputs (:func:`checks.hidden_rng`), fresh for each grading unless ``seed`` is given."""


class GradingError(ValueError):
    """The notebook cannot be graded at all (not found, not a notebook, no tests, bad limits)."""


@dataclass
class QuestionResult:
    """One question: points scored of points possible, and why a test failed."""

    name: str
    score: float
    possible: float
    failures: list[str] = field(default_factory=list)


@dataclass
class Report:
    """The grade of one notebook."""

    notebook: str
    questions: list[QuestionResult]
    cell_errors: list[str] = field(default_factory=list)
    problem: str | None = None
    """Set when grading stopped early or the notebook could not be graded as a whole."""
    exercise: str = ""
    tests_from: str = ""

    @property
    def score(self) -> float:
        return sum(q.score for q in self.questions)

    @property
    def possible(self) -> float:
        return sum(q.possible for q in self.questions)

    def text(self, verbose: bool = True) -> str:
        """The report: one block, every line of it written here (student text is quoted, one line each)."""
        lines = [f"Grading {self.notebook}" + (f" as exercise {self.exercise}" if self.exercise else "")]
        if self.tests_from:
            lines.append(f"   tests: {self.tests_from}")
        if self.problem:
            lines.append(f"!! {one_line(self.problem, 400)}")
        for err in self.cell_errors:
            lines.append(f"!! {one_line(err, 400)}")
        for q in self.questions:
            mark = "passed" if q.score == q.possible and not q.failures else "FAILED"
            lines.append(f"{q.name}: {q.score:g} / {q.possible:g}  {mark}")
            if verbose:
                lines.extend(f"    | {one_line(failure, 400)}" for failure in q.failures)
        lines.append(f"Total: {self.score:g} / {self.possible:g}")
        return "\n".join(lines)


# --- the notebook and its tests -------------------------------------------------------------
def read_notebook(path: Path):
    """The notebook at ``path``, or a :class:`GradingError` saying what is wrong with the file."""
    import nbformat

    if path.is_dir():
        raise GradingError(f"{path} is a folder: give the path of an exercise notebook (.ipynb) inside it")
    if not path.is_file():
        raise GradingError(f"{path}: no such file; give the path of an exercise notebook (.ipynb)")
    try:
        nb = nbformat.read(path, as_version=4)
    except Exception as err:  # nbformat raises several kinds for a damaged file
        raise GradingError(
            f"{path} is not a readable notebook ({type(err).__name__}: {one_line(err, 200)}); if you edited it "
            "outside Jupyter, restore it from exercises/ or your last good copy"
        ) from None
    return nb


@dataclass
class Question:
    """One question as the instructor's test file defines it: its test cases with their points."""

    name: str
    cases: list[Any]
    possible: float
    all_or_nothing: bool
    answers: list[str]
    """The names the student's notebook must define (the parameters of the test cases)."""


def load_questions(tests: Path) -> list[Question]:
    """The questions of a folder of otter test files, in natural order (q2 before q10)."""
    import inspect

    from otter.test_files.exception_test import ExceptionTestFile

    questions = []
    for path in sorted(tests.glob("q*.py"), key=lambda p: _question_order(p.stem)):
        try:
            tf = ExceptionTestFile.from_file(str(path))
        except Exception as err:  # the instructor's file: say which, and stop
            raise GradingError(f"the test file {path} cannot be read ({type(err).__name__}: {err})") from None
        answers = sorted(
            {p for tc in tf.test_cases for p in inspect.signature(tc.body.test_func).parameters if p != "env"}
        )
        possible = float(sum(tc.points for tc in tf.test_cases))
        questions.append(Question(tf.name, list(tf.test_cases), possible, bool(tf.all_or_nothing), answers))
    if not questions:
        raise GradingError(f"{tests} holds no test files (q1.py, q2.py, ...)")
    return questions


def _question_order(name: str) -> tuple[int, str]:
    return len(name), name  # q2 before q10


def find_tests(
    exercise: str, notebook: Path, tests_dir: str | Path | None, solutions: str | Path | None, work: Path
) -> tuple[Path, str]:
    """The folder of tests to grade ``exercise`` with, and a line saying where it comes from."""
    if tests_dir is not None:
        tests = Path(tests_dir)
        if not tests.is_dir():
            raise GradingError(f"{tests}: no such folder of tests")
        return tests, f"{tests} (given with --tests)"
    masters = Path(solutions) if solutions is not None else Path.cwd() / "solutions"
    master = masters / f"{exercise}.ipynb"
    if master.is_file():
        from twolink_edu.grading.assign import assign

        folders = assign(master, work / "assign")
        return folders["autograder"] / "tests", f"the instructor's tests from {master} (public and hidden)"
    if solutions is not None:
        raise GradingError(f"{master}: no master notebook of exercise {exercise!r} in {masters}")
    public = Path.cwd() / "exercises" / exercise / "tests"
    if public.is_dir():
        return public, f"the course's public tests in {public} (a practice grade: the instructor's adds hidden tests)"
    beside = notebook.parent / "tests"
    if beside.is_dir():
        return beside, f"{beside}, beside the notebook (a practice grade: tests a student can edit)"
    raise GradingError(
        f"no tests found for exercise {exercise!r}: run from the course checkout (with solutions/ or exercises/), "
        "or pass --solutions DIR or --tests DIR"
    )


def exercise_of(notebook: Path, exercise: str | None) -> str:
    """The exercise a notebook is graded as: ``exercise`` if given, else the file's name (never its metadata)."""
    name = exercise or notebook.stem
    if not name or any(c in name for c in "/\\") or name.startswith("."):
        raise GradingError(f"{name!r} is not an exercise name; pass --exercise NAME (e.g. 05_ddpg)")
    return name


# --- which cells to run, and what they may not use ------------------------------------------------
def _is_otter_statement(node: ast.stmt) -> bool:
    """``import otter``, ``grader = otter.Notebook(...)`` and ``grader.check*(...)``/``grader.export(...)``."""
    if isinstance(node, ast.Import) and all(a.name == "otter" for a in node.names):
        return True
    value = node.value if isinstance(node, (ast.Expr, ast.Assign)) else None
    if isinstance(value, ast.Call) and isinstance(value.func, ast.Attribute):
        base = value.func.value
        return isinstance(base, ast.Name) and base.id in ("otter", "grader")
    return False


def student_cells(nb) -> list[tuple[int, str]]:
    """``(cell number, source)`` of the code cells to run, without otter's own statements."""
    cells = []
    for number, cell in enumerate(nb.cells, start=1):
        if cell.cell_type != "code" or not cell.source.strip():
            continue
        source = cell.source
        try:
            tree = ast.parse(source)
        except SyntaxError:
            cells.append((number, source))  # IPython syntax, or an error the run will report
            continue
        kept = [node for node in tree.body if not _is_otter_statement(node)]
        if kept:
            cells.append((number, source if len(kept) == len(tree.body) else ast.unparse(kept)))
    return cells


def package_use(sources: list[str], exercise: str, questions: list[Question]) -> dict[str, str]:
    """Questions whose answer is taken from the package, found in the notebook's source: ``{question: reason}``."""
    imported: dict[str, str] = {}  # a name bound in the notebook -> the twolink_edu module or object it is
    flagged: dict[str, str] = {}
    trees = []
    for source in sources:
        with contextlib.suppress(SyntaxError, ValueError):
            trees.append(ast.parse(source))
    for tree in trees:
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] == "twolink_edu":
                        imported[a.asname or a.name.split(".")[0]] = a.name if a.asname else "twolink_edu"
            elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "twolink_edu":
                for a in node.names:
                    imported[a.asname or a.name] = f"{node.module}.{a.name}"
    reading = any(
        isinstance(node, ast.Call)
        and (
            (isinstance(node.func, ast.Attribute) and node.func.attr in ("getsource", "getsourcelines", "reload"))
            or (isinstance(node.func, ast.Name) and node.func.id in ("getsource", "__import__", "exec", "eval"))
        )
        for tree in trees
        for node in ast.walk(tree)
    )
    attributes = {
        node.attr
        for tree in trees
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in imported
    }
    for q in questions:
        for ref in references.of(exercise, q.name):
            module, _, qualname = ref.partition(":")
            top = qualname.split(".")[0]
            if "." not in qualname and (f"{module}.{top}" in imported.values() or top in attributes):
                flagged[q.name] = f"it takes {module}.{qualname} from the package instead of writing it"
        if q.name not in flagged and reading and imported:
            flagged[q.name] = "the notebook reads or re-imports the package's code (getsource, reload, exec, ...)"
    return flagged


# --- the student's process -------------------------------------------------------------------
class StudentProcessDied(Exception):
    """The student's process died (``os._exit``, a crash, memory) while doing what the grader asked."""


class StudentProcessHung(Exception):
    """The student's process did not answer in time."""


class StudentProcess:
    """The child that runs the student's code; requests and replies in plain data, with time limits."""

    def __init__(self, work: Path, refs: list[str]) -> None:
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        env = {
            **os.environ,
            "MPLBACKEND": "Agg",
            HIDDEN_SEED_ENV: "",  # whatever seed the grader's environment holds stays with the grader
            "OPENBLAS_NUM_THREADS": "1",
        }
        cmd = [
            sys.executable,
            "-m",
            "twolink_edu.grading.sandbox",
            str(to_child_r),
            str(from_child_w),
            str(os.getpid()),
        ]
        self.proc = subprocess.Popen(
            cmd,
            cwd=work,
            env=env,
            pass_fds=(to_child_r, from_child_w),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self._buffer = b""
        self._send({"op": "start", "references": refs}, raw=True)
        self.request_reply(None, STARTUP_SECONDS)

    def _send(self, message: dict, raw: bool = False) -> None:
        import json

        data = (json.dumps(message) if raw else wire.encode(message)) + "\n"
        try:
            os.write(self._to_child, data.encode())
        except (BrokenPipeError, OSError):
            raise StudentProcessDied(self._death()) from None

    def request_reply(self, message: dict | None, seconds: float) -> dict:
        """Send ``message`` (if any) and wait at most ``seconds`` for the reply."""
        if message is not None:
            self._send(message)
        deadline = time.monotonic() + seconds
        while b"\n" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise StudentProcessHung()
            ready, _, _ = select.select([self._from_child], [], [], min(left, 0.5))
            if ready:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise StudentProcessDied(self._death())
                self._buffer += chunk
                if len(self._buffer) > wire.MAX_BYTES:
                    raise StudentProcessDied("it sent more data than an answer can hold")
            elif self.proc.poll() is not None:
                raise StudentProcessDied(self._death())
        line, self._buffer = self._buffer.split(b"\n", 1)
        try:
            reply = wire.decode(line)
        except wire.WireError as err:
            raise StudentProcessDied(f"it sent something that is not a reply ({err})") from None
        if not isinstance(reply, dict):
            raise StudentProcessDied("it sent something that is not a reply")
        return reply

    def interrupt(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.proc.pid, signal.SIGINT)

    def _death(self) -> str:
        try:
            code = self.proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            return "it stopped answering"
        return f"it exited with code {code}"

    def stop(self) -> None:
        stop_tree(self.proc)
        for fd in (self._to_child, self._from_child):
            with contextlib.suppress(OSError):
                os.close(fd)


class Session:
    """The notebook's cells run in a student process, restarted (cells replayed) whenever it dies or hangs."""

    def __init__(self, cells: list[tuple[int, str]], work: Path, refs: list[str], cell_timeout: float) -> None:
        self.cells, self.work, self.refs, self.cell_timeout = cells, work, refs, cell_timeout
        self.replay: list[str] = []  # the sources of the cells that ran to the end (with or without an error)
        self.cell_errors: list[str] = []
        self.child: StudentProcess | None = None
        self.restarts = 0

    def _start(self) -> None:
        self.stop()
        self.child = StudentProcess(self.work, self.refs)
        for source in self.replay:
            self.child.request_reply({"op": "run", "source": source}, self.cell_timeout + INTERRUPT_GRACE_SECONDS)

    def restart(self) -> None:
        self.restarts += 1
        self._start()

    def run_cells(self, deadline: float) -> None:
        """Run every cell; one that kills the process or will not stop is skipped; ``TimeoutError`` at ``deadline``."""
        self._start()
        for number, source in self.cells:
            first = (source.strip().splitlines() or [""])[0][:60]
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            limit = min(self.cell_timeout, left)
            try:
                reply = self._run_cell(source, limit)
            except StudentProcessDied as died:
                self.cell_errors.append(f"cell {number} ({first!r}) stopped the student's process ({died}); skipped")
                self.restart()
                continue
            except StudentProcessHung:
                if limit < self.cell_timeout:
                    raise TimeoutError from None
                self.cell_errors.append(
                    f"cell {number} ({first!r}) ran too long (over {self.cell_timeout:g} s) and ignored the interrupt; "
                    "skipped"
                )
                self.restart()
                continue
            if reply.get("error") != "KeyboardInterrupt":  # an interrupted cell is not run again on a restart
                self.replay.append(source)
            if not reply.get("ok"):
                what = (
                    f"ran too long (over {self.cell_timeout:g} s) and was interrupted"
                    if reply.get("error") == "KeyboardInterrupt"
                    else f"raised {reply.get('type')}: {reply.get('message')}"
                )
                self.cell_errors.append(f"cell {number} ({first!r}) {what}")

    def _run_cell(self, source: str, limit: float) -> dict:
        assert self.child is not None
        try:
            return self.child.request_reply({"op": "run", "source": source}, limit)
        except StudentProcessHung:
            self.child.interrupt()
            return self.child.request_reply(None, INTERRUPT_GRACE_SECONDS)

    def ask(self, message: dict, seconds: float) -> dict:
        """One request; if the process dies or hangs, restart it (for the next request) and re-raise."""
        assert self.child is not None
        try:
            return self.child.request_reply(message, seconds)
        except BaseException:  # noqa: BLE001  (a time limit in the test, a dead process: its state is unknown)
            self.restart()
            raise

    def stop(self) -> None:
        if self.child is not None:
            self.child.stop()
            self.child = None


class Remote:
    """Stands in, in the grader, for one function of the student's notebook: calls go to the student's process."""

    def __init__(self, session: Session, name: str, refs: list[str], flags: dict[str, str], question: str) -> None:
        self.session, self.name, self.refs, self.flags, self.question = session, name, refs, flags, question

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        message = {"op": "call", "name": self.name, "args": list(args), "kwargs": kwargs}
        try:
            reply = self.session.ask(message, checks.TIME_LIMIT + CALL_GRACE_SECONDS)
        except StudentProcessHung:
            raise checks.TimeLimitExceeded(
                f"{self.name} did not finish within {checks.TIME_LIMIT:g} s: is there a loop that never ends?"
            ) from None
        except StudentProcessDied as died:
            raise RuntimeError(f"the student's process died during the call ({died})") from None
        _copy_back(args, reply.get("args_after") or [])
        _copy_back(list(kwargs.values()), [reply.get("kwargs_after", {}).get(k) for k in kwargs])
        taken = sorted(set(reply.get("tripped") or []) & set(self.refs))
        if taken:
            self.flags.setdefault(self.question, f"it calls the package's own {', '.join(taken)} while graded")
        if not reply.get("ok"):
            raise _exception(reply)
        return reply.get("result")


def _copy_back(sent: list | tuple, after: list) -> None:
    """Arrays the student's function changed in place change here too (a test may check they did not)."""
    for original, new in zip(sent, after, strict=False):
        if isinstance(original, np.ndarray) and isinstance(new, np.ndarray) and original.flags.writeable:
            if new.shape == original.shape:
                np.copyto(original, new, casting="unsafe")


def _exception(reply: dict) -> BaseException:
    """An exception of the built-in class the student's derives from, with its (one-line) message."""
    kind = getattr(builtins, str(reply.get("error")), None)
    message = one_line(reply.get("message", ""))
    shown = str(reply.get("type") or "Exception")
    if isinstance(kind, type) and issubclass(kind, Exception):
        err = kind(message)
        if shown != kind.__name__:
            err.args = (f"{message} [{shown}]",)
        return err
    return RuntimeError(f"{shown}: {message}")


# --- grading ----------------------------------------------------------------------------------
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
) -> Report:
    """Grade ``notebook`` (never modified) against its exercise's tests; see the module docstring."""
    check_limits(cell_timeout, timeout)
    path = Path(notebook)
    nb = read_notebook(path)
    name = exercise_of(path, exercise)
    hidden_seed = int(np.random.SeedSequence().entropy % 2**32) if seed is None else int(seed)
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="twolink-grade-") as work_dir:
        work = Path(work_dir)
        tests, tests_from = find_tests(name, path, tests_dir, solutions, work)
        questions = load_questions(tests)
        shutil.rmtree(work / "assign", ignore_errors=True)  # the tests are loaded: nothing of them is left to read
        masters = Path(solutions) if solutions else Path.cwd() / "solutions"
        guard = FileGuard([masters, *([] if tests.is_relative_to(work) else [tests])])
        claimed = (nb.metadata.get("otter") or {}).get("assignment_name")
        report = Report(str(path), [], exercise=name, tests_from=tests_from)
        if claimed not in (None, name):
            report.problem = f"the notebook says it is exercise {claimed!r}, not {name!r}: graded 0 (hand in {name})"
            report.questions = [QuestionResult(q.name, 0.0, q.possible, [report.problem]) for q in questions]
            return report
        sandbox_dir = work / "student"
        sandbox_dir.mkdir()
        shutil.copyfile(path, sandbox_dir / path.name)  # the student's code sees its own notebook, nothing else
        cells = student_cells(nb)
        flags = package_use([s for _, s in cells], name, questions)
        session = Session(cells, sandbox_dir, references.all_of(name), cell_timeout)
        deadline = start + timeout
        seed_token = checks.HIDDEN_SEED.set(hidden_seed)
        try:
            session.run_cells(deadline)
            report.questions = [_grade_question(q, session, name, flags, deadline) for q in questions]
        except TimeoutError:
            report.problem = f"grading took longer than {timeout:g} s and was stopped: look for a loop that never ends"
        except StudentProcessDied as died:
            report.problem = f"the student's process could not be started ({died})"
        except StudentProcessHung:
            report.problem = f"the student's process did not start within {STARTUP_SECONDS:g} s"
        finally:
            session.stop()
            checks.HIDDEN_SEED.reset(seed_token)
        tampered = guard.restore()
        if tampered:
            report.problem = (
                f"{TAMPERED} ({', '.join(tampered[:3])}"
                f"{', ...' if len(tampered) > 3 else ''}): graded 0; the files were restored"
            )
            report.questions = [QuestionResult(q.name, 0.0, q.possible, [report.problem]) for q in questions]
        report.cell_errors = session.cell_errors
        graded = {q.name for q in report.questions}
        reason = report.problem or "not graded"
        report.questions += [
            QuestionResult(q.name, 0.0, q.possible, [reason]) for q in questions if q.name not in graded
        ]
        report.questions.sort(key=lambda q: _question_order(q.name))
    return report


def _grade_question(
    q: Question, session: Session, exercise: str, flags: dict[str, str], deadline: float
) -> QuestionResult:
    if time.monotonic() > deadline:
        raise TimeoutError
    refs = references.of(exercise, q.name)
    assert session.child is not None
    try:
        found = session.ask({"op": "inspect", "names": q.answers}, STARTUP_SECONDS)["names"]
    except (StudentProcessDied, StudentProcessHung):
        found = {}
    env: dict[str, Any] = {}
    for answer in q.answers:
        info = found.get(answer) or {"kind": "missing"}
        if info.get("kind") == "function":
            if str(info.get("module", "")).split(".")[0] == "twolink_edu":
                flags.setdefault(q.name, f"`{answer}` is the package's own {info['module']}.{answer}, not yours")
            env[answer] = Remote(session, answer, refs, flags, q.name)
        elif info.get("kind") == "other":  # a stand-in of the same type name, so that the check can say what it is
            env[answer] = type(str(info.get("type", "object")), (), {})()
    failures, score, passed_all = [], 0.0, True
    for tc in q.cases:
        if time.monotonic() > deadline:
            raise TimeoutError
        try:
            tc.body.call_func(env)
        except Exception as err:  # noqa: BLE001  (a failed check, or the student's error it reports)
            passed_all = False
            label = "a hidden test" if tc.hidden else getattr(tc.body.test_func, "__name__", tc.name)
            failures.append(f"{label}: {type(err).__name__}: {one_line(err)}")
        else:
            score += float(tc.points)
    if q.all_or_nothing and not passed_all:
        score = 0.0
    if q.name in flags:
        return QuestionResult(q.name, 0.0, q.possible, [f"scored 0: {flags[q.name]}", *failures])
    return QuestionResult(q.name, score, q.possible, failures)


class FileGuard:
    """The files grading relies on, kept as they were before the student's code ran, and put back if it changed them.

    Watched: the package itself (its modules and shipped data), the instructor's masters and the
    tests in use, and the ``.pth``/``sitecustomize`` files of the interpreter's site folders (a new
    one would run code in every later Python process).  The student's process runs as the same
    user, so it could write there; this makes such a write cost the grade and undoes it.
    """

    def __init__(self, folders: list[Path]) -> None:
        import site

        import twolink_edu

        roots = [Path(twolink_edu.__file__).parent, *folders]
        self.files: dict[Path, bytes] = {}
        for root in roots:
            if root.is_dir():
                for f in root.rglob("*"):
                    if f.is_file() and "__pycache__" not in f.parts and f.suffix in (".py", ".ipynb", ".json", ".npz"):
                        self.files[f] = f.read_bytes()
        self.site_dirs = [Path(d) for d in [*site.getsitepackages(), site.getusersitepackages()] if Path(d).is_dir()]
        self.startup = self._startup_files()

    def _startup_files(self) -> set[Path]:
        names = ("*.pth", "sitecustomize.py", "usercustomize.py")
        return {f for d in self.site_dirs for pattern in names for f in d.glob(pattern)}

    def restore(self) -> list[str]:
        """Put back every changed or removed file; the names of what was touched (empty: nothing)."""
        touched = []
        for f, data in self.files.items():
            try:
                same = f.read_bytes() == data
            except OSError:
                same = False
            if not same:
                touched.append(str(f))
                with contextlib.suppress(OSError):
                    f.parent.mkdir(parents=True, exist_ok=True)
                    f.write_bytes(data)
        touched += [f"{f} (new; remove it)" for f in sorted(self._startup_files() - self.startup)]
        return touched


# --- a class ----------------------------------------------------------------------------------
def grade_class(
    notebooks: list[str | os.PathLike], csv_path: str | os.PathLike | None = None, jobs: int | None = None, **kw: Any
) -> list[Report]:
    """Grade many notebooks in parallel processes (each grading in the main thread of its own process)."""
    from concurrent.futures import ProcessPoolExecutor

    from twolink_edu.algos.parallel import CTX, die_with_parent

    check_limits(kw.get("cell_timeout", 60.0), kw.get("timeout", 600.0))
    jobs = jobs or max(1, (os.cpu_count() or 1))
    paths = [str(p) for p in notebooks]
    with ProcessPoolExecutor(
        max_workers=min(jobs, len(paths)), mp_context=CTX, initializer=die_with_parent, initargs=(os.getpid(),)
    ) as pool:
        futures = [pool.submit(_grade_or_problem, p, kw) for p in paths]
        reports = [f.result() for f in futures]
    for i, r in enumerate(reports):  # graded beside others, a tampering notebook marks them too: regrade alone
        if jobs > 1 and (r.problem or "").startswith(TAMPERED):
            reports[i] = _grade_or_problem(paths[i], kw)
    if csv_path is not None:
        write_csv(reports, Path(csv_path))
    return reports


def _grade_or_problem(path: str, kw: dict) -> Report:
    try:
        return grade(path, **kw)
    except GradingError as err:
        return Report(path, [], problem=str(err))


def write_csv(reports: list[Report], path: Path) -> None:
    """One row per notebook, one column per question, the total, the possible points and the reasons."""
    import csv
    import io

    from twolink_edu.files import atomic_write

    names = sorted({q.name for r in reports for q in r.questions}, key=_question_order)
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(["notebook", "exercise", *names, "total", "possible", "reasons"])
    for r in reports:
        scores = {q.name: q.score for q in r.questions}
        reasons = [r.problem] if r.problem else []
        reasons += [f"{q.name}: {f}" for q in r.questions for f in q.failures[:1]]
        writer.writerow(
            [r.notebook, r.exercise, *[f"{scores[n]:g}" if n in scores else "" for n in names], f"{r.score:g}",
             f"{r.possible:g}", one_line(" | ".join(reasons), 2000)]
        )  # fmt: skip
    atomic_write(path, lambda f: f.write(out.getvalue().encode()))


# --- stopping everything ------------------------------------------------------------------------
def stop_tree(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and everything under it (it is a subreaper: see :func:`adopt_orphans`)."""
    import psutil

    try:
        tree = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        tree = []
    for p in tree:
        with contextlib.suppress(psutil.Error):
            p.kill()
    psutil.wait_procs(tree, timeout=10)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)


PR_SET_CHILD_SUBREAPER = 36


def adopt_orphans() -> None:
    """Make this process a subreaper (Linux): orphaned descendants are re-parented to it, not to init.

    Then whatever the student's code starts -- even a process that detaches into a session of its
    own -- stays under the student's process, where :func:`stop_tree` finds it.  Elsewhere this
    does nothing; the process-tree kill still reaches live children.
    """
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
