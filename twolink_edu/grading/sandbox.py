"""The student's process: runs the notebook's cells and calls its functions, answering in plain data only.

The grader (:mod:`twolink_edu.grading.grade`) starts this module as a child process in a session
of its own (in the operating system's sandbox where there is one) and talks to it over pipes, one
JSON message per line (:mod:`~twolink_edu.grading.wire`):

* ``{"op": "run", "source": ...}`` -- execute one code cell (IPython, so magics work); the reply
  says whether it raised, and what;
* ``{"op": "inspect", "names": [...]}`` -- what each name is: missing, a function, or another
  object, and the module a function comes from;
* ``{"op": "call", "name": ..., "args": ..., "kwargs": ...}`` -- call a function on decoded inputs;
  the reply is its result (or the exception it raised) and the arrays it was given as they are after
  the call; what the answer did while it ran is written to a third pipe (:mod:`~twolink_edu.grading.watch`).

Nothing here decides a mark: expected values, comparisons and points live in the grader, which
runs no student code.  The student's prints go nowhere.  This process dies with the grader
(parent-death signal and watchdog), and is a subreaper, so whatever it starts stays under it
until the grader stops the whole tree.
"""

from __future__ import annotations

import builtins
import contextlib
import functools
import os
import signal
import sys
from typing import Any

from twolink_edu.grading import wire
from twolink_edu.grading.watch import Watch
from twolink_edu.grading.wire import one_line

MEMORY_LIMIT = 8 << 30
"""Bytes of address space the student's process may use (a runaway allocation fails there, not on the machine)."""
FILE_SIZE_LIMIT = 256 << 20
"""Bytes any one file the student's process writes may hold (a runaway write fails there, not on the grader's disk)."""


def describe_error(err: BaseException) -> dict[str, str]:
    """The exception as plain data: the built-in class it derives from (for ``raises`` checks) and its message."""
    builtin = next((k for k in type(err).__mro__ if k.__module__ == "builtins"), BaseException)
    return {"error": builtin.__name__, "type": one_line(type(err).__name__, 60), "message": one_line(err)}


class Sandbox:
    """The student's namespace and what the grader may ask of it."""

    def __init__(self, record: int) -> None:
        from IPython.core.interactiveshell import InteractiveShell

        self.shell = InteractiveShell.instance()
        self.shell.showtraceback = lambda *a, **k: None  # the grader reports errors; their tracebacks go nowhere
        with contextlib.suppress(ImportError):
            import tqdm

            tqdm.tqdm.monitor_interval = 0  # no monitor thread: a thread left running is recorded when a call begins
        self.watch = Watch(record)  # the last thing before the student's first cell
        self.ns = self.shell.user_ns

    def run(self, source: str) -> dict:
        result = self.shell.run_cell(source, store_history=False, silent=True)
        err = result.error_before_exec or result.error_in_exec
        return {"ok": True} if err is None else {"ok": False, **describe_error(err)}

    def inspect(self, names: list[str]) -> dict:
        found = {}
        for name in names:
            if name not in self.ns:
                found[name] = {"kind": "missing"}
                continue
            obj = self.ns[name]
            target = obj.func if isinstance(obj, functools.partial) else obj
            module = getattr(target, "__module__", None)
            found[name] = {
                "kind": "function" if callable(obj) else "other",
                "type": one_line(type(obj).__name__, 60),
                "module": module if isinstance(module, str) else "",
            }
        return {"ok": True, "names": found}

    def call(self, name: str, args: list, kwargs: dict) -> dict:
        f = self.ns.get(name)
        out, failed = None, None
        self.watch.arm()
        try:
            out = f(*args, **kwargs)
        except BaseException as err:  # noqa: BLE001  (reported to the grader, which decides)
            failed = err
        finally:
            self.watch.disarm()  # before anything of the sandbox's own runs
        reply = {"ok": True, "result": out} if failed is None else {"ok": False, **describe_error(failed)}
        reply["args_after"] = [a if _is_array(a) else None for a in args]
        reply["kwargs_after"] = {k: v for k, v in kwargs.items() if _is_array(v)}
        return reply


def _is_array(x: Any) -> bool:
    import numpy as np

    return type(x) is np.ndarray


def serve(fd_in: int, fd_out: int, record: int) -> None:
    """Answer the grader's requests until it closes the pipe; what answers do while graded goes to ``record``."""
    reader = os.fdopen(fd_in, "rb")
    start = wire.decode(reader.readline())
    box = Sandbox(record)
    _send(fd_out, {"ok": True, "ready": True, "id": start.get("id")})
    for line in reader:
        request: dict = {}
        try:
            request = wire.decode(line)
            op = request["op"]
            if op == "run":
                reply = box.run(request["source"])
            elif op == "inspect":
                reply = box.inspect(request["names"])
            elif op == "call":
                reply = box.call(request["name"], request["args"], request["kwargs"])
            else:
                reply = {"ok": False, "error": "ValueError", "type": "ValueError", "message": f"unknown op {op!r}"}
        except (wire.WireError, KeyError, TypeError, AttributeError) as err:
            reply = {"ok": False, "error": "ValueError", "type": "ValueError", "message": one_line(err)}
        reply["id"] = request.get("id") if isinstance(request, dict) else None
        _send(fd_out, reply)


def _send(fd: int, reply: dict) -> None:
    try:
        data = wire.encode(reply)
    except wire.WireError as err:  # the student's function returned something that is not plain data
        data = wire.encode(
            {
                "ok": False,
                "error": "TypeError",
                "type": "TypeError",
                "message": f"the function returned something the grader cannot read: {one_line(err)}",
                "id": reply.get("id"),
            }
        )
    payload = (data + "\n").encode()
    while payload:
        payload = payload[os.write(fd, payload) :]


def main(argv: list[str]) -> None:
    from twolink_edu.processes import adopt_orphans, die_with_parent

    fd_in, fd_out, parent, cpu_seconds, processes, record = (int(a) for a in argv[1:7])
    # the grader interrupts a cell that runs too long with SIGINT: take it even when started from a process that
    # ignores it (a shell's background job, nohup), which the child would otherwise inherit
    signal.signal(signal.SIGINT, signal.default_int_handler)
    die_with_parent(os.getppid() if parent == -1 else parent)  # -1: in the sandbox, whose first process is the parent
    adopt_orphans()
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds))  # CPU seconds of each of its processes
        if processes:  # processes of the grader's user at once (not enforced for root: the grader counts them)
            resource.setrlimit(resource.RLIMIT_NPROC, (processes, processes))
        # a file may grow to FILE_SIZE_LIMIT: a write beyond fails in the student's cell (EFBIG, "File too large")
        # instead of filling the grader's disk; the signal that would kill the process is ignored
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (FILE_SIZE_LIMIT, FILE_SIZE_LIMIT))
    except (ImportError, ValueError, OSError, AttributeError):
        pass  # not on this system: the machine's own limits apply
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):  # the student's prints and input() go nowhere
        os.dup2(devnull, fd)
    builtins.input = lambda *a, **k: ""
    sys.stdin = open(os.devnull)  # noqa: SIM115
    serve(fd_in, fd_out, record)


if __name__ == "__main__":
    main(sys.argv)
