"""Make the student exercises from the masters: ``twolink-edu exercises`` (``--check`` to test they are current).

A master, ``solutions/NN_topic.ipynb``, is an otter-grader notebook (format v1): an
``ASSIGNMENT CONFIG`` cell, then questions with their solution and tests.  ``otter assign`` makes
of it the student notebook (solutions replaced by ``...``, tests by ``grader.check("qN")``) and
the test files; they are written to ``exercises/NN_topic/`` with their outputs cleared and their
cell ids numbered, so that the same master always gives the same files.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import shutil
import sys
import tempfile
import threading
from pathlib import Path

from twolink_edu.files import atomic_write, is_ours, link_on_the_way, locked, made_files, mark

ASSIGN_LOCK = threading.Lock()
"""otter assign changes the process's working directory (and this captures its stdout): one at a time, even
when gradings run in threads."""


def course_folders(root: str | Path | None = None) -> tuple[Path, Path]:
    """``(solutions, exercises)`` of the course checkout at ``root`` (default: the current folder).

    A clear error if ``root`` holds no ``solutions/`` with master notebooks: the commands that
    make or check exercises work on a course checkout, never on the installed package.
    """
    root = Path.cwd() if root is None else Path(root)
    solutions = root / "solutions"
    if not masters(solutions):
        raise ValueError(
            f"no master notebooks in {solutions}: run this from the root of a course checkout "
            "(the folder that holds solutions/ and exercises/), or pass --root DIR"
        )
    return solutions, root / "exercises"


def masters(solutions: Path) -> list[Path]:
    """The master notebooks, in chapter order."""
    return sorted(p for p in solutions.glob("*.ipynb") if not p.name.startswith("."))


def _normalise(path: Path) -> None:
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"cell-{i:02d}"
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
        cell.metadata.pop("execution", None)
    nbformat.write(nb, path)


def _files(folder: Path) -> dict[Path, bytes]:
    """The files under ``folder`` by relative path, leaving out hidden ones and caches (Jupyter's checkpoints)."""
    if not folder.is_dir():
        return {}
    return {
        p.relative_to(folder): p.read_bytes()
        for p in folder.rglob("*")
        if p.is_file() and not any(part.startswith((".", "__pycache__")) for part in p.relative_to(folder).parts)
    }


class _TempIn:
    """What otter assign's ``tempfile`` gives it: temporary folders inside ``folder``, which :func:`assign` removes."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def mkdtemp(self, *args, **kwargs) -> str:
        return tempfile.mkdtemp(*args, **{**kwargs, "dir": self.folder})


def assign(master: Path, out_dir: Path) -> dict[str, Path]:
    """Run ``otter assign`` on one master into ``out_dir``: returns the student and autograder folders."""
    from otter.assign import main as otter_assign
    from otter.assign import output as otter_output

    Path(out_dir).mkdir(parents=True, exist_ok=True)  # otter writes a copy of every test, hidden ones too, to a
    own_temp = Path(tempfile.mkdtemp(prefix=".otter-temp-", dir=out_dir))  # temporary folder it never removes: ours
    with ASSIGN_LOCK, contextlib.redirect_stdout(io.StringIO()) as log:
        system_temp, otter_output.tempfile = otter_output.tempfile, _TempIn(own_temp)
        try:
            otter_assign(str(master), str(out_dir), no_pdfs=True, no_run_tests=True)
        except Exception as err:
            raise ValueError(f"otter assign failed on {master.name}: {err}\n{log.getvalue()}") from err
        finally:
            otter_output.tempfile = system_temp
            shutil.rmtree(own_temp, ignore_errors=True)
    folders = {"student": out_dir / "student", "autograder": out_dir / "autograder"}
    for nb in out_dir.glob("*/*.ipynb"):
        _normalise(nb)
    return folders


def _set_aside(path: Path) -> Path:
    """Rename someone's ``path`` to a free name beside it (``NAME.mine.ipynb``, ``NAME.mine-2.ipynb``, ...)."""
    n, dest = 1, path.with_name(f"{path.stem}.mine{path.suffix}")
    while dest.exists() or dest.is_symlink():
        n += 1
        dest = path.with_name(f"{path.stem}.mine-{n}{path.suffix}")
    os.rename(path, dest)  # a link is renamed, never followed
    return dest


def build(solutions: Path, exercises: Path, force: bool = False, command: str = "twolink-edu exercises") -> list[Path]:
    """(Re)write ``exercises/`` from the masters; returns the exercise notebooks written.

    Only files twolink-edu made and nobody changed since are replaced: each exercise folder's marker
    lists the files an earlier build wrote with the SHA-256 of each, and a build removes those it no
    longer makes. A file there that differs from what the marker recorded (a student's answers, saved
    or run), a symbolic link, or any file the marker does not list is someone's: the build refuses
    before writing anything, unless ``force``, which first renames each such file to ``NAME.mine.ipynb``
    beside it (nothing is deleted). A student's other files (notes, Jupyter's checkpoints) stay. ``command``: how
    the refusal names the command that made it, for the one it suggests.
    """
    if exercises.is_symlink():
        raise ValueError(f"{exercises} is a symbolic link: it is left as it is; make the exercises in a folder")
    with locked(exercises, "folder for the exercises"), tempfile.TemporaryDirectory(prefix="twolink-assign-") as tmp:
        made = {m: assign(m, Path(tmp) / m.stem)["student"] for m in masters(solutions)}
        new = {
            m: {p.relative_to(d).as_posix(): p.read_bytes() for p in d.rglob("*") if p.is_file()}
            for m, d in made.items()
        }
        theirs = sorted({p for m, files in new.items() for rel, data in files.items()
                         if (p := _someones(exercises / m.stem, rel, data))})  # fmt: skip
        if theirs and not force:
            shown = ", ".join(str(p) for p in theirs[:3]) + (", ..." if len(theirs) > 3 else "")
            raise ValueError(
                f"{shown} {'has' if len(theirs) == 1 else 'have'} changed since twolink-edu made "
                f"{'it' if len(theirs) == 1 else 'them'} (someone's work, saved or run): nothing was written. "
                f"Keep the work and get a fresh copy with `{command} --force` (it renames each changed file or "
                f"link to a .mine name beside the new one: NAME.mine.ipynb, tests.mine), or move it elsewhere first"
            )
        for path in theirs:
            print(f"kept the changed {path} as {_set_aside(path)}", file=sys.stderr)
        written = []
        for master, files in new.items():
            target = exercises / master.stem
            known = made_files(target)
            for rel, data in files.items():
                atomic_write(target / rel, lambda f, data=data: f.write(data))
            for rel in set(known) - set(files):  # made by an earlier build, no longer made; kept if changed since
                if is_ours(target, rel):
                    (target / rel).unlink()
            hashes = {rel: hashlib.sha256(data).hexdigest() for rel, data in files.items()}
            mark(target, f"the exercise {master.stem}, made from {master.name} by `twolink-edu exercises`", hashes)
            written.append(target / master.name)
    return written


def _someones(folder: Path, rel: str, data: bytes) -> Path | None:
    """What writing ``data`` to ``folder/rel`` would replace of someone's, or None: a symbolic link on the way (the
    link itself), or a file there that the marker does not vouch for (changed since it was written, or never
    listed) and that differs from ``data``."""
    link = link_on_the_way(folder, rel)
    if link is not None:
        return link
    path = folder / rel
    return path if path.exists() and not is_ours(folder, rel) and path.read_bytes() != data else None


def stale(solutions: Path, exercises: Path) -> list[str]:
    """What differs between ``exercises/`` and what the masters give now (empty: up to date)."""
    problems = []
    with tempfile.TemporaryDirectory(prefix="twolink-assign-") as tmp:
        for master in masters(solutions):
            student = assign(master, Path(tmp) / master.stem)["student"]
            target = exercises / master.stem
            want, have = _files(student), _files(target)
            for rel in sorted(set(want) | set(have)):
                if rel not in have:
                    problems.append(f"exercises/{master.stem}/{rel} is missing")
                elif rel not in want:
                    problems.append(f"exercises/{master.stem}/{rel} is not made from any master")
                elif want[rel] != have[rel]:
                    problems.append(f"exercises/{master.stem}/{rel} differs from what {master.name} gives")
    known = {m.stem for m in masters(solutions)}
    if exercises.is_dir():
        for folder in sorted(p for p in exercises.iterdir() if p.is_dir() and not p.name.startswith(".")):
            if folder.name not in known:
                problems.append(f"exercises/{folder.name}/ has no master in solutions/")
    return problems
