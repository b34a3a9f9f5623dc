"""The student's process as the grader sees it: started isolated, asked in plain data, stopped with all it started."""

from __future__ import annotations

import builtins
import contextlib
import os
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.grading import checks, isolation, limits, wire
from twolink_edu.grading.wire import one_line
from twolink_edu.processes import stop_tree

STARTUP_SECONDS = 60.0
"""How long the student's process may take to start (imports) before grading gives up on it."""
INTERRUPT_GRACE_SECONDS = 2.0
"""After a cell's time limit, how long an interrupted cell has to stop before its process is killed."""
WALL_FACTOR = 10.0
"""A call or a cell may take this many times its limit of the clock's time (on a machine busy with others): its own
limit is on the student's process's CPU time, and on its time neither running nor waiting for a CPU (see
:class:`Budget`), so a busy machine costs no points."""


class Budget:
    """What one request has cost the student's process, as the kernel counts it for its main thread
    (``/proc/PID/schedstat``): CPU time, time waiting for a CPU (the machine's load, not the student's), and the
    rest, idle (sleeping, waiting on something).  :meth:`spent`: either of its own past ``seconds``."""

    def __init__(self, pid: int, seconds: float) -> None:
        self.pid, self.seconds, self.start, self.first = pid, seconds, time.monotonic(), _schedstat(pid)

    def spent(self) -> bool:
        wall = time.monotonic() - self.start
        now = _schedstat(self.pid)
        if now is None or self.first is None:  # no such count here: the clock's time, as a limit of its own
            return wall > self.seconds
        run, wait = ((b - a) / 1e9 for a, b in zip(self.first, now, strict=True))
        return run > self.seconds or wall - run - wait > self.seconds


def _schedstat(pid: int) -> tuple[int, int] | None:
    try:
        run, wait, _ = Path(f"/proc/{pid}/schedstat").read_text().split()
        return int(run), int(wait)
    except (OSError, ValueError):
        return None


LIVE_STUDENT_PROCESSES: set[int] = set()
"""The student processes this process runs now (several when gradings run in threads)."""
CHILDREN_LOCK = threading.Lock()
"""Held while a student process is started and registered, and while orphans are stopped: a grading in
another thread must never take a sibling's just-started student process for an orphan."""


def stop_adopted(since: float, known: set[int]) -> None:
    """Stop this process's children that it did not start: orphans of a student's process adopted as a subreaper.

    ``since``: when the grading began (older children are not its); ``known``: children there were then.
    """
    import psutil

    adopted = []
    with CHILDREN_LOCK:
        for child in psutil.Process().children():
            with contextlib.suppress(psutil.Error):
                if child.pid not in known | LIVE_STUDENT_PROCESSES and child.create_time() >= since:
                    adopted += [child, *child.children(recursive=True)]
        for p in adopted:
            with contextlib.suppress(psutil.Error):
                p.kill()
    psutil.wait_procs(adopted, timeout=10)


class StudentProcessDied(Exception):
    """The student's process died (``os._exit``, a crash, memory) while doing what the grader asked."""


class StudentProcessHung(Exception):
    """The student's process did not answer in time."""


class NotebookTimeUp(BaseException):
    """The whole notebook's time is up, in the middle of a test: not a failed test (which catches Exception)."""


def private_folders(work: Path) -> tuple[Path, Path]:
    """The student's HOME and TMPDIR for a grading whose student folder is ``work``: beside it, inside the
    grading's temporary folder (so removed with it), made fresh for each grading and kept across restarts of one."""
    home, tmp = work.parent / "home", work.parent / "tmp"
    for folder in (home, tmp):
        folder.mkdir(mode=0o700, exist_ok=True)
    return home, tmp


@dataclass(frozen=True)
class Confinement:
    """Where and within what the student's process runs: the sandbox (or why none), its CPU seconds."""

    isolation: isolation.Isolation
    cpu_seconds: float = 3600.0


PASSED_ON = frozenset(
    "PATH LANG LANGUAGE TZ PYTHONPATH PYTHONHOME VIRTUAL_ENV CONDA_PREFIX LD_LIBRARY_PATH MUJOCO_GL "
    "TWOLINK_EDU_QUICK".split()
)
"""The only variables of the grader's environment the student's process gets (and the locale's ``LC_*``)."""
RUNTIME_FILES = ("sandbox.py", "wire.py")
"""The student runtime: what the student's process runs, copied beside each other (they import nothing of the
package, which is not in the sandbox's view)."""


def runtime_folder(work: Path) -> Path:
    """The student runtime's files, copied into a folder beside ``work`` (made once for a grading)."""
    folder = work.parent / "runtime"
    if not all((folder / name).is_file() for name in RUNTIME_FILES):
        folder.mkdir(exist_ok=True)
        for name in RUNTIME_FILES:
            shutil.copyfile(Path(__file__).with_name(name), folder / name)
    return folder


def _without_package(path: str) -> str:
    """A ``PYTHONPATH`` without the folders that hold the package."""
    return os.pathsep.join(p for p in path.split(os.pathsep) if p and not isolation.holds_package(Path(p)))


class StudentProcess:
    """The child that runs the student's code; requests and replies in plain data, with time limits."""

    def __init__(self, work: Path, confinement: Confinement, startup: float = STARTUP_SECONDS) -> None:
        import site

        import psutil

        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        sandboxed = confinement.isolation.on
        runtime = runtime_folder(work)
        if sandboxed:
            home, tmp = isolation.WRITABLE / "home", isolation.WRITABLE / "tmp"
        else:
            home, tmp = private_folders(work)
        env = {
            # what the interpreter needs of the grader's environment, nothing else (no tokens, no hidden seed)
            **{k: v for k, v in os.environ.items() if k in PASSED_ON or k.startswith("LC_")},
            "MPLBACKEND": "Agg",
            "OPENBLAS_NUM_THREADS": "1",
            # a HOME and TMPDIR of this grading's own, removed with it: nothing written there (an IPython start-up
            # file, say) reaches the grader, a later kernel or another student; the user's site-packages stay found
            "HOME": str(home), "TMPDIR": str(tmp), "TMP": str(tmp), "TEMP": str(tmp),
            "PYTHONUSERBASE": site.getuserbase(),
        }  # fmt: skip
        if "PYTHONPATH" in env:
            env["PYTHONPATH"] = _without_package(env["PYTHONPATH"])
        me = os.getuid()
        uid = isolation.sandbox_user() if sandboxed else None
        if uid is not None:  # a user of the sandbox's own: its processes are the only ones counted
            nproc = isolation.MAX_PROCESSES + 1
        elif me == 0:
            nproc = 0  # not enforced for root: the grader counts them
        else:
            nproc = isolation.MAX_PROCESSES + sum(1 for q in psutil.process_iter(["uids"]) if q.info["uids"].real == me)
        script = (isolation.RUNTIME if sandboxed else runtime) / "sandbox.py"
        cmd = [
            sys.executable, str(script), str(to_child_r), str(from_child_w),
            "0" if sandboxed else str(os.getpid()),  # the grader, to die with (the sandbox dies with it by itself)
            str(-1 if uid is None else uid),
            f"{confinement.cpu_seconds:.0f}", str(isolation.MEMORY_LIMIT), str(isolation.FILE_SIZE_LIMIT), str(nproc),
        ]  # fmt: skip
        if sandboxed:
            assert confinement.isolation.bwrap is not None
            files = sorted(f for f in work.iterdir() if f.is_file())
            cmd = isolation.command(confinement.isolation.bwrap, cmd, files, runtime)
        # a group of its own where the kernel offers one: the sandbox's two processes and the student's counted too
        self.group = limits.make_group(isolation.MAX_PROCESSES + 3)
        if self.group is not None:
            cmd = self.group.wrap(cmd)
        self.sandboxed = sandboxed
        with CHILDREN_LOCK:
            self.proc = subprocess.Popen(
                cmd,
                cwd=work,
                env=env,
                pass_fds=(to_child_r, from_child_w),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
            LIVE_STUDENT_PROCESSES.add(self.proc.pid)
        for fd in (to_child_r, from_child_w):
            os.close(fd)
        self._buffer = b""  # the rest of the last chunk that held a line's end (it may hold more lines)
        self._parts: list[bytes] = []  # the chunks of a line not yet ended, and their bytes
        self._held = 0
        self._pending = ""
        self.too_much = ""  # why the grader stopped it, if it did
        os.set_blocking(self._to_child, False)  # a child that stops reading cannot block the grader
        self.pid = self.proc.pid  # the process that runs the student's code (in the sandbox: found once it answers)
        self.request_reply({"op": "start"}, startup)
        if sandboxed:  # before any student code runs, the sandbox holds its first process and ours: the deepest
            with contextlib.suppress(psutil.Error, IndexError):
                self.pid = psutil.Process(self.proc.pid).children(recursive=True)[-1].pid

    def _check_processes(self) -> None:
        """Stop the student's code if it runs more than :data:`isolation.MAX_PROCESSES` processes at once, or (where
        no control group holds it: :mod:`.limits`) holds more memory or files than a notebook may (checked while it
        works and after each reply, so the cell or call that went past is the one that dies)."""
        import psutil

        try:
            tree = psutil.Process(self.proc.pid).children(recursive=True)
        except psutil.Error:
            return
        if len(tree) > isolation.MAX_PROCESSES + 2:  # the sandbox's first process and the student's own not counted
            self.too_much = f"it started more than {isolation.MAX_PROCESSES} processes at once and was stopped"
        elif self.sandboxed or self.group is None:
            writable = Path(f"/proc/{self.pid}/root{isolation.WRITABLE}") if self.sandboxed else None
            over = limits.over([] if self.group else [p.pid for p in tree], writable)
            self.too_much = f"{over}, and was stopped" if over else ""
        if self.too_much:
            stop_tree(self.proc)
            raise StudentProcessDied(self._death())

    def _send(self, message: dict, deadline: float) -> None:
        import secrets

        # the reply must carry this id: stale or forged lines are dropped
        self._pending = message["id"] = secrets.token_hex(8)
        data = memoryview((wire.encode(message) + "\n").encode())  # a view: each write moves on, copies nothing
        while data:
            left = deadline - time.monotonic()
            if left <= 0:
                raise StudentProcessHung()
            _, ready, _ = select.select([], [self._to_child], [], min(left, 0.5))
            if not ready:
                if self.proc.poll() is not None:
                    raise StudentProcessDied(self._death())
                continue
            try:
                data = data[os.write(self._to_child, data) :]
            except BlockingIOError:
                continue
            except OSError:
                raise StudentProcessDied(self._death()) from None

    def request_reply(self, message: dict | None, seconds: float, limit: float | None = None) -> dict:
        """Send ``message`` (if any; else wait for the last one's reply) and wait at most ``seconds`` for its reply
        (and, with a ``limit``, while the student's process has spent less than it: :class:`Budget`)."""
        deadline = time.monotonic() + seconds
        budget = Budget(self.pid, limit) if limit is not None else None
        if message is not None:
            self._send(message, deadline)
        while True:
            reply = self._read_line(deadline, budget)
            if reply.get("id") == self._pending:
                self._check_processes()
                return reply

    def _read_line(self, deadline: float, budget: Budget | None = None) -> dict:
        """The next line the child sends, decoded; at most :data:`wire.MAX_BYTES` of it are ever held (a longer one is
        no reply), and each byte is looked at once (a long reply costs its length, not its square)."""
        while (end := self._buffer.find(b"\n")) < 0:
            left = deadline - time.monotonic()
            if left <= 0:
                raise StudentProcessHung()
            ready, _, _ = select.select([self._from_child], [], [], min(left, 0.25))
            self._check_processes()
            if budget is not None and not ready and budget.spent():
                raise StudentProcessHung()
            if ready:
                chunk = os.read(self._from_child, 1 << 20)
                if not chunk:
                    raise StudentProcessDied(self._death())
                if chunk.find(b"\n") < 0:
                    self._parts.append(chunk)
                    self._held += len(chunk)
                    if self._held > wire.MAX_BYTES:
                        raise StudentProcessDied(f"it sent more than {wire.MAX_BYTES >> 20} MiB in one reply")
                    continue
                self._buffer = b"".join([*self._parts, chunk])
                self._parts, self._held = [], 0
            elif self.proc.poll() is not None:
                raise StudentProcessDied(self._death())
        line, self._buffer = self._buffer[:end], self._buffer[end + 1 :]
        if len(line) > wire.MAX_BYTES:
            raise StudentProcessDied(f"it sent more than {wire.MAX_BYTES >> 20} MiB in one reply")
        try:
            reply = wire.decode(line)
        except wire.WireError as err:
            raise StudentProcessDied(f"it sent something that is not a reply ({err})") from None
        if not isinstance(reply, dict):
            raise StudentProcessDied("it sent something that is not a reply")
        return reply

    def interrupt(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGINT)

    def _death(self) -> str:
        if self.too_much:
            return self.too_much
        try:
            code = self.proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            return "it stopped answering"
        return f"it exited with code {code}"

    def stop(self) -> None:
        stop_tree(self.proc)
        if self.group is not None:
            self.group.remove()
        LIVE_STUDENT_PROCESSES.discard(self.proc.pid)
        for fd in (self._to_child, self._from_child):
            with contextlib.suppress(OSError):
                os.close(fd)


class Session:
    """The notebook's cells run in a student process, restarted (cells replayed) whenever it dies or hangs."""

    def __init__(
        self,
        cells: list[tuple[int, str]],
        work: Path,
        cell_timeout: float,
        confinement: Confinement | None = None,
    ) -> None:
        self.cells, self.work, self.cell_timeout = cells, work, cell_timeout
        self.confinement = confinement or Confinement(isolation.available())
        self.replay: list[tuple[int, str]] = []  # the cells that ran to the end (with or without an error)
        self.cell_errors: list[str] = []
        self.child: StudentProcess | None = None
        self.deadline = float("inf")
        self.broken = ""  # why the process could not be started again, if it could not

    def _start(self) -> None:
        """A new student process, the cells that ran before run again in it, all within the notebook's time
        (``TimeoutError`` when it is up); a cell that stops the process when run again is left out from then on."""
        self.stop()
        left = self.deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        try:
            self.child = StudentProcess(self.work, self.confinement, min(STARTUP_SECONDS, left))
        except StudentProcessHung:
            if left < STARTUP_SECONDS:
                raise TimeoutError from None
            raise
        for number, source in list(self.replay):
            left = self.deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            limit = self.cell_timeout * WALL_FACTOR
            try:
                self.child.request_reply({"op": "run", "source": source}, min(limit, left), self.cell_timeout)
            except (StudentProcessDied, StudentProcessHung) as err:
                if isinstance(err, StudentProcessHung) and time.monotonic() >= self.deadline - 0.5:
                    raise TimeoutError from None  # the notebook's time, not the cell's
                self.replay.remove((number, source))
                self.cell_errors.append(
                    f"cell {number} stopped the student's process when it ran again after a restart; left out since"
                )
                return self._start()
        return None

    def restart(self) -> None:
        """:meth:`_start`; if the process cannot be started again, the next request says so (``TimeoutError`` when
        the notebook's time is up)."""
        try:
            self._start()
        except (StudentProcessDied, StudentProcessHung) as err:
            self.stop()
            self.broken = f"it could not be started again: {err or 'it did not answer'}"

    def run_cells(self, deadline: float) -> None:
        """Run every cell; one that kills the process or will not stop is skipped; ``TimeoutError`` at ``deadline``."""
        self.deadline = deadline
        self._start()
        for number, source in self.cells:
            first = (source.strip().splitlines() or [""])[0][:60]
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            limit = min(self.cell_timeout, left)
            try:
                reply = self._run_cell(source, limit)
            except StudentProcessDied as died:
                self.cell_errors.append(f"cell {number} ({first!r}) stopped the student's process ({died}); skipped")
                self.restart()
                continue
            except StudentProcessHung:
                if limit < self.cell_timeout:
                    raise TimeoutError from None
                self.cell_errors.append(
                    f"cell {number} ({first!r}) ran too long (over {self.cell_timeout:g} s) and ignored the interrupt; "
                    "skipped"
                )
                self.restart()
                continue
            if reply.get("error") != "KeyboardInterrupt":  # an interrupted cell is not run again on a restart
                self.replay.append((number, source))
            if not reply.get("ok"):
                if reply.get("error") == "KeyboardInterrupt":
                    what = f"ran too long (over {self.cell_timeout:g} s) and was interrupted"
                elif reply.get("package"):
                    what = (
                        f"needs the package twolink_edu ({reply.get('message')}), which is not there when a notebook "
                        "is graded (graded code may not use it): the cell stopped there and was skipped"
                    )
                else:
                    what = f"raised {reply.get('type')}: {reply.get('message')}"
                self.cell_errors.append(f"cell {number} ({first!r}) {what}")

    def _run_cell(self, source: str, limit: float) -> dict:
        assert self.child is not None
        wall = min(limit * WALL_FACTOR, self.deadline - time.monotonic())
        try:
            return self.child.request_reply({"op": "run", "source": source}, wall, limit)
        except StudentProcessHung:
            self.child.interrupt()
            return self.child.request_reply(None, INTERRUPT_GRACE_SECONDS)

    def ask(self, message: dict, seconds: float, limit: float | None = None) -> dict:
        """One request; if the process dies or hangs, restart it (for the next request) and re-raise."""
        if self.child is None:
            raise StudentProcessDied(self.broken or "it is not running")
        try:
            return self.child.request_reply(message, seconds, limit)
        except BaseException:  # noqa: BLE001  (a time limit in the test, a dead process: its state is unknown)
            try:
                self.restart()
            except TimeoutError:
                raise NotebookTimeUp from None
            raise

    def stop(self) -> None:
        if self.child is not None:
            self.child.stop()
            self.child = None


class Remote:
    """Stands in, in the grader, for one function of the student's notebook: calls go to the student's process."""

    limits_itself = True
    """Its calls are limited by the student's CPU time here (:class:`Budget`), not by the clock in the test."""

    def __init__(self, session: Session, name: str) -> None:
        self.session, self.name = session, name

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        message = {"op": "call", "name": self.name, "args": list(args), "kwargs": kwargs}
        left = self.session.deadline - time.monotonic()  # the whole notebook's limit holds inside a test too
        if left <= 0:
            raise NotebookTimeUp
        wall = checks.TIME_LIMIT * WALL_FACTOR
        try:
            reply = self.session.ask(message, min(wall, left), checks.TIME_LIMIT)
        except StudentProcessHung:
            if left < wall and time.monotonic() >= self.session.deadline - 0.5:
                raise NotebookTimeUp from None
            raise checks.TimeLimitExceeded(
                f"{self.name} did not finish within {checks.TIME_LIMIT:g} s of its CPU time (or as long idle): is "
                "there a loop that never ends?"
            ) from None
        except StudentProcessDied as died:
            raise RuntimeError(f"the student's process died during the call ({died})") from None
        _unchanged(self.name, args, reply.get("args_after"))
        after = reply.get("kwargs_after") if isinstance(reply.get("kwargs_after"), dict) else {}
        _unchanged(self.name, list(kwargs.values()), [after.get(k) for k in kwargs])
        if not reply.get("ok"):
            raise _exception(reply)
        return reply.get("result")


def _unchanged(name: str, sent: list | tuple, after: Any) -> None:
    """An answer may not change the arrays it is given: the tests' inputs stay the grader's (and a test's own)."""
    for k, (original, new) in enumerate(zip(sent, after if isinstance(after, list) else [], strict=False)):
        if isinstance(original, np.ndarray) and isinstance(new, np.ndarray):
            if new.shape != original.shape or not np.array_equal(new, original, equal_nan=True):
                raise AssertionError(
                    f"{name} changed its argument {k + 1} in place: leave the inputs as they are and return a new array"
                )


def _exception(reply: dict) -> BaseException:
    """An exception of the built-in class the student's derives from, with its (one-line) message."""
    kind = getattr(builtins, str(reply.get("error")), None)
    message = one_line(reply.get("message", ""))
    shown = str(reply.get("type") or "Exception")
    if isinstance(kind, type) and issubclass(kind, Exception):
        err = kind(message)
        if shown != kind.__name__:
            err.args = (f"{message} [{shown}]",)
        return err
    return RuntimeError(f"{shown}: {message}")
