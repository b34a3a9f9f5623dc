"""The notebook and its tests: reading a handed-in notebook, finding and loading the tests, the cells to run."""

from __future__ import annotations

import ast
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from twolink_edu.grading.wire import one_line


class GradingError(ValueError):
    """The notebook cannot be graded at all (not found, not a notebook, no tests, bad limits)."""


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
        with warnings.catch_warnings():  # cells without an id (older Jupyter): nbformat's warning is not the user's
            warnings.filterwarnings("ignore", message="Cell is missing an id field")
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
    for path in sorted(tests.glob("q*.py"), key=lambda p: question_order(p.stem)):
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


def question_order(name: str) -> tuple[int, str]:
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
    from twolink_edu.grading.references import REFERENCES

    if exercise not in REFERENCES:
        raise GradingError(
            f"unknown exercise {exercise!r}: the course's exercises are {', '.join(REFERENCES)}; pass --exercise with "
            "one of them (or --tests DIR to grade with tests of your own)"
        )
    public = Path.cwd() / "exercises" / exercise / "tests"
    if public.is_dir():
        return public, f"the course's public tests in {public} (a practice grade: the instructor's adds hidden tests)"
    beside = notebook.parent / "tests"
    if beside.is_dir():
        return beside, f"{beside}, beside the notebook (a practice grade: tests a student can edit)"
    raise GradingError(
        f"no tests found for exercise {exercise!r}: a notebook is graded as the exercise its file is named after, so "
        "keep the name it was handed out with (e.g. 05_ddpg.ipynb) or pass --exercise NAME; and run from the course "
        "checkout (with solutions/ or exercises/), or pass --solutions DIR or --tests DIR"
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
