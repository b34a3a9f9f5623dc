"""The files grading relies on, checked before a grade is written."""

from __future__ import annotations

import contextlib
import importlib.machinery
import os
import sys
from pathlib import Path

TAMPERED = "the notebook's code changed files the grader relies on"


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

    def __init__(self, folders: list[Path], undo: bool = True) -> None:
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
        self.site_dirs = [Path(d) for d in [*site.getsitepackages(), site.getusersitepackages()] if Path(d).is_dir()]
        for d in self.site_dirs:
            for pattern in self.STARTUP:
                for f in d.glob(pattern):
                    self.files[f] = f.read_bytes()
        self.roots = [package, *folders]
        self.undo = undo
        """Put changed files back and remove new ones (False in the sandbox, where no student can write here:
        a change is then someone else's, reported and left alone)."""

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
                    if not self.undo:
                        continue
                    f.parent.mkdir(parents=True, exist_ok=True)
                    f.write_bytes(data)
        for f in sorted(self._now() - set(self.files)):
            if f.suffix == ".pyc" and f.parent.name == "__pycache__":
                continue  # Python's own cache of a module imported after the snapshot, in a cache folder made before
                # it or since (a process that writes no caches, PYTHONDONTWRITEBYTECODE, leaves none): checked below
            touched.append(f"{f} (new: removed)" if self.undo else f"{f} (new)")
            if self.undo:
                with contextlib.suppress(OSError):
                    f.unlink()
        for f in sorted(self._now() - set(self.files)):  # a cache written by this process is the module's own
            if f.suffix == ".pyc" and not _cache_matches_source(f):
                touched.append(f"{f} (a forged cache: removed)")
                with contextlib.suppress(OSError):
                    if self.undo:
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


class EnvironmentCheck:
    """Every file of the environment the grader runs from, by size and modification time: :meth:`changed` says what
    differs now (changed, new or removed).

    Watched whole: the package and ``extra`` (the instructor's masters).  Of each other folder on ``sys.path`` (the
    site folders, a course folder the grader was started in), what an import reads: modules, caches, extensions and
    ``.pth`` files, the files of a regular package's folders an import can name (its data) and the installed
    distributions' metadata (their entry points).  A notebook, a log, a hidden file or a note written beside them, or
    in a folder no import can name (an exercise's ``01_two_link_arm/``), is not the grader's.
    """

    def __init__(self, extra: list[Path] | None = None) -> None:
        import twolink_edu

        whole = {Path(twolink_edu.__file__).parent, *(extra or [])}
        path = {Path(p) for p in sys.path if p and os.path.isabs(p)}
        found = {r.resolve(): r in whole for r in path | whole if r.is_dir()}
        self.roots = {r: w for r, w in found.items() if not any(r != o and r.is_relative_to(o) for o in found)}
        self.files = self._stat()

    def _stat(self) -> dict[str, tuple[int, int]]:
        found: dict[str, tuple[int, int]] = {}
        stack = [(str(r), whole, False) for r, whole in self.roots.items()]
        while stack:
            folder, whole, package = stack.pop()
            try:
                entries = list(os.scandir(folder))
            except OSError:
                continue
            package = package or any(e.name == "__init__.py" for e in entries) or folder.endswith(_METADATA)
            for entry in entries:
                seen = whole or (not entry.name.startswith(".") and (package or entry.name.endswith(_IMPORTED)))
                try:
                    if entry.is_dir(follow_symlinks=False):
                        if whole or _importable_folder(entry.name):
                            stack.append((entry.path, whole, package))
                    elif seen:
                        st = entry.stat(follow_symlinks=False)
                        found[entry.path] = (st.st_size, st.st_mtime_ns)
                except OSError:
                    continue
        return found

    def changed(self) -> list[str]:
        now = self._stat()
        differ = (f for f in self.files.keys() | now.keys() if self.files.get(f) != now.get(f))
        return sorted(f for f in differ if not (f in now and _own_cache(Path(f))))


_METADATA = (".dist-info", ".egg-info")
_IMPORTED = (*importlib.machinery.all_suffixes(), ".pth", ".egg-link", ".zip", ".egg")


def _importable_folder(name: str) -> bool:
    """A folder an import can enter (a package, a namespace package, a cache) or a distribution's metadata."""
    return name.isidentifier() or name.endswith(_METADATA)


def _own_cache(f: Path) -> bool:
    """A ``__pycache__`` file (new, or written anew) that compiling its module's source gives: Python's own, written by
    an import (of this process or any other that runs from the same environment); or one whose name no import reads
    (pytest's rewritten test modules, say)."""
    import importlib.util

    if f.suffix != ".pyc" or f.parent.name != "__pycache__":
        return False
    try:
        importlib.util.source_from_cache(str(f))
    except ValueError:
        return True  # not a name the interpreter loads a module from
    return _cache_matches_source(f)
