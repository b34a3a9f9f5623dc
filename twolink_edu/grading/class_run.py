"""A class: many notebooks graded in parallel processes into one CSV of grades."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from twolink_edu.grading.grade import check_limits, grade
from twolink_edu.grading.guard import TAMPERED
from twolink_edu.grading.notebook import GradingError, question_order
from twolink_edu.grading.report import Report
from twolink_edu.grading.wire import one_line
from twolink_edu.processes import adopt_orphans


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
    from twolink_edu.processes import die_with_parent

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
    names = sorted({q.name for r in reports for q in r.questions}, key=question_order)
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
