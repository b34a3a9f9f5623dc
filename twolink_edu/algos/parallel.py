"""Worker processes for A3C and DPPO (chapters 06-07): shared memory, messages, and a clean shutdown.

* :class:`SharedArrays` -- named float arrays in shared memory (``multiprocessing.RawArray``),
  seen as NumPy arrays by every process: global network parameters, optimiser statistics.
* :class:`WorkerPool` -- starts one process per worker with the ``spawn`` method (the same on
  every operating system), passes their messages to the learner, and guarantees that no worker
  outlives it: on an error in any worker (reported with the worker's number and traceback),
  on Ctrl-C, or at the end, every worker is stopped and joined.
* :func:`run_pool` -- a process pool for whole runs (``reproduce --jobs``, the Reacher comparison) that
  Ctrl-C or a failed run leaves at once, the queued runs cancelled and the running ones stopped.
* :func:`die_with_parent` -- what makes a worker exit by itself when its parent dies, even by
  ``SIGKILL`` (which runs no clean-up): the kernel's parent-death signal on Linux, and a
  watchdog thread that notices the parent is gone on any system.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import gc
import multiprocessing as mp
import os
import queue
import signal
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from twolink_edu.processes import die_with_parent

CTX = mp.get_context("spawn")
TYPECODES = {np.dtype(np.float32): "f", np.dtype(np.float64): "d"}


class WorkerFailed(RuntimeError):
    """A worker process raised an exception or died."""


class SharedArrays:
    """Named 1-D float arrays in shared memory; pass the object to worker processes, then ``.arrays()``."""

    def __init__(self, sizes: dict[str, int], dtype: Any = np.float32) -> None:
        self.dtype = np.dtype(dtype)
        self.raw = {name: CTX.RawArray(TYPECODES[self.dtype], int(n)) for name, n in sizes.items()}

    def arrays(self) -> dict[str, np.ndarray]:
        """NumPy views of the shared buffers (writes are seen by every process)."""
        return {name: np.frombuffer(raw, dtype=self.dtype) for name, raw in self.raw.items()}


def _run_worker(target: Callable, wid: int, args: tuple, messages, stop, parent_pid: int) -> None:
    """Body of a worker process: run ``target``, report an exception instead of dying silently."""
    die_with_parent(parent_pid)
    try:
        target(wid, *args, messages=messages, stop=stop)
    except BaseException:  # noqa: BLE001  (everything, even KeyboardInterrupt, is reported)
        messages.put(("error", wid, traceback.format_exc()))
    finally:
        messages.put(("exit", wid, None))


class WorkerPool:
    """One worker process per entry of ``args``, running ``target(wid, *args[wid], messages=queue, stop=event)``.

    Use as a context manager; iterate :meth:`messages` for ``(kind, wid, payload)`` tuples the
    workers put on their queue; call :meth:`stop` to ask them to finish.  Leaving the ``with``
    block -- normally, by an exception or by Ctrl-C -- stops, joins and, if need be, kills them.
    """

    def __init__(self, target: Callable, args: list[tuple]) -> None:
        if len(args) < 1:
            raise ValueError("need at least one worker")
        self.n = len(args)
        self.queue = CTX.Queue()
        self.stop_event = CTX.Event()
        self.processes = [
            CTX.Process(
                target=_run_worker, args=(target, wid, a, self.queue, self.stop_event, os.getpid()), daemon=True
            )
            for wid, a in enumerate(args)
        ]
        self.exited: set[int] = set()

    def __enter__(self) -> WorkerPool:
        for p in self.processes:
            p.start()
        return self

    def messages(self, poll_seconds: float = 0.5) -> Iterator[tuple[str, int, Any]]:
        """Messages from the workers until all have exited; raises :class:`WorkerFailed` on an error."""
        while len(self.exited) < self.n:
            try:
                kind, wid, payload = self.queue.get(timeout=poll_seconds)
            except queue.Empty:
                for wid, p in enumerate(self.processes):
                    if wid not in self.exited and p.exitcode is not None and p.exitcode != 0:
                        raise WorkerFailed(f"worker {wid} died with exit code {p.exitcode}") from None
                continue
            if kind == "error":
                raise WorkerFailed(f"worker {wid} failed:\n{payload}")
            if kind == "exit":
                self.exited.add(wid)
                continue
            yield kind, wid, payload

    def stop(self) -> None:
        """Ask every worker to finish its current piece of work and exit."""
        self.stop_event.set()

    def __exit__(self, *exc) -> None:
        self.stop_event.set()
        deadline = time.monotonic() + 5.0
        while any(p.is_alive() for p in self.processes) and time.monotonic() < deadline:
            try:  # keep the pipe drained, so that no worker blocks flushing its last messages
                self.queue.get(timeout=0.05)
            except queue.Empty:
                pass
        for p in self.processes:
            p.join(timeout=1.0)
        for p in self.processes:
            if p.is_alive():
                p.terminate()
                p.join(timeout=5.0)
        self.queue.close()
        self.queue.join_thread()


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
