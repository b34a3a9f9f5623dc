"""Writing files safely: a file is replaced whole or not at all, and nothing a user made is replaced.

:func:`atomic_write` writes into a temporary file beside the target and renames it over the
target, so an interrupted or failed write never leaves a half-written file behind.
:func:`own_folder` writes only into folders twolink-edu made (they carry the :data:`MARKER` file) or
new, empty ones; :func:`replace_folder` replaces only a folder whose marker lists every file in it.
The current folder, home and git checkouts are refused.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO


def atomic_write(path: str | Path, write: Callable[[BinaryIO], object], mode: int = 0o644) -> Path:
    """Call ``write(f)`` on a temporary binary file, then rename it to ``path`` (made readable by others)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, mode)  # mkstemp makes the file private
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


# --- folders we may write into ---------------------------------------------------------
MARKER = ".twolink-edu"
"""The file that marks a folder as made by twolink-edu: only such a folder (or an empty one) is ever replaced."""


class NotOurs(ValueError):
    """A folder or file that twolink-edu did not make: it is never replaced or deleted."""


def _marker(folder: str | Path) -> dict:
    """The record of ``folder``'s marker (empty if it has none, or one not written by twolink-edu)."""
    try:
        record = json.loads((Path(folder) / MARKER).read_text())
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) and record.get("made_by") == "twolink-edu" else {}


def made_by_us(folder: str | Path) -> bool:
    """Whether ``folder`` carries the marker of an earlier ``twolink-edu`` command."""
    return bool(_marker(folder))


def files_we_made(folder: str | Path) -> list[str]:
    """The files (relative paths) that the marker of ``folder`` lists as made by twolink-edu."""
    files = _marker(folder).get("files", [])
    inside = [f for f in files if isinstance(f, str) and f and not Path(f).is_absolute()]
    return [f for f in inside if ".." not in Path(f).parts]  # never a path outside the folder


def _files_in(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file() and p.name != MARKER)


def own_folder(folder: str | Path, what: str, option: str = "--out", example: str = "DIR", create: bool = True) -> Path:
    """Make ``folder`` ours to write ``what`` into (created and marked), or refuse in one line.

    A folder is ours when it does not exist yet, carries :data:`MARKER`, or holds nothing but folders
    that carry it (it is then marked, as are the folders made for it). The current
    folder, its parents, the home folder, a git checkout and a folder holding anything else are
    refused: nothing a user made is replaced. ``option`` names the option that chooses the folder.
    """
    folder = Path(folder)
    _refuse_special(folder, what, option, example)
    if folder.exists() and not folder.is_dir():
        raise NotOurs(f"{folder} is a file, not a folder: choose a folder for {what} with {option} DIR")
    if folder.is_dir() and not made_by_us(folder):
        foreign = sorted(p.name for p in folder.iterdir() if not (p.is_dir() and made_by_us(p)))
        if foreign:
            shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
            raise NotOurs(
                f"{folder} already holds files twolink-edu did not make ({shown}): it is left as it is; "
                f"choose a new or empty folder for {what}, e.g. {option} {example}"
            )
    made = [p for p in [folder, *folder.parents] if not p.exists()]
    folder.mkdir(parents=True, exist_ok=True)
    for p in made:  # the folders made for it are ours too (figures/ for figures/quick/)
        mark(p, what)
    if not made_by_us(folder):
        mark(folder, what)
    return folder


def mark(folder: str | Path, what: str, files: list[str] | None = None) -> None:
    """Write the marker that says ``folder`` holds ``what``, made by twolink-edu (and which ``files``, if given)."""
    from twolink_edu import __version__

    record = {"made_by": "twolink-edu", "what": what, "version": __version__, **({"files": files} if files else {})}
    atomic_write(Path(folder) / MARKER, lambda f: f.write(json.dumps(record).encode()))


def check_replaceable(folder: str | Path, what: str, option: str = "--out", example: str = "DIR") -> None:
    """A one-line :class:`NotOurs` unless :func:`replace_folder` may replace ``folder`` with ``what``.

    It may if it does not exist, is empty, or is ``what`` made by an earlier command whose marker
    lists every file it holds: a file added to it since (someone's notes) keeps it, as does a
    folder made for something else. Nothing is made or moved.
    """
    folder = Path(folder)
    _refuse_special(folder, what, option, example)
    if folder.exists() and not folder.is_dir():
        raise NotOurs(f"{folder} is a file, not a folder: choose a folder for {what} with {option} DIR")
    if not folder.is_dir() or not any(folder.iterdir()):
        return
    record = _marker(folder)
    if record.get("what") != what:
        foreign = sorted(p.name for p in folder.iterdir())
        shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        raise NotOurs(
            f"{folder} already holds files twolink-edu did not make for {what} ({shown}): it is left as it is; "
            f"choose a new or empty folder for {what}, e.g. {option} {example}"
        )
    added = sorted(set(_files_in(folder)) - set(files_we_made(folder)))
    if added:
        shown = ", ".join(added[:3]) + (", ..." if len(added) > 3 else "")
        raise NotOurs(
            f"{folder} holds files added since twolink-edu made it ({shown}): it is left as it is; move them "
            f"out of it, or choose a new or empty folder for {what}, e.g. {option} {example}"
        )


def replace_folder(
    staged: str | Path, folder: str | Path, what: str, option: str = "--out", example: str = "DIR"
) -> Path:
    """Put the finished folder ``staged`` in place of ``folder``, if :func:`check_replaceable` allows it.

    The new folder's marker lists every file in it, so that the next build knows what it may
    remove. ``staged`` is first moved beside ``folder`` (a copy, if it is on another disk), then the
    two are swapped by renames: ``folder`` is the old one or the new one, never half of either.
    """
    folder, staged = Path(folder), Path(staged)
    check_replaceable(folder, what, option, example)
    mark(staged, what, _files_in(staged))
    folder.mkdir(parents=True, exist_ok=True)
    new, old = (folder.with_name(f".{folder.name}.{kind}-{os.getpid()}") for kind in ("new", "old"))
    shutil.move(str(staged), str(new))
    os.replace(folder, old)
    os.replace(new, folder)
    _remove_ours(old)
    return folder


def _remove_ours(folder: Path) -> None:
    """Delete the files ``folder``'s marker lists, the marker, and the folders left empty; anything else (a file
    added since :func:`check_replaceable` looked) keeps ``folder`` where it is, and says so."""
    for name in [*files_we_made(folder), MARKER]:
        (folder / name).unlink(missing_ok=True)
    for sub in sorted((p for p in folder.rglob("*") if p.is_dir()), key=lambda p: len(p.parts), reverse=True):
        with contextlib.suppress(OSError):  # not empty: someone's files, kept
            sub.rmdir()
    try:
        folder.rmdir()
    except OSError:
        print(f"kept {folder}: it holds files twolink-edu did not make", file=sys.stderr)


def _refuse_special(folder: Path, what: str, option: str, example: str) -> None:
    where = folder.resolve()
    here = Path.cwd().resolve()
    if where == here or where in here.parents:
        which = "the current folder" if where == here else "a folder that holds the current one"
        raise NotOurs(f"{option} {folder} is {which}: choose a folder of its own for {what}, e.g. {option} {example}")
    if where == Path.home().resolve():
        raise NotOurs(f"{option} {folder} is your home folder: choose a folder of its own for {what}")
    if (where / ".git").exists():
        raise NotOurs(f"{option} {folder} is a git checkout: choose a folder of its own for {what}")


def read_record(path: str | Path, schema: str, what: str, remedy: str) -> dict:
    """A JSON record of the given ``schema`` from ``path``; one clear error, saying to run ``remedy``, if it is
    missing, damaged or of another kind."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise ValueError(f"{path} is not a readable {what} ({err}); make one with {remedy}") from None
    found = record.get("schema") if isinstance(record, dict) else None
    if found != schema:
        raise ValueError(f"{path} is not a {what} of this version (its schema is {found!r}, this version reads "
                         f"{schema!r}); make one with {remedy}")  # fmt: skip
    return record


def write_record(path: str | Path, record: dict) -> Path:
    """Write a JSON record whole or not at all (:func:`atomic_write`)."""
    return atomic_write(path, lambda f: f.write((json.dumps(record, indent=1) + "\n").encode()))
