"""Processes the package starts, and how none of them outlives what started it (the learners' workers, the grader's
student processes)."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time

PARENT_POLL_SECONDS = 0.5
PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Make this (child) process exit when the process ``parent_pid`` that started it dies.

    On Linux the kernel sends ``SIGKILL`` the moment the parent exits (``prctl(PR_SET_PDEATHSIG)``);
    everywhere a daemon thread checks every half second that the parent is still ours
    (an orphan is adopted by another process, so ``os.getppid()`` changes) and exits if not.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still works
    if os.getppid() != parent_pid:  # the parent died before the line above took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_SECONDS)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def stop_tree(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and everything under it (it is a subreaper: see :func:`adopt_orphans`)."""
    import psutil

    try:
        tree = [psutil.Process(proc.pid), *psutil.Process(proc.pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        tree = []
    for p in reversed(tree):  # the deepest first: each dies while its parent lives to reap it
        with contextlib.suppress(psutil.Error):
            p.kill()
    # a process in a PID namespace of its own (the grader's sandbox) dies with that namespace's first process, which
    # the kernel makes certain once it is killed; waiting for its teardown would cost a second per grading
    psutil.wait_procs([p for p in tree if _in_our_pid_namespace(p.pid)], timeout=10)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.wait(timeout=10)


def _in_our_pid_namespace(pid: int) -> bool:
    try:
        return os.readlink(f"/proc/{pid}/ns/pid") == os.readlink("/proc/self/ns/pid")
    except OSError:
        return True  # gone already, or no /proc: wait for it as for any process


PR_SET_CHILD_SUBREAPER = 36


def adopt_orphans() -> None:
    """Make this process a subreaper (Linux): orphaned descendants are re-parented to it, not to init.

    Then whatever the student's code starts -- even a process that detaches into a session of its
    own -- stays under the student's process, where :func:`stop_tree` finds it.  Elsewhere this
    does nothing; the process-tree kill still reaches live children.
    """
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
