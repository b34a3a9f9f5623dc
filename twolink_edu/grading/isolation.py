"""Where the student's process runs: in a sandbox of the operating system's, cut off from the grader and the others.

The sandbox is bubblewrap (``bwrap``; Debian's and most distributions' ``bubblewrap`` package, the tool
Flatpak is built on).  It needs no root and no setuid: it puts the process in new user, PID, mount,
network, IPC and UTS namespaces of the kernel's, drops every capability, forbids new user namespaces
inside, and dies with the grader.  What the student's code then can and cannot do:

* **processes** -- it sees only its own (the PID namespace): the grader, a class run's workers and the
  other students' processes have no process id it could signal.  When the sandbox's first process exits,
  the kernel kills everything left in it, so nothing it starts outlives it.
* **files** -- the whole file system is read-only; the temporary folders (where every grading keeps its
  files), the grader's HOME, the instructor's masters and the tests in use are hidden behind empty
  folders; the interpreter and the installed packages stay readable.  It may write only in its own
  working folder, HOME and TMPDIR, which the grading removes.
* **network** -- none: a loopback device of its own.

Why bubblewrap rather than namespaces made here by hand (``unshare``) or a separate user: it is a small,
widely used and maintained tool that an unprivileged grader can run, and it sets up every mount before
the first line of the student's code runs.  Where it is missing or the kernel refuses unprivileged user
namespaces (some containers), :func:`available` says why: a single notebook is graded without it and the
report says so; a class run refuses unless told to go on without it.
"""

from __future__ import annotations

import functools
import os
import shutil
import site
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

MAX_PROCESSES = 64
"""Processes the student's code may have at once (a fork bomb is stopped there: the grader counts them)."""
INSTALL = "install bubblewrap (Debian/Ubuntu: sudo apt install bubblewrap; Fedora: sudo dnf install bubblewrap)"


@dataclass(frozen=True)
class Isolation:
    """Whether the student's process runs in the sandbox (``bwrap``: the program), and if not, why not."""

    bwrap: str | None
    reason: str = ""

    @property
    def on(self) -> bool:
        return self.bwrap is not None


@functools.cache
def available() -> Isolation:
    """The sandbox, tried once: bubblewrap found, and able to start a process with every namespace on this machine."""
    if not sys.platform.startswith("linux"):
        return Isolation(None, f"the operating system's sandbox (bubblewrap) needs Linux; this is {sys.platform}")
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        return Isolation(None, f"bubblewrap (bwrap) is not installed: {INSTALL}")
    try:
        probe = subprocess.run(
            [bwrap, *_namespaces(), "--ro-bind", "/", "/", "--", "true"], capture_output=True, timeout=30
        )
    except (OSError, subprocess.TimeoutExpired) as err:
        return Isolation(None, f"bubblewrap could not be started ({type(err).__name__}: {err})")
    if probe.returncode != 0:
        said = " ".join(probe.stderr.decode(errors="replace").split())[:200]
        return Isolation(
            None, f"bubblewrap cannot make a sandbox on this machine ({said}); unprivileged user namespaces may be off"
        )
    return Isolation(bwrap)


def _namespaces() -> list[str]:
    return [
        "--unshare-all",  # user, PID, mount, network, IPC, UTS (and cgroup) namespaces of its own
        "--unshare-user",
        "--disable-userns",  # no new user namespace inside (the way around the mounts' read-only flags)
        "--cap-drop", "ALL",
        "--die-with-parent",
        "--new-session",  # no terminal to push keystrokes into
    ]  # fmt: skip


def command(
    bwrap: str, argv: list[str], writable: list[Path], hidden: list[Path], readable: list[Path] | None = None
) -> list[str]:
    """``argv`` wrapped in the sandbox: ``writable`` folders bound read-write, ``hidden`` ones behind empty folders.

    Besides ``hidden``, the temporary folders and the grader's HOME are hidden; the interpreter, the
    folders on ``sys.path`` and ``readable`` (the package) are bound again read-only over them (an
    interpreter or a virtual environment in the temporary folder or in HOME keeps working).  The
    process starts in ``writable[0]``.
    """
    out = [bwrap, *_namespaces(), "--ro-bind", "/", "/", "--dev", "/dev", "--proc", "/proc"]
    general = _existing({Path(tempfile.gettempdir()), Path("/tmp"), Path("/var/tmp"), Path.home()}) - {Path("/")}
    for folder in sorted(general):
        out += ["--tmpfs", str(folder)]
    needed = {Path(sys.prefix), Path(sys.base_prefix), Path(sys.exec_prefix), Path(sys.executable).resolve().parent}
    needed |= {Path(p) for p in sys.path if p and os.path.isabs(p)} | {Path(site.getusersitepackages())}
    needed |= set(readable or [])
    for folder in sorted(_existing(needed) - general):
        if any(folder.is_relative_to(g) for g in general):
            out += ["--ro-bind", str(folder), str(folder)]
    covered = sorted(_existing(set(hidden)))
    for folder in covered:
        out += ["--tmpfs", str(folder)]
    for folder in writable:
        out += ["--bind", str(folder), str(folder)]
    for folder in [*sorted(general), *covered]:  # the empty folders read-only too (nothing to fill the memory with)
        out += ["--remount-ro", str(folder)]
    return [*out, "--chdir", str(writable[0]), "--", *argv]


def _existing(folders: set[Path]) -> set[Path]:
    return {f.resolve() for f in folders if f.is_dir()}
