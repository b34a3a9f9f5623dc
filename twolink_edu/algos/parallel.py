"""Worker processes for A3C and DPPO (chapters 06-07): shared memory, messages, and a clean shutdown.

* :class:`SharedArrays` -- named float arrays in shared memory (``multiprocessing.RawArray``),
  seen as NumPy arrays by every process: global network parameters, optimiser statistics.
* :class:`WorkerPool` -- starts one process per worker with the ``spawn`` method (the same on
  every operating system), passes their messages to the learner, and guarantees that no worker
  outlives it: on an error in any worker (reported with the worker's number and traceback),
  on Ctrl-C, or at the end, every worker is stopped and joined.
* every worker exits by itself when its parent dies (:func:`~twolink_edu.processes.die_with_parent`).

The spawn context (:data:`~twolink_edu.processes.CTX`) and the pool of whole runs
(:func:`~twolink_edu.processes.run_pool`) serve the grader, the site build and the command line too, so they
live beside the rest of the package's processes, in :mod:`twolink_edu.processes`.
"""

from __future__ import annotations

import os
import queue
import time
import traceback
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from twolink_edu.processes import CTX, die_with_parent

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
