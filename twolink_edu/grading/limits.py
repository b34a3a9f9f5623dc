"""Limits for a whole notebook: the memory and the processes of everything in its sandbox together.

Where the kernel's control groups (cgroup v2) offer it, each student process starts in a group of its
own, made under a group this grader may write whose children get the ``memory`` and ``pids``
controllers (``$TWOLINK_EDU_CGROUP``, else the grader's own group): ``memory.max`` is
:data:`NOTEBOOK_MEMORY` (no swap), ``pids.max`` is ``isolation.MAX_PROCESSES``, and the group is
killed whole (``cgroup.kill``) and removed when the process stops.  :func:`available` says which.

Where not (cgroup v1, the controllers not delegated, another system), the same limits hold by other
means, coarser: every process has ``isolation.MEMORY_LIMIT`` of address space and the processes of
the sandbox's user are capped by the kernel (``RLIMIT_NPROC``: exact for a root grader, whose
sandboxes each run as a user of their own); and while the student's code runs the grader adds up
the resident memory of every process in the sandbox and the files in its writable folders, and stops
it (the cell or call that was running fails, the notebook goes on) past :data:`NOTEBOOK_MEMORY` or
:data:`MAX_FILES` (:func:`over`).  The memory file systems of the writable folders and ``/dev/shm``
are capped in size by the sandbox itself in either case.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import os
from dataclasses import dataclass
from pathlib import Path

NOTEBOOK_MEMORY = 4 << 30
"""Bytes of memory all the processes of one notebook's sandbox may hold together."""
MAX_FILES = 20_000
"""Files and folders the student's writable folders may hold together."""
ENV = "TWOLINK_EDU_CGROUP"


@dataclass(frozen=True)
class Groups:
    """Where student groups are made (``parent``), or why there are none (``reason``)."""

    parent: Path | None
    reason: str = ""


def _own_group() -> Path | None:
    """This process's cgroup v2 folder, if the unified hierarchy is mounted."""
    try:
        mounts = Path("/proc/self/mountinfo").read_text().splitlines()
        line = next(x for x in Path("/proc/self/cgroup").read_text().splitlines() if x.startswith("0::"))
    except (OSError, StopIteration):
        return None
    roots = [m.split()[4] for m in mounts if " - cgroup2 " in m]
    return Path(roots[0]) / line[3:].lstrip("/") if roots else None


@functools.cache
def available() -> Groups:
    """The group to make student groups in (memory and pids delegated to its children), or why there is none."""
    given = os.environ.get(ENV)
    parent = Path(given) if given else _own_group()
    if parent is None:
        return Groups(None, "no cgroup v2 (unified) hierarchy is mounted")
    try:
        enabled = (parent / "cgroup.subtree_control").read_text().split()
    except OSError as err:
        return Groups(None, f"the cgroup {parent} cannot be read ({err.strerror})")
    missing = [c for c in ("memory", "pids") if c not in enabled]
    if missing:
        return Groups(
            None,
            f"the cgroup {parent} gives its children no {' or '.join(missing)} controller (set ${ENV} to a cgroup v2 "
            "folder this user may write whose cgroup.subtree_control holds memory and pids)",
        )
    if not os.access(parent, os.W_OK):
        return Groups(None, f"the cgroup {parent} is not writable by this user")
    return Groups(parent)


_names = itertools.count()


class Group:
    """One student process's control group: made with its limits, entered by the command, killed and removed."""

    def __init__(self, parent: Path, processes: int) -> None:
        self.path = parent / f"twolink-student-{os.getpid()}-{next(_names)}"
        self.path.mkdir()
        try:
            (self.path / "memory.max").write_text(str(NOTEBOOK_MEMORY))
            with contextlib.suppress(OSError):  # no swap accounting: nothing to turn off
                (self.path / "memory.swap.max").write_text("0")
            (self.path / "pids.max").write_text(str(processes))
        except OSError:
            self.remove()
            raise

    def wrap(self, argv: list[str]) -> list[str]:
        """``argv``, run from inside this group (a shell moves itself in, then becomes ``argv``)."""
        return ["/bin/sh", "-c", 'echo $$ > "$0/cgroup.procs" && exec "$@"', str(self.path), *argv]

    def remove(self) -> None:
        """Kill every process in the group and remove it."""
        with contextlib.suppress(OSError):
            (self.path / "cgroup.kill").write_text("1")
        for _ in range(100):
            try:
                self.path.rmdir()
                return
            except FileNotFoundError:
                return
            except OSError:  # still emptying
                import time

                time.sleep(0.02)


def make_group(processes: int) -> Group | None:
    """A group for one student process where :func:`available` found where to make it, else None (the fallback)."""
    parent = available().parent
    if parent is None:
        return None
    try:
        return Group(parent, processes)
    except OSError:
        return None


def over(pids: list[int], writable: Path | None) -> str | None:
    """Without a group: what the sandbox's processes ``pids`` and its writable folders (seen from outside, at
    ``writable``) hold past the notebook's limits, said for the report; None while within them."""
    import psutil

    held = 0
    for pid in pids:
        with contextlib.suppress(psutil.Error):
            held += psutil.Process(pid).memory_info().rss
    if held > NOTEBOOK_MEMORY:
        gib = 2**30
        return f"its processes held {held / gib:.1f} GiB of memory together, more than {NOTEBOOK_MEMORY / gib:g} GiB"
    if writable is not None:
        try:
            st = os.statvfs(writable)
        except OSError:
            return None
        files = st.f_files - st.f_ffree
        if files > MAX_FILES:
            return f"it made more than {MAX_FILES} files"
    return None
