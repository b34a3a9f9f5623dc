"""Writing files safely: a file is replaced whole or not at all, and nothing a user made is replaced.

:func:`atomic_write` writes into a temporary file beside the target and renames it over the
target, so an interrupted or failed write never leaves a half-written file behind.
:func:`own_folder` writes only into folders twolink-edu made (they carry the :data:`MARKER` file) or
new, empty ones, and :func:`write_owned` replaces there only a file it wrote; :func:`replace_folder`
replaces only a folder whose marker lists every file in it, unchanged (each file's SHA-256), and every
folder. What a command owns is decided by content, never by a name alone; no symbolic link is followed
out of a folder or removed. The current folder, home and git checkouts are refused. :class:`Lock` (and
:func:`locked`) keeps a second command from writing what one is writing.
"""

from __future__ import annotations

import contextlib
import hashlib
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
LOCK_SUFFIX = ".twolink-edu-lock"
"""The end of the name of the lock file beside something being written (see :func:`locked`)."""


class NotOurs(ValueError):
    """A folder or file that twolink-edu did not make: it is never replaced or deleted."""


class InUse(ValueError):
    """A folder or file that another twolink-edu command is writing now (its lock is held)."""


def digest(path: str | Path) -> str:
    """The SHA-256 of a file's bytes: what a marker records, so that a file changed since it was made is not ours."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _marker(folder: str | Path) -> dict:
    """The record of ``folder``'s marker (empty if it has none, or one not written by twolink-edu)."""
    path = Path(folder) / MARKER
    if path.is_symlink():
        return {}  # a marker is a file we wrote, never a link to one
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return record if isinstance(record, dict) and record.get("made_by") == "twolink-edu" else {}


def made_by_us(folder: str | Path) -> bool:
    """Whether ``folder`` (itself, not a link to it) carries the marker of an earlier ``twolink-edu`` command."""
    return not Path(folder).is_symlink() and bool(_marker(folder))


def _inside(rel: object) -> bool:
    return isinstance(rel, str) and bool(rel) and not Path(rel).is_absolute() and ".." not in Path(rel).parts


def made_files(folder: str | Path) -> dict[str, str | None]:
    """The files (relative paths) that the marker of ``folder`` lists as made by twolink-edu, with the SHA-256 of
    each as it was written (None: a marker of an older version, which kept no fingerprint)."""
    files = _marker(folder).get("files", {})
    if isinstance(files, list):
        files = dict.fromkeys(files)
    if not isinstance(files, dict):
        return {}
    return {f: h if isinstance(h, str) else None for f, h in files.items() if _inside(f)}


def files_we_made(folder: str | Path) -> list[str]:
    """The files (relative paths) that the marker of ``folder`` lists as made by twolink-edu."""
    return list(made_files(folder))


def _folders_we_made(folder: Path) -> set[str]:
    folders = _marker(folder).get("folders", [])
    return {f for f in folders if _inside(f)} if isinstance(folders, list) else set()


def link_on_the_way(folder: str | Path, rel: str) -> Path | None:
    """The first symbolic link on the way from ``folder`` to ``folder/rel`` (``rel`` itself included), or None."""
    path = Path(folder)
    for part in Path(rel).parts:
        path = path / part
        if path.is_symlink():
            return path
    return None


def no_link_on_the_way(folder: str | Path, rel: str) -> bool:
    """Whether ``folder/rel`` lies in ``folder`` without a symbolic link on the way (``rel`` itself included)."""
    return link_on_the_way(folder, rel) is None


def is_ours(folder: str | Path, rel: str) -> bool:
    """Whether ``folder/rel`` is a file twolink-edu made and nobody changed since: listed by the marker with the
    SHA-256 it has now, a plain file reached without a symbolic link."""
    expected = made_files(folder).get(rel)
    path = Path(folder) / rel
    return bool(expected) and no_link_on_the_way(folder, rel) and path.is_file() and digest(path) == expected


def _entries(folder: Path) -> tuple[list[str], list[str], list[str]]:
    """What ``folder`` holds, never following a symbolic link: ``(files, folders, links)`` as relative paths
    (the marker and lock files left out)."""
    files, folders, links = [], [], []
    for top, dirs, names in os.walk(folder, followlinks=False):
        base = Path(top).relative_to(folder)
        for d in dirs:
            (links if (Path(top) / d).is_symlink() else folders).append((base / d).as_posix())
        for n in names:
            if n == MARKER or n.endswith(LOCK_SUFFIX):
                continue
            (links if (Path(top) / n).is_symlink() else files).append((base / n).as_posix())
    return sorted(files), sorted(folders), sorted(links)


def _shown(names: list[str]) -> str:
    return ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")


def own_folder(folder: str | Path, what: str, option: str = "--out", example: str = "DIR", create: bool = True) -> Path:
    """Make ``folder`` ours to write ``what`` into (created and marked), or refuse in one line.

    A folder is ours when it does not exist yet, carries :data:`MARKER`, or holds nothing but folders
    that carry it (it is then marked, as are the folders made for it). The current
    folder, its parents, the home folder, a git checkout, a symbolic link and a folder holding anything
    else are refused: nothing a user made is replaced. ``option`` names the option that chooses the folder.
    Files are then written into it with :func:`write_owned`, which replaces only files it wrote. ``create=False``
    only checks, making nothing (a command that may still refuse for another reason checks its folder first).
    """
    folder = Path(folder)
    _refuse_link(folder, what, option, example)
    _refuse_special(folder, what, option, example)
    if folder.exists() and not folder.is_dir():
        raise NotOurs(f"{folder} is a file, not a folder: choose a folder for {what} with {option} DIR")
    if folder.is_dir() and not made_by_us(folder):
        foreign = sorted(p.name for p in folder.iterdir() if not (p.is_dir() and made_by_us(p)))
        if foreign:
            raise NotOurs(
                f"{folder} already holds files twolink-edu did not make ({_shown(foreign)}): it is left as it is; "
                f"choose a new or empty folder for {what}, e.g. {option} {example}"
            )
    made = [p for p in [folder, *folder.parents] if not p.exists() and not p.is_symlink()]
    if not create:
        there = next((p for p in [folder, *folder.parents] if p.exists()), None)
        if there is None or not there.is_dir() or not os.access(there, os.W_OK | os.X_OK):
            raise NotOurs(f"cannot make {folder} (no folder to write it in): choose a folder you can write to for "
                          f"{what}, e.g. {option} {example}")  # fmt: skip
        return folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise NotOurs(
            f"cannot make {folder} ({err.strerror or err}): choose a folder you can write to for {what}, "
            f"e.g. {option} {example}"
        ) from None
    for p in made:  # the folders made for it are ours too (figures/ for figures/quick/)
        mark(p, what)
    if not made_by_us(folder):
        mark(folder, what)
    return folder


def write_owned(folder: str | Path, rel: str, write: Callable[[BinaryIO], object], option: str = "--out") -> Path:
    """Write ``folder/rel`` (a folder of :func:`own_folder`) atomically, and record its SHA-256 in the marker.

    A file there already is replaced only if the marker says twolink-edu wrote it and it has not changed
    since; anything else (a file of the same name put there by someone, a symbolic link) is refused.
    """
    folder = Path(folder)
    path = folder / rel
    if not no_link_on_the_way(folder, rel):
        raise NotOurs(f"{path} is reached through a symbolic link: it is left as it is; choose another {option}")
    if path.exists() and not is_ours(folder, rel):
        raise NotOurs(
            f"{path} was not made by twolink-edu, or was changed since: it is left as it is; move it out of "
            f"{folder}, or choose another {option}"
        )
    atomic_write(path, write)
    record = _marker(folder)
    files = {**made_files(folder), rel: digest(path)}
    mark(folder, record.get("what", "files"), files, sorted(_folders_we_made(folder)))
    return path


def mark(folder: str | Path, what: str, files: dict[str, str] | None = None, folders: list[str] | None = None) -> None:
    """Write the marker that says ``folder`` holds ``what``, made by twolink-edu (which ``files``, by relative path
    with the SHA-256 of each, and which of its ``folders`` it made, if given)."""
    from twolink_edu import __version__

    record = {
        "made_by": "twolink-edu",
        "what": what,
        "version": __version__,
        **({"files": files} if files else {}),
        **({"folders": folders} if folders else {}),
    }
    atomic_write(Path(folder) / MARKER, lambda f: f.write(json.dumps(record, indent=0, sort_keys=True).encode()))


def mark_made(folder: str | Path, what: str) -> None:
    """Mark ``folder`` as holding ``what``: every file and folder now in it, with the SHA-256 of each file."""
    folder = Path(folder)
    files, folders, _ = _entries(folder)
    mark(folder, what, {f: digest(folder / f) for f in files}, folders)


def check_replaceable(folder: str | Path, what: str, option: str = "--out", example: str = "DIR") -> None:
    """A one-line :class:`NotOurs` unless :func:`replace_folder` may replace ``folder`` with ``what``.

    It may if it does not exist, is empty, or is ``what`` made by an earlier command whose marker
    lists every file it holds, each unchanged, and every folder: a file added or changed since
    (someone's notes), a symbolic link or a folder added keeps it, as does a folder made for
    something else. ``folder`` itself may not be a symbolic link. Nothing is made or moved.
    """
    folder = Path(folder)
    _refuse_link(folder, what, option, example)
    _refuse_special(folder, what, option, example)
    if folder.exists() and not folder.is_dir():
        raise NotOurs(f"{folder} is a file, not a folder: choose a folder for {what} with {option} DIR")
    if not folder.is_dir() or not any(folder.iterdir()):
        return
    record = _marker(folder)
    if record.get("what") != what:
        raise NotOurs(
            f"{folder} already holds files twolink-edu did not make for {what} "
            f"({_shown(sorted(p.name for p in folder.iterdir()))}): it is left as it is; "
            f"choose a new or empty folder for {what}, e.g. {option} {example}"
        )
    files, folders, links = _entries(folder)
    ours = _folders_we_made(folder)
    added = links + [d for d in folders if d not in ours] + [f for f in files if not is_ours(folder, f)]
    if added:
        raise NotOurs(
            f"{folder} holds files, folders or links that twolink-edu did not make, or changed since it made them "
            f"({_shown(sorted(added))}): it is left as it is; move them out of it, or choose a new or empty folder "
            f"for {what}, e.g. {option} {example}"
        )


def replace_folder(
    staged: str | Path, folder: str | Path, what: str, option: str = "--out", example: str = "DIR"
) -> Path:
    """Put the finished folder ``staged`` in place of ``folder``, if :func:`check_replaceable` allows it.

    The new folder's marker lists every file in it with its SHA-256, and every folder, so that the next
    build knows what it may remove. ``staged`` is first moved beside ``folder`` (a copy, if it is on another
    disk), then the two are swapped by renames: ``folder`` is the old one or the new one, never half of either.
    """
    folder, staged = Path(folder), Path(staged)
    check_replaceable(folder, what, option, example)
    mark_made(staged, what)
    folder.mkdir(parents=True, exist_ok=True)
    new, old = (folder.with_name(f".{folder.name}.{kind}-{os.getpid()}") for kind in ("new", "old"))
    shutil.move(str(staged), str(new))
    os.replace(folder, old)
    os.replace(new, folder)
    _remove_ours(old)
    return folder


def _remove_ours(folder: Path) -> None:
    """Delete the files ``folder``'s marker lists (each unchanged, none through a link), the marker, and the folders
    it lists, left empty; anything else (a file added since :func:`check_replaceable` looked) keeps ``folder``
    where it is, and says so. A symbolic link is never followed nor removed."""
    folders = _folders_we_made(folder)
    for name in made_files(folder):
        if is_ours(folder, name):
            (folder / name).unlink()
    for sub in sorted(folders, key=lambda p: len(Path(p).parts), reverse=True):
        path = folder / sub
        if no_link_on_the_way(folder, sub) and path.is_dir():
            with contextlib.suppress(OSError):  # not empty: someone's files, kept
                path.rmdir()
    (folder / MARKER).unlink(missing_ok=True)
    try:
        folder.rmdir()
    except OSError:
        print(f"kept {folder}: it holds files twolink-edu did not make", file=sys.stderr)


class Lock:
    """The lock of ``target`` (a file or folder being written): ``fcntl.flock`` on a hidden file beside it
    (``.NAME.twolink-edu-lock``), removed when released; while one command holds it, another that would write
    ``target`` gets :class:`InUse`, one line. The kernel releases it when the holding process ends, however it
    ends. Where ``fcntl`` is missing (Windows) nothing is locked."""

    def __init__(self, target: str | Path, what: str) -> None:
        self.target, self.what = Path(target), what
        self.path = Path(os.path.abspath(self.target.parent / f".{self.target.name}{LOCK_SUFFIX}"))
        self.fd: int | None = None
        self.made = [p for p in self.path.parents if not p.exists()][::-1]  # made for the lock, removed with it

    def acquire(self, take_over: bool = False) -> Lock:
        """Take the lock, or raise :class:`InUse`; ``take_over``: a lock of ``target`` this process holds already
        (an object of an earlier call not yet collected) is released first, so only another process is refused."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not on POSIX
            return self
        if take_over and (earlier := _HELD.get(self.path)) is not None:
            earlier.release()
        while True:
            try:
                self.target.parent.mkdir(parents=True, exist_ok=True)
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
            except OSError as err:
                raise ValueError(
                    f"cannot write {self.target} ({err.strerror or err}): choose another {self.what}, in a folder "
                    "you can write to"
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise InUse(
                    f"{self.target} is being written by another twolink-edu command now: wait for it to finish, "
                    f"or choose another {self.what}"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.lstat(self.path).st_ino  # not a lock file removed while we waited
            except FileNotFoundError:
                same = False
            if same:
                self.fd = fd
                _HELD[self.path] = self
                return self
            os.close(fd)

    def release(self) -> None:
        if self.fd is None:
            return
        if _HELD.get(self.path) is self:
            del _HELD[self.path]
        with contextlib.suppress(OSError):
            os.unlink(self.path)  # removed while held: a waiter that opened it sees it gone and starts again
        os.close(self.fd)
        self.fd = None
        for folder in reversed(self.made):  # made for the lock alone: gone with it (kept if anything was written)
            with contextlib.suppress(OSError):
                folder.rmdir()

    def __enter__(self) -> Lock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


_HELD: dict[Path, Lock] = {}
"""The locks this process holds, by lock file."""


def locked(target: str | Path, what: str) -> Lock:
    """``with locked(target, what):`` -- hold :class:`Lock` of ``target`` while the block runs."""
    return Lock(target, what)


def _refuse_link(folder: Path, what: str, option: str, example: str) -> None:
    if folder.is_symlink():
        raise NotOurs(
            f"{option} {folder} is a symbolic link (to {os.readlink(folder)}): it is left as it is; give the folder "
            f"itself, or a new one for {what}, e.g. {option} {example}"
        )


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
