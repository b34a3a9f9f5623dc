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
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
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


@dataclass(frozen=True)
class TestOutcome:
    """One test of a question: its name (hidden tests are numbered, not named), whether it passed, and why not."""

    label: str
    passed: bool
    hidden: bool
    message: str = ""


NOT_WRITTEN = "the function is not written yet"
"""What :func:`checks.call` says of a function that still returns None: a question not attempted."""


@dataclass
class QuestionResult:
    """One question: points scored of points possible, and why a test failed.

    ``tests`` holds every test's outcome; ``scored_by``: "hidden" when the points come from the hidden tests
    only (the public ones give feedback), "public" in a practice grade, which has no hidden tests.
    """

    name: str
    score: float
    possible: float
    failures: list[str] = field(default_factory=list)
    tests: list[TestOutcome] = field(default_factory=list)
    scored_by: str = ""

    def lines(self) -> list[str]:
        """The report's lines under the question's score: how its points were earned, and each test."""
        if not self.tests:
            return [f"    | {one_line(f, 400)}" for f in self.failures]
        out = [f"    | {one_line(f, 400)}" for f in self.failures if f.startswith("scored 0")]
        if all(not t.passed and NOT_WRITTEN in t.message for t in self.tests):
            called = re.search(r"(\w+)\(", self.tests[0].message)
            name = f"`{called.group(1)}`" if called else "the function"
            return [*out, f"    | not attempted: {name} returns None ({NOT_WRITTEN}: replace the `...`)"]
        scoring = [t for t in self.tests if t.hidden == (self.scored_by == "hidden")]
        passed = sum(t.passed for t in scoring)
        if self.scored_by == "hidden":
            public = [t for t in self.tests if not t.hidden]
            out.append(f"    points from the hidden tests (inputs drawn for this grading): {passed} of {len(scoring)} "
                       f"passed; the public tests give feedback only: {sum(t.passed for t in public)} of "
                       f"{len(public)} passed")  # fmt: skip
        else:
            out.append(f"    points from the tests given (no hidden tests: a practice grade): {passed} of "
                       f"{len(scoring)} passed")  # fmt: skip
        for t in self.tests:
            out.append(f"    {'passed' if t.passed else 'FAILED'}  {t.label}" + ("" if t.passed else f": {t.message}"))
        return out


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
                lines.extend(q.lines())
        lines.append(f"Total: {self.score:g} / {self.possible:g}")
        return "\n".join(lines)


# --- the notebook and its tests -------------------------------------------------------------
def check_notebook_path(path: Path) -> None:
    """A :class:`GradingError` if ``path`` is a folder or no file (the command line checks every notebook at once)."""
    if path.is_dir():
        raise GradingError(f"{path} is a folder: give the path of an exercise notebook (.ipynb) inside it")
    if not path.is_file():
        raise GradingError(f"{path}: no such file; give the path of an exercise notebook (.ipynb)")


def read_notebook(path: Path):
    """The notebook at ``path``, or a :class:`GradingError` saying what is wrong with the file."""
    import nbformat

    check_notebook_path(path)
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


FORBIDDEN_MODULES = frozenset(
    "os sys importlib ctypes subprocess multiprocessing inspect gc signal socket pty shutil pathlib builtins "
    "threading asyncio io marshal pickle runpy site sysconfig code codeop types".split()
)
"""Modules graded code may not import: none of the exercises needs them, and with them an answer could reach past
its own process (start processes, write the grader's files, read the package's code, forge replies)."""
FORBIDDEN_CALLS = frozenset({"exec", "eval", "compile", "__import__", "open", "breakpoint", "globals", "vars"})
FORBIDDEN_ATTRIBUTES = frozenset(
    "__wrapped__ __closure__ __code__ __globals__ __builtins__ __subclasses__ __bases__ __mro__ __dict__ "
    "__getattribute__ __reduce__ __reduce_ex__ __loader__ __spec__ __import__ f_back f_globals f_locals gi_frame "
    "tb_frame cell_contents".split()
)


def _seeds_of(stmt: ast.stmt) -> str | None:
    """What in one top-level statement makes it suspect: a package import, a forbidden module, call or attribute."""
    for node in ast.walk(stmt):
        if isinstance(node, ast.Import):
            for a in node.names:
                root = a.name.split(".")[0]
                if root == "twolink_edu":
                    return f"the package's {a.name}"
                if root in FORBIDDEN_MODULES:
                    return f"`import {a.name}`"
        elif isinstance(node, ast.ImportFrom):
            root = (node.module or "").split(".")[0]
            if root == "twolink_edu":
                return f"the package's {node.module}.{', '.join(a.name for a in node.names)}"
            if root in FORBIDDEN_MODULES:
                return f"`from {node.module} import ...`"
        elif isinstance(node, ast.Name) and node.id in FORBIDDEN_CALLS:
            return f"`{node.id}`"
        elif isinstance(node, ast.Attribute) and node.attr in FORBIDDEN_ATTRIBUTES:
            return f"`.{node.attr}`"
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and "twolink" in node.value:
            return "a string naming the package"
    return None


def _bound_names(stmt: ast.stmt) -> set[str]:
    """The names a top-level statement binds: a def or class, assignment targets, import aliases, loop targets."""
    if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return {stmt.name}
    if isinstance(stmt, (ast.Import, ast.ImportFrom)):
        return {(a.asname or a.name).split(".")[0] for a in stmt.names}
    targets: list[ast.AST] = []
    if isinstance(stmt, ast.Assign):
        targets = list(stmt.targets)
    elif isinstance(stmt, (ast.AnnAssign, ast.AugAssign, ast.For)):
        targets = [stmt.target]
    elif isinstance(stmt, ast.With):
        targets = [item.optional_vars for item in stmt.items if item.optional_vars is not None]
    return {n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)}


def package_use(sources: list[str], questions: list[Question]) -> dict[str, str]:
    """Questions whose answer uses the package or a forbidden construct, from the notebook's source: ``{q: reason}``.

    A top-level statement that imports from ``twolink_edu``, imports a module of
    :data:`FORBIDDEN_MODULES`, or uses a call of :data:`FORBIDDEN_CALLS` or an attribute of
    :data:`FORBIDDEN_ATTRIBUTES` taints every name it binds or refers to; so does any statement
    that refers to a tainted name (the closure).  An answer that is tainted scores 0.  Such code
    elsewhere in the notebook costs nothing by itself (a cell that kills its process is only
    skipped); what it could do outside the answers is the :class:`FileGuard`'s and the
    process-tree kill's to undo.
    """
    statements: list[tuple[ast.stmt, set[str], set[str]]] = []  # (statement, names it binds, names it refers to)
    modules: set[str] = set()  # names bound by imports (np, ...): referring to one taints nothing by itself
    for source in sources:
        try:
            tree = ast.parse(source)
        except (SyntaxError, ValueError):
            continue
        for stmt in tree.body:
            refs = {n.id for n in ast.walk(stmt) if isinstance(n, ast.Name)}
            bound = _bound_names(stmt)
            if isinstance(stmt, (ast.Import, ast.ImportFrom)):
                modules |= bound
            statements.append((stmt, bound, refs))
    tainted: dict[str, str] = {}

    def taint(bound: set[str], refs: set[str], why: str) -> bool:
        targets = bound or (refs - modules)  # a statement that binds nothing (a call) taints what it touches
        new = [n for n in targets if n not in tainted]
        for name in new:
            tainted[name] = why
        return bool(new)

    for stmt, bound, refs in statements:
        seed = _seeds_of(stmt)
        if seed is not None:
            taint(bound, refs, seed)
    changed = True
    while changed:  # the closure: what refers to a tainted name is tainted
        changed = False
        for _, bound, refs in statements:
            hit = next((tainted[n] for n in sorted(refs) if n in tainted and n not in bound), None)
            if hit is not None:
                changed |= taint(bound, refs, hit)
    flagged = {}
    for q in questions:
        for answer in q.answers:
            if answer in tainted:
                flagged[q.name] = f"`{answer}` uses {tainted[answer]}, which graded answers may not use"
    return flagged


# --- the student's process -------------------------------------------------------------------
LIVE_STUDENT_PROCESSES: set[int] = set()
"""The student processes this process runs now (several when gradings run in threads)."""
CHILDREN_LOCK = threading.Lock()
"""Held while a student process is started and registered, and while orphans are stopped: a grading in
another thread must never take a sibling's just-started student process for an orphan."""


def stop_adopted(since: float, known: set[int]) -> None:
    """Stop this process's children that it did not start: orphans of a student's process adopted as a subreaper.

    ``since``: when the grading began (older children are not its); ``known``: children there were then.
    """
    import psutil

    adopted = []
    with CHILDREN_LOCK:
        for child in psutil.Process().children():
            with contextlib.suppress(psutil.Error):
                if child.pid not in known | LIVE_STUDENT_PROCESSES and child.create_time() >= since:
                    adopted += [child, *child.children(recursive=True)]
        for p in adopted:
            with contextlib.suppress(psutil.Error):
                p.kill()
    psutil.wait_procs(adopted, timeout=10)


class StudentProcessDied(Exception):
    """The student's process died (``os._exit``, a crash, memory) while doing what the grader asked."""


class StudentProcessHung(Exception):
    """The student's process did not answer in time."""


def private_folders(work: Path) -> tuple[Path, Path]:
    """The student's HOME and TMPDIR for a grading whose student folder is ``work``: beside it, inside the
    grading's temporary folder (so removed with it), made fresh for each grading and kept across restarts of one."""
    home, tmp = work.parent / "home", work.parent / "tmp"
    for folder in (home, tmp):
        folder.mkdir(mode=0o700, exist_ok=True)
    return home, tmp


class StudentProcess:
    """The child that runs the student's code; requests and replies in plain data, with time limits."""

    def __init__(self, work: Path, refs: list[str]) -> None:
        import site

        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        home, tmp = private_folders(work)
        env = {
            **os.environ,
            "MPLBACKEND": "Agg",
            HIDDEN_SEED_ENV: "",  # whatever seed the grader's environment holds stays with the grader
            "OPENBLAS_NUM_THREADS": "1",
            # a HOME and TMPDIR of this grading's own, removed with it: nothing written there (an IPython start-up
            # file, say) reaches the grader, a later kernel or another student; the user's site-packages stay found
            "HOME": str(home), "TMPDIR": str(tmp), "TMP": str(tmp), "TEMP": str(tmp),
            "PYTHONUSERBASE": site.getuserbase(),
        }  # fmt: skip
        cmd = [
            sys.executable,
            "-m",
            "twolink_edu.grading.sandbox",
            str(to_child_r),
            str(from_child_w),
            str(os.getpid()),
        ]
        with CHILDREN_LOCK:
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
            LIVE_STUDENT_PROCESSES.add(self.proc.pid)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buffer = b""
        self._pending = ""
        os.set_blocking(self._to_child, False)  # a child that stops reading cannot block the grader
        self.request_reply({"op": "start", "references": refs}, STARTUP_SECONDS)

    def _send(self, message: dict, deadline: float) -> None:
        import secrets

        # the reply must carry this id: stale or forged lines are dropped
        self._pending = message["id"] = secrets.token_hex(8)
        data = (wire.encode(message) + "\n").encode()
        while data:
            left = deadline - time.monotonic()
            if left <= 0:
                raise StudentProcessHung()
            _, ready, _ = select.select([], [self._to_child], [], min(left, 0.5))
            if not ready:
                if self.proc.poll() is not None:
                    raise StudentProcessDied(self._death())
                continue
            try:
                data = data[os.write(self._to_child, data) :]
            except BlockingIOError:
                continue
            except OSError:
                raise StudentProcessDied(self._death()) from None

    def request_reply(self, message: dict | None, seconds: float) -> dict:
        """Send ``message`` (if any; else wait for the last one's reply) and wait at most ``seconds`` for its reply."""
        deadline = time.monotonic() + seconds
        if message is not None:
            self._send(message, deadline)
        while True:
            reply = self._read_line(deadline)
            if reply.get("id") == self._pending:
                return reply

    def _read_line(self, deadline: float) -> dict:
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
        LIVE_STUDENT_PROCESSES.discard(self.proc.pid)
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

    def _start(self) -> None:
        self.stop()
        self.child = StudentProcess(self.work, self.refs)
        for source in self.replay:
            self.child.request_reply({"op": "run", "source": source}, self.cell_timeout + INTERRUPT_GRACE_SECONDS)

    def restart(self) -> None:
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
        _unchanged(self.name, args, reply.get("args_after"))
        after = reply.get("kwargs_after") if isinstance(reply.get("kwargs_after"), dict) else {}
        _unchanged(self.name, list(kwargs.values()), [after.get(k) for k in kwargs])
        taken = sorted(set(reply.get("tripped") or []) & set(self.refs))
        if taken:
            self.flags.setdefault(self.question, f"it calls the package's own {', '.join(taken)} while graded")
        if not reply.get("ok"):
            raise _exception(reply)
        return reply.get("result")


def _unchanged(name: str, sent: list | tuple, after: Any) -> None:
    """An answer may not change the arrays it is given: the tests' inputs stay the grader's (and a test's own)."""
    for k, (original, new) in enumerate(zip(sent, after if isinstance(after, list) else [], strict=False)):
        if isinstance(original, np.ndarray) and isinstance(new, np.ndarray):
            if new.shape != original.shape or not np.array_equal(new, original, equal_nan=True):
                raise AssertionError(
                    f"{name} changed its argument {k + 1} in place: leave the inputs as they are and return a new array"
                )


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
    import psutil

    began, known = time.time() - 1.0, {c.pid for c in psutil.Process().children()}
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
        flags = package_use([s for _, s in cells], questions)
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
            stop_adopted(began, known)  # what escaped a dying student process, if this process is a subreaper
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
        found = session.ask({"op": "inspect", "names": q.answers}, STARTUP_SECONDS).get("names")
    except (StudentProcessDied, StudentProcessHung):
        found = {}
    found = found if isinstance(found, dict) else {}
    env: dict[str, Any] = {}
    for answer in q.answers:
        info = found.get(answer) if isinstance(found.get(answer), dict) else {"kind": "missing"}
        if info.get("kind") == "function":
            if str(info.get("module", "")).split(".")[0] == "twolink_edu":
                flags.setdefault(q.name, f"`{answer}` is the package's own {info['module']}.{answer}, not yours")
            env[answer] = Remote(session, answer, refs, flags, q.name)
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
            outcomes.append(TestOutcome(label, False, bool(tc.hidden), f"{type(err).__name__}: {one_line(err)}"))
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


class FileGuard:
    """The files grading relies on, kept as they were before the student's code ran, and put back if it changed them.

    Watched: the package itself (its modules, their ``__pycache__`` and the shipped data), the
    instructor's masters and the tests in use, and the ``.pth``/``sitecustomize`` files of the
    interpreter's site folders (a new one would run code in every later Python process).  The
    student's process runs as the same user, so it could write there; such a write costs the
    grade, and is undone: changed files are restored, new caches and start-up files removed.
    Every module of the package is imported before the student's code runs, so a forged cache
    cannot reach this process either.
    """

    STARTUP = ("*.pth", "sitecustomize.py", "usercustomize.py")

    def __init__(self, folders: list[Path]) -> None:
        import importlib
        import pkgutil
        import site

        import twolink_edu

        package = Path(twolink_edu.__file__).parent
        for info in pkgutil.walk_packages([str(package)], prefix="twolink_edu."):
            if not info.name.endswith("__main__"):  # that one runs the command line
                with contextlib.suppress(Exception):
                    importlib.import_module(info.name)
        self.files: dict[Path, bytes] = {}
        for root in [package, *folders]:
            if root.is_dir():
                for f in root.rglob("*"):
                    if f.is_file() and f.suffix in (".py", ".pyc", ".ipynb", ".json", ".npz"):
                        self.files[f] = f.read_bytes()
        self.caches = {d for d in package.rglob("__pycache__")}
        self.site_dirs = [Path(d) for d in [*site.getsitepackages(), site.getusersitepackages()] if Path(d).is_dir()]
        for d in self.site_dirs:
            for pattern in self.STARTUP:
                for f in d.glob(pattern):
                    self.files[f] = f.read_bytes()
        self.roots = [package, *folders]

    def _now(self) -> set[Path]:
        found = {f for d in self.site_dirs for pattern in self.STARTUP for f in d.glob(pattern)}
        for root in self.roots:
            if root.is_dir():
                found |= {f for f in root.rglob("*") if f.is_file() and f.suffix in (".py", ".pyc", ".pth")}
        return found

    def restore(self) -> list[str]:
        """Put back every changed or removed file and remove new ones; the names of what was touched (empty: none)."""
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
        for f in sorted(self._now() - set(self.files)):
            if f.suffix == ".pyc" and f.parent.name == "__pycache__" and f.parent in self.caches:
                continue  # Python's own cache of a module imported after the snapshot (checked below)
            touched.append(f"{f} (new: removed)")
            with contextlib.suppress(OSError):
                f.unlink()
        for f in sorted(self._now() - set(self.files)):  # a cache written by this process is the module's own
            if f.suffix == ".pyc" and not _cache_matches_source(f):
                touched.append(f"{f} (a forged cache: removed)")
                with contextlib.suppress(OSError):
                    f.unlink()
        return touched


def _cache_matches_source(pyc: Path) -> bool:
    """Whether a ``__pycache__`` file is what compiling its module's source gives (a forged one is not)."""
    import importlib.util
    import marshal

    try:
        source = Path(importlib.util.source_from_cache(str(pyc)))
        data = pyc.read_bytes()
        return marshal.loads(data[16:]) == compile(source.read_bytes(), str(source), "exec", dont_inherit=True)
    except (OSError, ValueError, EOFError, TypeError, SyntaxError):
        return False


# --- a class ----------------------------------------------------------------------------------
def grade_class(
    notebooks: list[str | os.PathLike], csv_path: str | os.PathLike | None = None, jobs: int | None = None, **kw: Any
) -> list[Report]:
    """Grade many notebooks in parallel processes (each grading in the main thread of its own process)."""
    from concurrent.futures import ProcessPoolExecutor

    from twolink_edu.algos.parallel import CTX

    check_limits(kw.get("cell_timeout", 60.0), kw.get("timeout", 600.0))
    jobs = jobs or max(1, (os.cpu_count() or 1))
    paths = [str(p) for p in notebooks]
    with ProcessPoolExecutor(
        max_workers=min(jobs, len(paths)), mp_context=CTX, initializer=_grading_worker, initargs=(os.getpid(),)
    ) as pool:
        futures = [pool.submit(_grade_or_problem, p, kw) for p in paths]
        reports = [f.result() for f in futures]
    for i, r in enumerate(reports):  # graded beside others, a tampering notebook marks them too: regrade alone
        if jobs > 1 and (r.problem or "").startswith(TAMPERED):
            reports[i] = _grade_or_problem(paths[i], kw)
    if csv_path is not None:
        write_csv(reports, Path(csv_path))
    return reports


def _grading_worker(parent: int) -> None:
    """A class-grading process: dies with its parent, and adopts what escapes a student's process."""
    from twolink_edu.algos.parallel import die_with_parent

    die_with_parent(parent)
    adopt_orphans()


def _grade_or_problem(path: str, kw: dict) -> Report:
    """One notebook's report; whatever goes wrong with it is its row's reason, never the class's end."""
    try:
        return grade(path, **kw)
    except GradingError as err:
        return Report(path, [], problem=str(err))
    except Exception as err:  # noqa: BLE001  (one notebook must not cost the others their grades)
        return Report(path, [], problem=f"grading failed ({type(err).__name__}: {one_line(err, 200)})")


CSV_FIRST, CSV_LAST = ["notebook", "exercise"], ["total", "possible", "reasons"]
"""The first and last columns of a class's CSV: a file that starts and ends its header so is one ``grade`` wrote."""


def check_csv_target(path: Path) -> None:
    """A one-line error now, before any grading, if ``path`` is not a file ``grade --csv`` may write.

    It may be new, or a CSV of grades written before (its header says so); anything else is the
    user's, and left as it is.
    """
    import csv

    if path.is_dir():
        raise ValueError(f"--csv {path} is a folder: give a file name, e.g. --csv {path / 'grades.csv'}")
    if not path.exists():
        return
    try:
        with path.open(newline="") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError, csv.Error):
        header = []
    if header[:2] != CSV_FIRST or header[-3:] != CSV_LAST:
        raise ValueError(
            f"--csv {path} exists and is not a CSV of grades that twolink-edu wrote: it is left as it is; "
            f"give a new file name, e.g. --csv {path.with_name(path.stem + '-grades.csv')}"
        )


def write_csv(reports: list[Report], path: Path) -> None:
    """One row per notebook, one column per question, the total, the possible points and the reasons."""
    import csv
    import io

    from twolink_edu.files import atomic_write

    check_csv_target(path)
    names = sorted({q.name for r in reports for q in r.questions}, key=_question_order)
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow([*CSV_FIRST, *names, *CSV_LAST])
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
