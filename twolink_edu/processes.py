"""Processes the package starts, and how none of them outlives what started it (the learners' workers, the grader's
student processes, the book build's chapters, the runs of ``reproduce --jobs``).

* :data:`CTX` -- the ``spawn`` start method every process of the package is started with (the same on every system).
* :func:`die_with_parent` -- what makes a child exit by itself when its parent dies, even by ``SIGKILL``.
* :func:`run_pool` -- a process pool for whole runs (``reproduce --jobs``, the Reacher comparison) that Ctrl-C or a
  failed run leaves at once, the queued runs cancelled and the running ones stopped.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import functools
import gc
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from typing import Any

CTX = mp.get_context("spawn")
"""How the package starts its processes: ``spawn``, a fresh interpreter, the same on every operating system."""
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


# --- a pool of whole runs --------------------------------------------------------------
STOP_SECONDS = 15.0  # how long a stopped run may take to leave its learner's workers and files in order


class _RunWorker:
    """The state of a process of :func:`run_pool`: whether it is in a run, and whether it was told to stop."""

    in_run = False
    stopping = False


def _stop_run(signum: int, frame: Any) -> None:
    """Ctrl-C or the pool's ``SIGTERM`` in a worker: a run stops by an exception, so that its learner's workers,
    queues and files are closed on the way out (killed, it would leave them to the kernel and warnings); an idle
    worker just exits. A second signal, while the run closes, is ignored."""
    if _RunWorker.stopping:
        return
    _RunWorker.stopping = True
    if not _RunWorker.in_run:
        _leave()
    raise KeyboardInterrupt


def _leave() -> None:
    """End a worker of :func:`run_pool` now, its resources released as at a normal exit (a killed process's are left
    to the resource tracker, which warns of them)."""
    gc.collect()  # a stopped run's semaphores are released as their objects go,
    atexit._run_exitfuncs()  # and the process's own (a progress bar's lock) as at a normal exit
    os._exit(128 + signal.SIGINT)


def _start_run_worker(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    for stop in (signal.SIGINT, signal.SIGTERM):
        signal.signal(stop, _stop_run)


def _whole_run(fn: Callable, *args: Any) -> Any:
    """One task of :func:`run_pool`, in its worker. A run stopped by a signal ends its worker when it has closed:
    the executor would otherwise hand the worker its next task."""
    _RunWorker.in_run = True
    try:
        return fn(*args)
    except KeyboardInterrupt:
        if not _RunWorker.stopping:
            raise
    finally:
        _RunWorker.in_run = False
    _leave()


class _RunPool:
    """What :func:`run_pool` yields: ``submit`` and ``map`` as an executor's, each task run by :func:`_whole_run`."""

    def __init__(self, executor: Any) -> None:
        self.executor = executor

    def submit(self, fn: Callable, *args: Any) -> Any:
        return self.executor.submit(_whole_run, fn, *args)

    def map(self, fn: Callable, items: Iterable) -> Iterator:
        return self.executor.map(functools.partial(_whole_run, fn), items)


@contextlib.contextmanager
def run_pool(jobs: int) -> Iterator[_RunPool]:
    """A pool of ``jobs`` processes for whole runs, which die with this one (:func:`die_with_parent`); a learner's
    own workers are a :class:`WorkerPool`.

    Left normally, it waits for its tasks as an executor does.  Left by an exception (Ctrl-C, a task that failed),
    it cancels the tasks not yet started and stops the running ones: each gets ``SIGTERM`` (Ctrl-C in a terminal
    has already reached them), leaves its run by an exception that closes the run's workers and files, and its
    process ends; one still running after :data:`STOP_SECONDS` is killed.  An executor's own exit would instead wait
    for every queued task.  For tasks whose own processes die with them (the learners' workers do); the book build's
    kernels would not, so it keeps an executor.
    """
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=CTX, initializer=_start_run_worker,
                               initargs=(os.getpid(),))  # fmt: skip
    try:
        yield _RunPool(pool)
    except BaseException:
        workers = list((pool._processes or {}).values())  # the executor keeps no public handle on its workers
        pool.shutdown(wait=False, cancel_futures=True)
        for worker in workers:
            with contextlib.suppress(OSError, ValueError):
                worker.terminate()
        deadline = time.monotonic() + STOP_SECONDS
        for worker in workers:
            with contextlib.suppress(OSError, ValueError):
                worker.join(timeout=max(0.0, deadline - time.monotonic()))
        for worker in workers:
            with contextlib.suppress(OSError, ValueError):
                if worker.is_alive():
                    worker.kill()
                    worker.join(timeout=10)
        raise
    pool.shutdown()
