"""Where the student's process runs: a sandbox of the operating system's that holds only what grading needs.

The sandbox is bubblewrap (``bwrap``; Debian's and most distributions' ``bubblewrap`` package, the tool
Flatpak is built on).  It puts the process in new PID, mount, network, IPC and UTS namespaces of the
kernel's and dies with the grader.  What the student's code then can and cannot do:

* **files** -- an allowlist, not a denylist: the sandbox starts from an empty root and binds, read-only, the
  system's programs and libraries (``/usr`` and its links), the interpreter and its standard library, the
  folders on ``sys.path`` with their packages -- minus every copy of this package (a folder that holds it is
  not bound; its entries in a site folder are covered by empty ones) -- and the student runtime
  (:data:`RUNTIME`: two files that import nothing of the package).  It may write only under
  :data:`WRITABLE` (its working folder with its own notebook's copy, HOME and TMPDIR) and ``/dev/shm``,
  each a memory file system of capped size.  ``/etc`` holds the dynamic linker's cache and the time zone,
  nothing else: no ``/etc/shadow``, no other hand-in, no course file, no HOME of the grader's.
* **who** -- never root: a grader that runs as root starts the sandbox as root (to bind the interpreter
  from folders only root may read) and the runtime drops to a user of no privilege of its own
  (:func:`sandbox_user`) before it reads a line of the notebook (bubblewrap cannot forbid new user
  namespaces there, which takes one of its own: one made inside sees and gains nothing outside it); any
  other grader runs it in a user namespace as itself, which can create no further one (``--disable-userns``).
* **processes** -- it sees only its own (the PID namespace); when the sandbox's first process exits,
  the kernel kills everything left in it.
* **network** -- none: a loopback device of its own.

Where bubblewrap is missing or the kernel refuses it (some containers), :func:`available` says why: a
single notebook is graded without it and the report says so; a class run refuses unless told to go on
without it.
"""

from __future__ import annotations

import functools
import itertools
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

MAX_PROCESSES = 64
"""Processes the student's code may have at once (a fork bomb is stopped there)."""
MEMORY_LIMIT = 8 << 30
"""Bytes of address space each process of the student's may use (a runaway allocation fails there)."""
FILE_SIZE_LIMIT = 256 << 20
"""Bytes any one file the student's process writes may hold."""
WRITE_LIMIT = 512 << 20
"""Bytes the student's working folder, HOME and TMPDIR may hold together (one memory file system)."""
SHM_LIMIT = 64 << 20
"""Bytes of ``/dev/shm`` (shared memory) in the sandbox."""
INSTALL = "install bubblewrap (Debian/Ubuntu: sudo apt install bubblewrap; Fedora: sudo dnf install bubblewrap)"

WRITABLE = Path("/sandbox")
"""In the sandbox: the one writable folder (size-capped), holding ``work`` (the working folder), ``home``, ``tmp``."""
RUNTIME = Path("/runtime")
"""In the sandbox: the student runtime's files, read-only."""
PACKAGE = "twolink_edu"
ETC = ("ld.so.cache", "ld.so.conf", "ld.so.conf.d", "localtime")
"""What of ``/etc`` the sandbox holds: where the dynamic linker finds libraries, and the time zone."""
SANDBOX_UIDS = (1 << 20, 1 << 16)
"""The first and the number of user ids the student's processes of a root grader run as (one per process)."""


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
        probe = subprocess.run([bwrap, *_namespaces(), *_system(), "--", "true"], capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as err:
        return Isolation(None, f"bubblewrap could not be started ({type(err).__name__}: {err})")
    if probe.returncode != 0:
        said = " ".join(probe.stderr.decode(errors="replace").split())[:200]
        return Isolation(
            None, f"bubblewrap cannot make a sandbox on this machine ({said}); unprivileged user namespaces may be off"
        )
    return Isolation(bwrap)


_uids = itertools.count()


def sandbox_user() -> int | None:
    """The user id a student's process runs as: for a root grader, one of :data:`SANDBOX_UIDS` of its own (no file
    on the machine is its; its process limit counts its processes only); else None (the grader's own, in a user
    namespace)."""
    if os.getuid() != 0:
        return None
    first, count = SANDBOX_UIDS
    return first + (os.getpid() * 64 + next(_uids)) % count


def _namespaces() -> list[str]:
    user = ["--unshare-user", "--disable-userns"] if os.getuid() else []  # root: the runtime drops to a user
    caps = ["--cap-drop", "ALL"] + (["--cap-add", "CAP_SETUID", "--cap-add", "CAP_SETGID"] if not user else [])
    return [
        "--unshare-pid", "--unshare-net", "--unshare-ipc", "--unshare-uts", "--unshare-cgroup-try", *user, *caps,
        "--die-with-parent",
        "--new-session",  # no terminal to push keystrokes into
    ]  # fmt: skip


def _system() -> list[str]:
    """The system's programs and libraries, read-only: ``/usr`` and the links (or folders) beside it."""
    out = ["--ro-bind", "/usr", "/usr"]
    for name in ("bin", "sbin", "lib", "lib32", "lib64", "libx32"):
        top = Path("/") / name
        if top.is_symlink():
            out += ["--symlink", os.readlink(top), str(top)]
        elif top.is_dir():
            out += ["--ro-bind", str(top), str(top)]
    for name in ETC:
        if (Path("/etc") / name).exists():
            out += ["--ro-bind", f"/etc/{name}", f"/etc/{name}"]
    return out


def holds_package(folder: Path) -> bool:
    """Whether ``folder`` holds a copy of the package, or lies inside one."""
    return any((p / PACKAGE / "__init__.py").is_file() for p in [folder, *folder.parents])


def _is_package_entry(name: str) -> bool:
    """A site folder's entry that belongs to the package: itself, its metadata, an editable install's hook."""
    flat = name.lower().replace("-", "_").replace(".", "_")
    return flat.startswith(PACKAGE) or (flat.startswith("__editable__") and PACKAGE in flat)


def readable_folders() -> list[Path]:
    """The folders the interpreter runs from, without the package: its prefixes and the folders on ``sys.path``."""
    found = {Path(sys.prefix), Path(sys.base_prefix), Path(sys.exec_prefix), Path(sys.executable).resolve().parent}
    found |= {Path(p) for p in sys.path if p and os.path.isabs(p)}
    try:
        import site

        found.add(Path(site.getusersitepackages()))
    except (ImportError, AttributeError):
        pass
    found = {f.resolve() for f in found if f.exists()}
    # the interpreter's own prefix (a venv made in the course checkout, as the quick start makes it) is bound unless
    # it holds the package itself, or its interpreter could not start; the package in its site folder is masked
    prefixes = {Path(p).resolve() for p in (sys.prefix, sys.exec_prefix) if not (Path(p) / PACKAGE).exists()}
    kept = {f for f in found if f.name in ("site-packages", "dist-packages") or f in prefixes or not holds_package(f)}
    kept = {f for f in kept if not f.is_relative_to("/usr")}  # bound with the system
    return sorted(f for f in kept if not any(f != o and f.is_relative_to(o) for o in kept))


def command(bwrap: str, argv: list[str], files: list[Path], runtime: Path) -> list[str]:
    """``argv`` wrapped in the sandbox: the allowlist above, ``files`` (the copy of the notebook) read-only in the
    working folder, ``runtime`` (a folder of the grader's) at :data:`RUNTIME`."""
    out = [bwrap, *_namespaces(), "--perms", "0755", "--dir", "/etc", *_system()]
    folders = readable_folders()
    for folder in folders:
        out += _parents(folder) + ["--ro-bind", str(folder), str(folder)]
    for entry in package_entries(folders):  # the package installed in a site folder: an empty folder or file over it
        cover = ["--tmpfs", str(entry), "--remount-ro"] if entry.is_dir() else ["--ro-bind", "/dev/null"]
        out += [*cover, str(entry)]
    out += ["--ro-bind", str(runtime), str(RUNTIME)]
    out += ["--dev", "/dev", "--proc", "/proc", "--size", str(SHM_LIMIT), "--perms", "1777", "--tmpfs", "/dev/shm"]
    out += ["--size", str(WRITE_LIMIT), "--perms", "0777", "--tmpfs", str(WRITABLE)]
    for sub in ("work", "home", "tmp"):
        out += ["--perms", "0777", "--dir", str(WRITABLE / sub)]
    for f in files:
        out += ["--ro-bind", str(f), str(WRITABLE / "work" / f.name)]
    out += ["--remount-ro", "/"]
    return [*out, "--chdir", str(WRITABLE / "work"), "--", *argv]


def package_entries(bound: list[Path]) -> list[Path]:
    """The entries of the folders on ``sys.path`` inside ``bound`` that belong to the package (see above)."""
    found = []
    for p in sorted({Path(p).resolve() for p in sys.path if p and os.path.isabs(p) and os.path.isdir(p)}):
        if any(p.is_relative_to(b) for b in bound) or p.is_relative_to("/usr"):
            found += [entry for entry in sorted(p.iterdir()) if _is_package_entry(entry.name)]
    return found


def _parents(folder: Path) -> list[str]:
    """The folders above ``folder`` made searchable in the sandbox (bubblewrap would copy a parent's mode, and
    ``/root``'s lets no other user through)."""
    out = []
    for parent in reversed(folder.parents[:-1]):
        if not str(parent).startswith(("/usr", "/etc")):
            out += ["--perms", "0755", "--dir", str(parent)]
    return out
