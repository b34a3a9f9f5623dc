"""Grade one exercise notebook with otter-grader: ``twolink-edu grade NOTEBOOK``.

The student's file is only read.  A copy runs in a temporary folder, in a child process, with
otter's grading preprocessor and the tests of the exercise (``exercises/<name>/tests/``):

* every cell may run at most ``cell_timeout`` seconds (then it is interrupted and the rest run on);
* every call of a student's function inside a test at most ``checks.TIME_LIMIT`` seconds;
* the whole grading at most ``timeout`` seconds (then the child is killed and every question
  not graded scores 0 with that reason);
* errors in cells (a syntax error, an exception) do not stop the run: they are listed in the report,
  and the tests of the questions they break fail with "not defined" or the exception.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

RESULTS = "results.json"


class GradingError(ValueError):
    """The notebook cannot be graded at all (not found, not a notebook, no tests)."""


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
    """Set when grading stopped early (time limit, a crash of the kernel)."""

    @property
    def score(self) -> float:
        return sum(q.score for q in self.questions)

    @property
    def possible(self) -> float:
        return sum(q.possible for q in self.questions)

    def text(self, verbose: bool = True) -> str:
        """The report as a student reads it."""
        lines = [f"Grading {self.notebook}"]
        if self.problem:
            lines.append(f"!! {self.problem}")
        for err in self.cell_errors:
            lines.append(f"!! {err}")
        for q in self.questions:
            mark = "passed" if q.score == q.possible and not q.failures else "FAILED"
            lines.append(f"{q.name}: {q.score:g} / {q.possible:g}  {mark}")
            if verbose:
                for failure in q.failures:
                    lines.extend("    " + line for line in failure.splitlines())
        lines.append(f"Total: {self.score:g} / {self.possible:g}")
        return "\n".join(lines)


def read_notebook(path: Path):
    """The notebook at ``path``, or a :class:`GradingError` saying what is wrong with the file."""
    import nbformat

    if not path.is_file():
        raise GradingError(f"{path}: no such file; give the path of an exercise notebook (.ipynb)")
    try:
        nb = nbformat.read(path, as_version=4)
    except Exception as err:  # nbformat raises several kinds for a damaged file
        raise GradingError(
            f"{path} is not a readable notebook ({type(err).__name__}: {err}); if you edited it outside "
            "Jupyter, restore it from exercises/ or your last good copy"
        ) from err
    return nb


def find_tests(nb, path: Path) -> Path:
    """The tests of the exercise: ``exercises/<assignment name>/tests`` under the current folder, else beside it."""
    name = nb.metadata.get("otter", {}).get("assignment_name")
    candidates = ([Path.cwd() / "exercises" / name / "tests"] if name else []) + [path.parent / "tests"]
    for tests in candidates:
        if tests.is_dir() and any(tests.glob("*.py")):
            return tests
    raise GradingError(
        f"no tests found for {path} (looked in {', '.join(str(c) for c in candidates)}); grade a notebook "
        "from exercises/, or pass --tests"
    )


def grade(
    notebook: str | os.PathLike,
    tests_dir: str | os.PathLike | None = None,
    cell_timeout: float = 60.0,
    timeout: float = 600.0,
) -> Report:
    """Grade ``notebook`` against its exercise's tests; never modifies the notebook."""
    path = Path(notebook)
    nb = read_notebook(path)
    tests = Path(tests_dir) if tests_dir else find_tests(nb, path)
    if not tests.is_dir():
        raise GradingError(f"{tests}: no such folder of tests")
    names = sorted((p.stem for p in tests.glob("*.py") if p.name != "__init__.py"), key=_question_order)
    if not names:
        raise GradingError(f"{tests} holds no test files")
    with tempfile.TemporaryDirectory(prefix="twolink-grade-") as work_dir:
        work = Path(work_dir)
        names_used = {path.name, *_init_cell_names(nb)}  # otter's init cell opens the notebook by name
        for name in names_used:
            shutil.copyfile(path, work / name)
        shutil.copytree(tests, work / "tests")
        problem = _run_child(work, path.name, cell_timeout, timeout)
        results = _read_results(work / RESULTS)
    if results is None:
        problem = problem or "grading stopped before the tests ran"
        return Report(
            str(path), [QuestionResult(n, 0.0, _possible(tests / f"{n}.py"), [problem]) for n in names], [], problem
        )
    questions = [QuestionResult(**q) for q in results["questions"]]
    graded = {q.name for q in questions}
    for n in names:  # a question whose tests could not even be loaded still appears, with 0
        if n not in graded:
            questions.append(QuestionResult(n, 0.0, _possible(tests / f"{n}.py"), ["its tests did not run"]))
    questions.sort(key=lambda q: _question_order(q.name))
    return Report(str(path), questions, results["cell_errors"], problem or results.get("problem"))


def _question_order(name: str) -> tuple[int, str]:
    return len(name), name  # q2 before q10


def _init_cell_names(nb) -> list[str]:
    import re

    return [
        m.group(1)
        for cell in nb.cells
        if cell.cell_type == "code"
        for m in re.finditer(r"otter\.Notebook\(\s*[\"']([^\"'/\\]+\.ipynb)[\"']", cell.source)
    ]


def _possible(test_file: Path) -> float:
    try:
        from otter.test_files.exception_test import ExceptionTestFile

        return float(ExceptionTestFile.from_file(str(test_file)).possible)
    except Exception:  # a broken test file: the question still shows, worth 0
        return 0.0


def _read_results(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _run_child(work: Path, submission: str, cell_timeout: float, timeout: float) -> str | None:
    """Run the grading in a child process (its own session, so it can be stopped with its kernel)."""
    cmd = [sys.executable, "-m", "twolink_edu.grading.grade", str(work), submission, str(cell_timeout)]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        cmd, cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _stop(proc)
        return f"grading took longer than {timeout:g} s and was stopped: look for a loop that never ends"
    except BaseException:  # Ctrl-C, say: nothing of the grading may outlive it
        _stop(proc)
        raise
    finally:
        if proc.poll() is None:
            _stop(proc)
    if proc.returncode != 0:
        tail = out.decode(errors="replace").strip().splitlines()[-5:]
        return f"the grading process failed (exit code {proc.returncode}): " + " | ".join(tail)
    return None


def _stop(proc: subprocess.Popen) -> None:
    """Stop the grading child and everything under it (its kernel runs in a session of its own).

    The child is a subreaper (see :func:`_adopt_orphans`), so processes started under it stay
    its descendants even when their parent exits; they are listed before any is signalled.
    """
    import psutil

    try:
        tree = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        tree = []
    for p in tree:
        with contextlib.suppress(psutil.Error):
            p.terminate()
    _, alive = psutil.wait_procs(tree, timeout=5)
    for p in alive:
        with contextlib.suppress(psutil.Error):
            p.kill()
    psutil.wait_procs(alive, timeout=10)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


PR_SET_CHILD_SUBREAPER = 36


def _adopt_orphans() -> None:
    """Make this process a subreaper (Linux): orphaned descendants are re-parented to it, not to init.

    Then the kernel and anything it starts remain under the grading child, where :func:`_stop`
    finds them.  Elsewhere this does nothing; the process-tree kill still reaches live children.
    """
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)


# --- the child process -----------------------------------------------------------------
def _execute(work: Path, submission: str, cell_timeout: float) -> None:
    """Execute ``work/<submission>`` under otter's grading preprocessor; write ``work/results.json``."""
    import nbformat
    from nbconvert.preprocessors import ExecutePreprocessor
    from otter.execute.logging import start_server
    from otter.execute.preprocessor import GradingPreprocessor
    from traitlets.config import Config

    _adopt_orphans()
    nb = nbformat.read(work / submission, as_version=4)
    pickle_path = work / "results.pkl"
    c = Config()
    c.GradingPreprocessor.cwd = str(work)
    c.GradingPreprocessor.test_dir = str(work / "tests")
    c.GradingPreprocessor.tests_glob = sorted(str(p) for p in (work / "tests").glob("*.py"))
    c.GradingPreprocessor.results_path = str(pickle_path)
    c.GradingPreprocessor.force_python3_kernel = True
    c.GradingPreprocessor.seed = None  # the traits' defaults (0, "") would prepend "= 0" to every cell
    c.GradingPreprocessor.seed_variable = None
    c.GradingPreprocessor.otter_log = None
    c.GradingPreprocessor.variables = None
    c.ExecutePreprocessor.allow_errors = True
    c.ExecutePreprocessor.timeout = int(cell_timeout)
    c.ExecutePreprocessor.interrupt_on_timeout = True
    (host, port), stop_server = start_server()
    c.GradingPreprocessor.logging_server_host = host
    c.GradingPreprocessor.logging_server_port = port
    gp = GradingPreprocessor(config=c)
    try:
        nb, _ = gp.preprocess(nb)
        n_added = 2  # otter puts its init cell and the sys.path cell first
        try:
            executed, _ = ExecutePreprocessor(config=c).preprocess(nb, {"metadata": {"path": str(work)}})
            problem = None
        except Exception as err:  # a dead kernel, say: report what ran
            executed, problem = nb, f"the notebook's kernel stopped: {type(err).__name__}: {err}"
    finally:
        stop_server()
        gp.cleanup()
    questions = _questions(pickle_path)
    cell_errors = []
    for i, cell in enumerate(executed.cells[n_added:-1], start=1):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                what = (
                    "ran too long and was interrupted"
                    if out.get("ename") == "KeyboardInterrupt"
                    else (f"raised {out.get('ename')}: {out.get('evalue')}")
                )
                first = (cell.source.strip().splitlines() or [""])[0][:60]
                cell_errors.append(f"cell {i} ({first!r}) {what}")
    tmp = work / (RESULTS + ".tmp")
    tmp.write_text(json.dumps({"questions": questions, "cell_errors": cell_errors, "problem": problem}))
    tmp.replace(work / RESULTS)


def _questions(pickle_path: Path) -> list[dict]:
    import pickle

    try:
        with open(pickle_path, "rb") as f:
            results = pickle.load(f)
    except Exception:
        return []
    questions = []
    for name, tf in results.results.items():
        failures = [r.message for r in tf.test_case_results if not r.passed]
        questions.append(asdict(QuestionResult(name, float(tf.score), float(tf.possible), failures)))
    return questions


if __name__ == "__main__":
    _execute(Path(sys.argv[1]), sys.argv[2], float(sys.argv[3]))
