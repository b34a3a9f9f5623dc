"""The rules on answers, enforced while they run: inside the student's process, from before its first cell.

What an answer may not do is decided by what it does, not by the names in its source
(:mod:`.rules` is only a fast first pass, for clear messages):

* **run the package's code** while it is graded -- however it got hold of it (an import, a name built
  at run time, a module attribute used as a side channel, a re-exported or copied function): a
  profile function sees every Python function that runs during the call, and any whose code lives in
  the package's files is recorded;
* **reach past its own process** while it is graded: start a process or a thread, send a signal,
  open a socket, take a frame (the way to the grader's side of this process), walk the garbage
  collector or use ctypes.  An audit hook (:func:`sys.addaudithook`: it cannot be removed) refuses
  these with a ``RuntimeError`` and records them;
* **switch the watch off**: setting another profile or trace function, or changing the watch's code,
  is refused at any time; other threads running when a call begins are recorded.

Each record is written at once to a pipe of its own that only the grader reads, so nothing the answer
does afterwards can take it back (closing the pipe is itself seen).  The grader scores a question 0
when a record names it.  What this cannot stop -- code that rewrites the interpreter's memory before
the first call, say -- is the operating system's sandbox's to contain (:mod:`.isolation`): there an
answer can at worst spoil its own grade.
"""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

REACHING = frozenset(
    "os.fork os.forkpty os.system os.exec os.posix_spawn os.spawn os.kill os.killpg subprocess.Popen "
    "_thread.start_new_thread sys._getframe sys._current_frames gc.get_objects gc.get_referrers gc.get_referents "
    "socket.connect socket.bind socket.sendto pty.spawn".split()
)
"""Audit events an answer may not raise while it is graded."""
FRAMES = frozenset({"tb_frame", "gi_frame", "cr_frame", "ag_frame"})
"""Attributes that lead to a frame (``object.__getattr__`` events), refused while an answer is graded."""


class Watch:
    """Arm around each graded call (:meth:`arm`, :meth:`disarm`); records go to the file descriptor ``record``."""

    def __init__(self, record: int) -> None:
        import twolink_edu

        os.set_blocking(record, False)  # a flood of records cannot block the answer; the first ones are in the pipe
        self.record = record
        package = Path(twolink_edu.__file__).parent
        own = {__file__, str(package / "grading" / "sandbox.py")}  # the watch's and the sandbox's own code
        self._seen: set[str] = set()  # what this call has recorded (cleared by arm: each call records its own)
        self._profile = _profile_for(record, str(package) + os.sep, frozenset(own), self._seen)
        self._hook = _hook_for(self._profile, record, {Watch.arm.__code__, Watch.disarm.__code__})
        sys.addaudithook(self._hook)
        self.own_threads = set(threading._active)  # noqa: SLF001  (ours: the main one and the parent watchdog)

    def arm(self) -> None:
        """Watch the calling thread until :meth:`disarm` (refused if armed already: a call inside a call)."""
        others = set(sys._current_frames()) - self.own_threads
        if others:
            _write(self.record, f"reach:{len(others)} other thread(s) running when the answer was called")
        self._seen.clear()
        sys.setprofile(self._profile)

    def disarm(self) -> None:
        sys.setprofile(None)


def _write(fd: int, line: str) -> None:
    try:
        os.write(fd, (line.replace("\n", " ")[:200] + "\n").encode())
    except OSError:
        pass  # full or closed: the grader sees the closed pipe, and the first records are already in it


def _profile_for(record: int, package: str, own_files: frozenset[str], seen: set[str]):
    """The profile function: records the package's functions that run while armed (each once per call: ``seen``)."""

    def profile(frame, event, arg, _write=_write, _fd=record, _package=package, _own=own_files, _seen=seen):
        if event == "call":
            where = frame.f_code.co_filename
            if where.startswith(_package) and where not in _own:  # named by its file: a copy's globals may lie
                module = "twolink_edu." + where[len(_package) : -len(".py")].replace(os.sep, ".")
                name = f"{module.removesuffix('.__init__')}:{frame.f_code.co_qualname}"
                if name not in _seen:
                    _seen.add(name)
                    _write(_fd, "package:" + name)

    return profile


def _hook_for(profile, record: int, own: set):
    """The audit hook: refuses what an armed call may not do, and a change of the watch at any time."""
    state = {"armed": None, "busy": False}  # the frame that armed (the grader's call), only the hook can reach it

    def refuse(what: str) -> None:
        _write(record, f"reach:{what}")
        raise RuntimeError(f"{what} is not allowed in a graded answer")

    def hook(event: str, args: tuple) -> None:
        if state["busy"]:
            return
        if event in ("sys.setprofile", "sys.settrace"):
            state["busy"] = True
            try:
                caller = sys._getframe(1)  # 0: this hook (called from C), 1: who called sys.setprofile
            finally:
                state["busy"] = False
            if event == "sys.setprofile" and caller.f_code in own:
                grader = caller.f_back
                if caller.f_code is Watch.arm.__code__ and state["armed"] is None:
                    state["armed"] = grader
                    return
                if caller.f_code is Watch.disarm.__code__ and state["armed"] is grader:
                    state["armed"] = None
                    return
            refuse(f"`{event}`")
        elif event == "object.__setattr__" and args and args[0] in (profile, hook):
            refuse("changing the grader's watch")
        elif state["armed"] is not None:
            if event in REACHING or event.startswith("ctypes.") or event.startswith("socket."):
                refuse(f"`{event}`")
            if event == "object.__getattr__" and len(args) > 1 and args[1] in FRAMES:
                refuse(f"`.{args[1]}`")

    return hook
