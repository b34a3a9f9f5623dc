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
import shlex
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

    The files are written by :func:`put`, which replaces only what twolink-edu made and nobody changed since.
    ``command``: how the refusal names the command that made it, for the one it suggests.
    """
    with tempfile.TemporaryDirectory(prefix="twolink-assign-") as tmp:
        made = {m.stem: assign(m, Path(tmp) / m.stem)["student"] for m in masters(solutions)}
        new = {stem: {p.relative_to(d).as_posix(): p.read_bytes() for p in d.rglob("*") if p.is_file()}
               for stem, d in made.items()}  # fmt: skip
        return put(new, exercises, force, command, "the exercise {stem}, made from {stem}.ipynb by `twolink-edu "
                   "exercises`")  # fmt: skip


def shipped() -> Path:
    """The student exercises this installation carries: the course's ``exercises/`` as ``twolink-edu exercises`` made
    it, shipped as the package data ``twolink_edu.exercises`` (found without importing it). One clear error if this
    installation has none (the package run from a folder on the path, not installed)."""
    import importlib.util

    spec = importlib.util.find_spec("twolink_edu.exercises")
    folders = list(spec.submodule_search_locations or []) if spec else []
    if not folders:
        raise ValueError(
            "this installation of twolink-edu carries no exercises: install the package (pip install -e . in a "
            "course checkout, or its wheel) and run this again"
        )
    return Path(folders[0])


def shipped_files(source: Path) -> dict[str, dict[str, bytes]]:
    """The exercises in ``source`` (:func:`shipped`) by name: the files each folder's marker lists, unchanged since
    ``twolink-edu exercises`` made them (never a grader's log or a run's outputs beside them); a clear error if one
    was changed or is missing."""
    found = {}
    for folder in sorted(p for p in source.iterdir() if p.is_dir() and not p.is_symlink() and made_files(p)):
        changed = [rel for rel in made_files(folder) if not is_ours(folder, rel)]
        if changed:
            raise ValueError(
                f"the exercises this installation carries were changed since twolink-edu made them "
                f"({folder / changed[0]}): make them again with `twolink-edu exercises` in the course checkout, "
                "or reinstall twolink-edu"
            )
        found[folder.name] = {rel: (folder / rel).read_bytes() for rel in made_files(folder)}
    if not found:
        raise ValueError(f"no exercises in {source}: reinstall twolink-edu")
    return found


def put_into(into: Path, force: bool = False) -> list[Path]:
    """Put the exercises this installation carries into the course folder ``into`` (``twolink-edu exercises --into
    DIR``); returns the exercise notebooks written (none if every one there is up to date).

    Nothing of the package's source tree is read, only its package data; started work in ``into`` is kept
    (:func:`put`).
    """
    source = shipped()
    if into.exists() and into.resolve() == source.resolve():
        raise ValueError(f"{into} is the folder this installation's exercises ship from: choose a course folder "
                         "of your own, e.g. --into course")  # fmt: skip
    command = f"twolink-edu exercises --into {shlex.quote(str(into))}"
    return put(shipped_files(source), into, force, command, "the exercise {stem}, put here by `" + command + "`")


def put(new: dict[str, dict[str, bytes]], exercises: Path, force: bool, command: str, what: str) -> list[Path]:
    """Write each exercise ``new[stem]`` (relative path -> bytes) into ``exercises/stem/``; returns the notebooks of
    the exercises where anything was written.

    Only files twolink-edu made and nobody changed since are replaced: each exercise folder's marker lists
    the files an earlier command wrote with the SHA-256 of each, and one removes those it no longer makes. A file
    there that differs from what the marker recorded (a student's answers, saved or run), a symbolic link on the
    way (an exercise's folder itself included), or any file the marker does not list is someone's: nothing is
    written, unless ``force``, which first renames each such file or link to ``NAME.mine.ipynb`` beside it (nothing
    is deleted). A student's other files (notes, Jupyter's checkpoints) stay; a file already as it should be is left
    as it is. ``command``: how the refusal names the command, for the one it suggests; ``what``: the markers'
    description (``{stem}``: the exercise's name).
    """
    if exercises.is_symlink():
        raise ValueError(f"{exercises} is a symbolic link: it is left as it is; make the exercises in a folder")
    if exercises.exists() and not exercises.is_dir():
        raise ValueError(f"{exercises} is a file, not a folder: choose a folder for the exercises")
    with locked(exercises, "folder for the exercises"):
        theirs = sorted({p for stem, files in new.items() for rel, data in files.items()
                         if (p := _someones(exercises, stem, rel, data))})  # fmt: skip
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
        for stem, files in new.items():
            target = exercises / stem
            known = made_files(target)
            hashes = {rel: hashlib.sha256(data).hexdigest() for rel, data in files.items()}
            fresh = [rel for rel, data in files.items() if not (is_ours(target, rel) and known[rel] == hashes[rel])]
            for rel in fresh:
                atomic_write(target / rel, lambda f, data=files[rel]: f.write(data))
            gone = [rel for rel in set(known) - set(files) if is_ours(target, rel)]
            for rel in gone:  # made by an earlier command, no longer made; kept if changed since
                (target / rel).unlink()
            if fresh or gone or known != hashes:
                mark(target, what.format(stem=stem), hashes)
                written.append(target / f"{stem}.ipynb")
    return written


def _someones(exercises: Path, stem: str, rel: str, data: bytes) -> Path | None:
    """What writing ``data`` to ``exercises/stem/rel`` would replace of someone's, or None: a symbolic link on the way
    from ``exercises`` (the link itself), or a file there that the marker of ``exercises/stem`` does not vouch for
    (changed since it was written, or never listed) and that differs from ``data``."""
    link = link_on_the_way(exercises, f"{stem}/{rel}")
    if link is not None:
        return link
    folder = exercises / stem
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
