"""The student runtime: runs the notebook's cells and calls its functions, answering in plain data only.

The grader (:mod:`twolink_edu.grading.session`) copies this file and :mod:`~twolink_edu.grading.wire`
into a folder of its own and runs this one as a script there, in the operating system's sandbox where
there is one (:mod:`.isolation`), where the package is not: this file imports nothing of it (the
standard library, NumPy and IPython only), so no answer can run the package through it.  It talks to
the grader over pipes, one JSON message per line (:mod:`~twolink_edu.grading.wire`):

* ``{"op": "run", "source": ...}`` -- execute one code cell (IPython, so magics work); the reply
  says whether it raised, and what;
* ``{"op": "inspect", "names": [...]}`` -- what each name is: missing, a function, or another
  object, and the module a function comes from;
* ``{"op": "call", "name": ..., "args": ..., "kwargs": ...}`` -- call a function on decoded inputs;
  the reply is its result (or the exception it raised) and the arrays it was given as they are after
  the call.

Nothing here decides a mark: expected values, comparisons and points live in the grader, which
runs no student code.  Before it reads the notebook it drops to the user it is given (a root
grader's sandbox starts as root) and takes its limits; the student's prints go nowhere.
"""

from __future__ import annotations

import builtins
import ctypes
import functools
import os
import signal
import sys
from typing import Any

if __package__:  # imported as a module of the package (its documentation, the tests)
    from twolink_edu.grading import wire
else:  # run by the grader from its copy beside wire.py, where the package is not
    import wire  # type: ignore[no-redef]

one_line = wire.one_line
PR_SET_NO_NEW_PRIVS, PR_SET_PDEATHSIG, PR_SET_CHILD_SUBREAPER = 38, 1, 36


def describe_error(err: BaseException) -> dict[str, str]:
    """The exception as plain data: the built-in class it derives from (for ``raises`` checks) and its message."""
    builtin = next((k for k in type(err).__mro__ if k.__module__ == "builtins"), BaseException)
    return {"error": builtin.__name__, "type": one_line(type(err).__name__, 60), "message": one_line(err)}


class Sandbox:
    """The student's namespace and what the grader may ask of it."""

    def __init__(self) -> None:
        from IPython.core.interactiveshell import InteractiveShell

        self.shell = InteractiveShell.instance()
        self.shell.showtraceback = lambda *a, **k: None  # the grader reports errors; their tracebacks go nowhere
        self.ns = self.shell.user_ns

    def run(self, source: str) -> dict:
        result = self.shell.run_cell(source, store_history=False, silent=True)
        err = result.error_before_exec or result.error_in_exec
        if err is None:
            return {"ok": True}
        reply = {"ok": False, **describe_error(err)}
        if isinstance(err, ImportError) and str(getattr(err, "name", "") or "").split(".")[0] == "twolink_edu":
            reply["package"] = True  # a cell that needs the package, which is not here
        return reply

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
        try:
            reply = {"ok": True, "result": f(*args, **kwargs)}
        except BaseException as err:  # noqa: BLE001  (reported to the grader, which decides)
            reply = {"ok": False, **describe_error(err)}
        reply["args_after"] = [a if _is_array(a) else None for a in args]
        reply["kwargs_after"] = {k: v for k, v in kwargs.items() if _is_array(v)}
        return reply


def _is_array(x: Any) -> bool:
    import numpy as np

    return type(x) is np.ndarray


def serve(fd_in: int, fd_out: int) -> None:
    """Answer the grader's requests until it closes the pipe."""
    reader = os.fdopen(fd_in, "rb")
    start = wire.decode(reader.readline())
    box = Sandbox()
    _send(fd_out, {"ok": True, "ready": True, "id": start.get("id")})
    while line := reader.readline(wire.MAX_BYTES + 1):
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
        if len(data) > wire.MAX_BYTES:
            raise wire.WireError(
                f"{len(data) >> 20} MiB of it, more than an answer can hold ({wire.MAX_BYTES >> 20} MiB)"
            )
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
    payload = memoryview((data + "\n").encode())
    while payload:
        payload = payload[os.write(fd, payload) :]


def become(uid: int) -> None:
    """Drop to user ``uid`` (and its group) with no supplementary groups and no way back (a root sandbox's)."""
    os.setgroups([])
    os.setgid(uid)
    os.setuid(uid)  # from root to another user: every capability is gone
    if os.getuid() != uid or os.geteuid() != uid:
        raise SystemExit("the student runtime could not drop its privileges")


def main(argv: list[str]) -> None:
    fd_in, fd_out, parent, uid, cpu_seconds, memory, file_size, processes = (int(a) for a in argv[1:9])
    libc = ctypes.CDLL(None, use_errno=True)
    if uid >= 0:
        become(uid)
    libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0)
    if parent > 0:  # outside the sandbox: die with the grader, keep what it starts under this process
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)
    # the grader interrupts a cell that runs too long with SIGINT: take it even when started from a process that
    # ignores it (a shell's background job, nohup), which the child would otherwise inherit
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        import resource

        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_seconds, cpu_seconds))  # CPU seconds of each of its processes
        if processes:  # processes of this user at once (the sandbox's own user, or the grader's)
            resource.setrlimit(resource.RLIMIT_NPROC, (processes, processes))
        # a file may grow to file_size: a write beyond fails in the student's cell (EFBIG, "File too large");
        # the signal that would kill the process is ignored
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_size, file_size))
    except (ImportError, ValueError, OSError, AttributeError):
        pass  # not on this system: the machine's own limits apply
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):  # the student's prints and input() go nowhere
        os.dup2(devnull, fd)
    builtins.input = lambda *a, **k: ""
    sys.stdin = open(os.devnull)  # noqa: SIM115
    serve(fd_in, fd_out)


if __name__ == "__main__":
    main(sys.argv)
