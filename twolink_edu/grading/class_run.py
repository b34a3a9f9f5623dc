"""A class: many notebooks graded in parallel processes into one CSV of grades."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

from twolink_edu.grading.grade import check_limits, grade
from twolink_edu.grading.guard import TAMPERED
from twolink_edu.grading.notebook import GradingError, question_order
from twolink_edu.grading.report import Report
from twolink_edu.grading.wire import one_line
from twolink_edu.processes import adopt_orphans

WORKER_ATTEMPTS = 2
"""How many grading processes a notebook may cost: one that dies is replaced and the notebook graded again, once."""


def grade_class(
    notebooks: list[str | os.PathLike], csv_path: str | os.PathLike | None = None, jobs: int | None = None, **kw: Any
) -> list[Report]:
    """Grade many notebooks in ``jobs`` parallel grading processes; one row each, whatever happens to the others.

    A class is graded in the operating system's sandbox only (``isolate`` defaults to True here; False
    goes without, on the user's word).  A grading process that dies is replaced and its notebook graded
    again in a fresh one; a second death is that notebook's row, with the reason.  The environment the
    grader runs from is checked before the first grading and before the CSV is written.
    """
    from twolink_edu.grading.grade import choose_isolation
    from twolink_edu.grading.guard import EnvironmentCheck

    check_limits(kw.get("cell_timeout", 60.0), kw.get("timeout", 600.0))
    kw = {**kw, "isolate": kw.get("isolate") is not False}  # required, unless turned off by name
    choose_isolation(kw["isolate"])  # refused now, before any grading, if the sandbox is required and missing
    jobs = jobs or max(1, (os.cpu_count() or 1))
    paths = [str(p) for p in notebooks]
    environment = EnvironmentCheck([Path(kw["solutions"])] if kw.get("solutions") else [Path.cwd() / "solutions"])
    reports = grade_in_workers(paths, kw, min(jobs, len(paths)))
    changed = environment.changed()
    if changed:
        raise GradingError(
            f"the files the grader runs from changed during the class run ({', '.join(changed[:3])}): no grades "
            "written; reinstall the package and grade again"
        )
    for i, r in enumerate(reports):  # graded beside others, a tampering notebook marks them too: regrade alone
        if jobs > 1 and (r.problem or "").startswith(TAMPERED):
            reports[i] = _grade_or_problem(paths[i], kw)
    if csv_path is not None:
        write_csv(reports, Path(csv_path))
    return reports


def grade_in_workers(paths: list[str], kw: dict, jobs: int = 1) -> list[Report]:
    """The reports of ``paths`` (``grade(path, **kw)`` each), graded by ``jobs`` worker processes, each replaced if
    it dies; a notebook whose grading kills two of them gets a report that says so.  Each worker grades in a
    temporary folder made here, removed here when it ends (a worker killed mid-way cannot remove its own)."""
    from multiprocessing.connection import wait

    from twolink_edu.processes import CTX

    reports: list[Report | None] = [None] * len(paths)
    tries = [0] * len(paths)
    pending = list(range(len(paths)))
    workers: dict[Any, tuple[Any, int | None]] = {}  # connection -> (process, the notebook it grades)
    folders: dict[Any, str] = {}  # connection -> the worker's temporary folder
    try:
        while pending or any(i is not None for _, i in workers.values()):
            for conn, (proc, i) in list(workers.items()):
                if i is None and pending:  # an idle worker takes the next notebook
                    try:
                        conn.send(paths[pending[0]])
                    except OSError:  # it died between notebooks: replaced below, the notebook not yet tried
                        _retire(workers, folders, conn)
                        continue
                    i = pending.pop(0)
                    tries[i] += 1
                    workers[conn] = (proc, i)
            while len(workers) < jobs and pending:
                ours, theirs = CTX.Pipe()
                folders[ours] = tempfile.mkdtemp(prefix="twolink-class-")
                proc = CTX.Process(
                    target=_grading_worker, args=(theirs, os.getpid(), {**kw, "temp_root": folders[ours]}), daemon=True
                )
                proc.start()
                theirs.close()
                workers[ours] = (proc, None)
                break  # handed a notebook at the top of the loop
            else:
                busy = [c for c, (_, i) in workers.items() if i is not None]
                for conn in wait(busy, timeout=1.0):
                    proc, i = workers[conn]
                    try:
                        reports[i] = conn.recv()
                        workers[conn] = (proc, None)
                    except (EOFError, OSError):  # the worker died with the notebook: replace it, grade it again
                        _retire(workers, folders, conn)
                        if tries[i] < WORKER_ATTEMPTS:
                            pending.insert(0, i)
                        else:
                            reports[i] = _died(paths[i], kw, tries[i], proc.exitcode)
    finally:
        for conn, (proc, _) in workers.items():
            with contextlib.suppress(OSError):
                conn.send(None)
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
            shutil.rmtree(folders.pop(conn), ignore_errors=True)
    return [r for r in reports if r is not None]


def _retire(workers: dict, folders: dict, conn) -> None:
    """Forget a dead worker: reap it and remove its temporary folder."""
    proc, _ = workers.pop(conn)
    proc.join(timeout=5)
    shutil.rmtree(folders.pop(conn), ignore_errors=True)


def _died(path: str, kw: dict, times: int, code: int | None) -> Report:
    """The report of a notebook whose grading killed the grading process ``times`` times."""
    from twolink_edu.grading import isolation
    from twolink_edu.grading.notebook import exercise_of

    sandboxed = kw.get("isolate") is not False and isolation.available().on
    why = (
        "grade it alone to see its cells' errors"
        if sandboxed
        else "its code stops the process that grades it, which it could not do in the operating system's sandbox"
    )
    try:
        exercise = exercise_of(Path(path), kw.get("exercise"))
    except GradingError:
        exercise = ""
    problem = f"the grading process died {times} times grading this notebook (exit code {code}): not graded; {why}"
    return Report(path, [], exercise=exercise, problem=problem)


def _grading_worker(conn, parent: int, kw: dict) -> None:
    """A class-grading process: dies with its parent, adopts what escapes a student's process, grades what it gets."""
    from twolink_edu.processes import die_with_parent

    die_with_parent(parent)
    adopt_orphans()
    while (path := conn.recv()) is not None:
        conn.send(_grade_or_problem(path, kw))


def _grade_or_problem(path: str, kw: dict) -> Report:
    """One notebook's report; whatever goes wrong with it is its row's reason, never the class's end."""
    try:
        return grade(path, **kw)
    except GradingError as err:
        return Report(path, [], problem=str(err))
    except Exception as err:  # noqa: BLE001  (one notebook must not cost the others their grades)
        return Report(path, [], problem=f"grading failed ({type(err).__name__}: {one_line(err, 200)})")


CSV_FIRST, CSV_LAST = ["notebook", "exercise"], ["total", "possible", "reasons"]
SEED_COLUMN = "hidden seed"
"""The columns every grades CSV has: the notebook and exercise first, the hidden tests' seed and the totals last."""


def _read_grades(path: Path) -> tuple[list[str], list[dict[str, str]]] | None:
    """The header and rows of a grades CSV written before, or None where ``path`` is not one (or is missing)."""
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, [])
            rows = [dict(zip(header, row, strict=False)) for row in reader if row]
    except (OSError, UnicodeDecodeError, csv.Error):
        return None
    ours = (
        header[:2] == CSV_FIRST
        and all(c in header for c in [SEED_COLUMN, *CSV_LAST])
        and len(set(header)) == len(header)
    )
    return (header, rows) if ours else None


def check_csv_target(path: Path) -> None:
    """A one-line error now, before any grading, if ``path`` is not a file ``grade --csv`` may write.

    It may be new, or a CSV of grades written before (its header says so, columns added by hand
    included); anything else is the user's, and left as it is.
    """
    if path.is_dir():
        raise ValueError(f"--csv {path} is a folder: give a file name, e.g. --csv {path / 'grades.csv'}")
    if path.is_symlink():
        raise ValueError(f"--csv {path} is a symbolic link: it is left as it is; give the file itself, or a new name")
    if path.exists() and _read_grades(path) is None:
        raise ValueError(
            f"--csv {path} exists and is not a CSV of grades that twolink-edu wrote: it is left as it is; "
            f"give a new file name, e.g. --csv {path.with_name(path.stem + '-grades.csv')}"
        )


def write_csv(reports: list[Report], path: Path) -> None:
    """One row per notebook: a column per question, the hidden tests' seed (``grade --seed`` grades with the same
    inputs again), the total, the possible points and the reasons.

    Into a grades CSV written before, the rows of the notebooks graded now are updated in place and
    every other row and column is kept: rows and columns an instructor added by hand, and the rows of
    other class sections graded into it before. The file is locked while it is read and written.
    """
    from twolink_edu.files import atomic_write, locked

    check_csv_target(path)
    with locked(path, "--csv file"):
        header, rows = _read_grades(path) if path.exists() else ([*CSV_FIRST, SEED_COLUMN, *CSV_LAST], [])
        names = sorted({q.name for r in reports for q in r.questions}, key=question_order)
        header = _with_questions(header, names)
        by_notebook = {row.get("notebook"): row for row in rows}
        for r in reports:
            row = by_notebook.get(r.notebook)
            if row is None:
                row = by_notebook[r.notebook] = {}
                rows.append(row)
            row.update(_grade_cells(r, [c for c in header if _is_question(c)]))
        out = io.StringIO()
        writer = csv.writer(out)
        writer.writerow(header)
        for row in rows:
            writer.writerow([row.get(c, "") for c in header])
        atomic_write(path, lambda f: f.write(out.getvalue().encode()))


def _is_question(column: str) -> bool:
    return column[:1] == "q" and column[1:].isdigit()


def _with_questions(header: list[str], names: list[str]) -> list[str]:
    """``header`` with a column for each question in ``names`` it lacks, in question order before the seed."""
    missing = [n for n in names if n not in header]
    if not missing:
        return header
    questions = sorted([c for c in header if _is_question(c)] + missing, key=question_order)
    rest = [c for c in header if not _is_question(c)]
    at = rest.index(SEED_COLUMN)
    return rest[:at] + questions + rest[at:]


def _grade_cells(r: Report, questions: list[str]) -> dict[str, str]:
    """The cells of report ``r``'s row, by column: every question column (empty where it has no such question)."""
    scores = {q.name: q.score for q in r.questions}
    reasons = [f"not isolated: {r.isolation}"] if r.isolation else []
    reasons += [r.problem] if r.problem else []
    reasons += [f"{q.name}: {f}" for q in r.questions for f in q.failures[:1]]
    return {
        "notebook": r.notebook,
        "exercise": r.exercise,
        **{n: f"{scores[n]:g}" if n in scores else "" for n in questions},
        SEED_COLUMN: "" if r.seed is None else str(r.seed),
        "total": f"{r.score:g}",
        "possible": f"{r.possible:g}",
        "reasons": one_line(" | ".join(reasons), 2000),
    }
