"""The plumbing of every learner's training loop, written once; chapters 05-07 print the loops that use it.

* :class:`Budget` -- ``episodes=N`` or ``total_steps=N``, exactly one, and when it is reached.
* :class:`Training` -- ``with Training(...) as run:`` around a loop: NumPy's BLAS on one thread,
  a progress bar and a clock, restored and closed however the loop ends.
* :class:`EpisodeLog` -- ``log=`` of every ``train``: each finished episode as a CSV row, or to a function.
* :class:`Checkpoint` -- a run's checkpoint file: written every ``cfg.checkpoint_every`` episodes
  and at the end (atomically: an interrupted write never leaves half a file), read back when a run
  starts with it there, refused with a clear error if it is damaged or of another run.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import tempfile
import time
import weakref
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.files import Lock, atomic_write


@dataclass(frozen=True)
class Budget:
    """How long a run trains: ``episodes`` (finished episodes) or ``total_steps`` (env steps), exactly one."""

    episodes: int | None = None
    total_steps: int | None = None

    def __post_init__(self) -> None:
        if (self.episodes is None) == (self.total_steps is None):
            raise ValueError("give exactly one budget: episodes=N or total_steps=N")
        value = self.episodes if self.episodes is not None else self.total_steps
        if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
            raise ValueError(f"the budget must be a whole number >= 1, got {value!r}")

    def reached(self, episodes: int, steps: int) -> bool:
        """Whether a run that has finished ``episodes`` episodes in ``steps`` env steps is done."""
        if self.episodes is not None:
            return episodes >= self.episodes
        return steps >= self.total_steps

    def takes(self, episodes: int) -> bool:
        """Whether one more finished episode is recorded after ``episodes``: an episode budget is exact."""
        return self.episodes is None or episodes < self.episodes

    def more(self, episodes: int, steps: int) -> Budget:
        """This budget counted on from ``episodes`` and ``steps`` already done (an agent trained before, going on): as
        Stable-Baselines3's ``learn(total_timesteps, reset_num_timesteps=False)``, it is what is trained more."""
        if self.episodes is not None:
            return Budget(episodes=self.episodes + int(episodes))
        return Budget(total_steps=self.total_steps + int(steps))

    def bar_total(self, agents: int = 1) -> int | None:
        """The progress bar's length in episodes (unknown for a step budget)."""
        return None if self.episodes is None else self.episodes * agents


class EpisodeLog:
    """Where each finished episode goes as it ends: a CSV file, a function, or nowhere (``log=`` of every ``train``).

    ``log`` a function: it is called with each row as a dict (e.g. to write to TensorBoard, see the
    README).  ``log`` a path: one CSV row per episode (``seed``, ``episode``, then the history's
    fields; a NaN, such as a loss before learning starts or the success of an env that reports none, is an empty
    cell), written as the episodes end, so that another program can follow a run.  The file is a
    plain CSV; beside it a marker ``.NAME.twolink-edu`` (JSON) records whose it is -- the run (learner,
    seeds, a hash of the config), its rows and the SHA-256 of its content.  So a log belongs to one
    run, as a checkpoint does: when the run starts (:meth:`start`), a log of this run is cut back to
    the episodes its checkpoint holds (none for a run started anew: the episodes after them are run
    again and logged again, never twice), and any other file -- another run's log, or one that
    twolink-edu did not write or that was changed since -- is refused and left as it is.
    """

    SCHEMA = "twolink-edu/episode-log/1"

    def __init__(self, log: str | Path | Callable[[dict], object] | None, run: dict[str, Any] | None = None) -> None:
        self.path, self.call, self.header, self.run = None, None, None, run
        if log is None or callable(log):
            self.call = log
            return
        if not isinstance(log, (str, Path)):
            raise ValueError(f"log must be a CSV file's path or a function of one row, got {type(log).__name__}")
        self.path = Path(log)
        self.marker = self.path.with_name(f".{self.path.name}.twolink-edu")
        check_writable(self.path, what="log", example="episodes.csv")  # a folder, or one we cannot write: refused

    def __bool__(self) -> bool:
        return self.path is not None or self.call is not None

    def start(self, episodes: int) -> None:
        """The run begins with ``episodes`` episodes done (from its checkpoint): a log of its own is cut back to them,
        any other file refused (see the class)."""
        if self.path is None or not self.path.exists():
            return
        kept = self._ours()
        if kept.get("run") != self.run:
            raise ValueError(
                f"log {self.path} is the episode log of another run ({_run_text(kept.get('run'))}): it is left as it "
                "is; give this run a new file's path"
            )
        with self.path.open(newline="") as f:
            lines = f.read().splitlines(keepends=True)
        self.header = next(csv.reader(lines[:1]), None)
        self.rows = min(episodes, len(lines) - 1)
        content = "".join(lines[: 1 + self.rows]).encode()
        atomic_write(self.path, lambda f: f.write(content))
        self._sha = hashlib.sha256(content)
        self._mark()

    def write(self, row: dict) -> None:
        if self.call is not None:
            self.call(row)
            return
        fresh = self.header is None
        if fresh:
            self.header, self.rows, self._sha = list(row), 0, hashlib.sha256()
            self.path.parent.mkdir(parents=True, exist_ok=True)
        text = io.StringIO()
        csv.writer(text).writerows([*([self.header] if fresh else []), [_cell(row.get(k, "")) for k in self.header]])
        data = text.getvalue().encode()
        with self.path.open("wb" if fresh else "ab") as f:
            f.write(data)
        self.rows += 1
        self._sha.update(data)
        self._mark()

    def _ours(self) -> dict:
        """The marker of a log twolink-edu wrote and that is as it left it; an error for any other file."""
        try:
            kept = json.loads(self.marker.read_text())
            ours = (
                kept["schema"] == self.SCHEMA and kept["sha256"] == hashlib.sha256(self.path.read_bytes()).hexdigest()
            )
        except (OSError, ValueError, KeyError, TypeError):
            ours = False
        if not ours:
            raise ValueError(
                f"log {self.path} exists and is not an episode log of twolink-edu: it is left as it is (nor is a log "
                "it wrote that was changed since); give a new file's path"
            )
        return kept

    def _mark(self) -> None:
        """Record in the marker whose the log is and what it holds now."""
        record = {"schema": self.SCHEMA, "run": self.run, "rows": self.rows, "sha256": self._sha.hexdigest()}
        atomic_write(self.marker, lambda f: f.write(json.dumps(record).encode()))


def run_identity(learner: str, seeds: list[int], cfg: Any) -> dict[str, Any]:
    """What makes a run the one it is, as its episode log records it: the learner, the seeds, the config's hash."""
    config = json.dumps(cfg.as_dict(), sort_keys=True)
    return {"learner": learner, "seeds": [int(s) for s in seeds], "config": hashlib.sha256(config.encode()).hexdigest()}


def going_on_seed(seed: int, episodes: int) -> int:
    """The env seed of a run that continues an agent of ``episodes`` episodes: drawn from the run's ``seed`` and them,
    so that it draws other episodes than the run that made the agent did."""
    return int(np.random.SeedSequence([seed, episodes]).generate_state(1)[0])


def _run_text(run: Any) -> str:
    if not isinstance(run, dict):
        return "unknown"
    return f"{run.get('learner')}, seeds {run.get('seeds')}, config {str(run.get('config'))[:8]}"


def _cell(value: object) -> object:
    """A CSV cell: a whole number without its ``.0`` (lengths, steps, successes), nothing for NaN (a value not there:
    a loss before learning starts, a success an env does not report), anything else as it is."""
    if isinstance(value, float) and value != value:  # NaN
        return ""
    return int(value) if isinstance(value, float) and value.is_integer() else value


class Training:
    """The context of a training loop: one BLAS thread, a progress bar over episodes, the clock, the episode log.

    ``run.share(k)`` is each of ``k`` agents' part of the time since the start (plus ``wall_before``,
    the time of the run before a resume): agents trained together share the machine ``k`` ways.
    """

    def __init__(
        self,
        label: str,
        total: int | None,
        progress: bool,
        done: int = 0,
        wall_before: float = 0.0,
        log: EpisodeLog | None = None,
    ):
        if not isinstance(progress, (bool, np.bool_)):
            raise ValueError(f"progress must be True or False (show a progress bar or not), got {progress!r}")
        self.label, self.total, self.progress, self.done = label, total, progress, done
        self._share = wall_before
        self.log = log or EpisodeLog(None)
        self._logged: dict[int, int] = {}

    def __enter__(self) -> Training:
        self.log.start(self.done)
        self._blas = single_blas_thread()
        self.bar = progress_bar(self.total, self.progress, self.label)
        self.bar.update(self.done)
        self.start = self._last = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.close()
        self._blas.restore_original_limits()

    def elapsed(self) -> float:
        """Seconds since the loop started."""
        return time.perf_counter() - self.start

    def share(self, agents: int = 1) -> float:
        """Each agent's wall time so far, when ``agents`` agents have trained together since the last call."""
        now = time.perf_counter()
        self._share, self._last = self._share + (now - self._last) / agents, now
        return self._share

    def recorded(self, episodes: int, histories: list, seeds: list[int]) -> None:
        """``episodes`` more finished, in the ``histories`` of the agents of ``seeds``: the bar shows the last return
        and the recent success (their means, for a stack), and the new episodes go to the log."""
        self.bar.update(episodes)
        started = [h for h in histories if len(h)] if self.progress else []
        if started:
            ret = np.mean([h["return"][-1] for h in started])
            recent = np.mean([h["success"][-100:].mean() for h in started])  # NaN: an env that reports no success
            self.bar.set_postfix(ret=f"{ret:.1f}", **({"success": f"{recent:.0%}"} if recent == recent else {}))
        if self.log:
            for history, seed in zip(histories, seeds, strict=True):
                first = self._logged.setdefault(seed, self.done if len(seeds) == 1 else 0)
                for i in range(first, len(history)):
                    self.log.write({"seed": seed, "episode": i + 1, **history.row(i)})
                self._logged[seed] = len(history)


class Checkpoint:
    """The checkpoint file of a run of one seed and config (a ``.npz``: the state's arrays and JSON)."""

    def __init__(self, path: str | Path, seed: int, cfg: Any) -> None:
        check_writable(path)
        self.path, self.seed, self.cfg = Path(path), int(seed), cfg
        # another process training on this checkpoint: one line, now (an earlier run of this process, stopped by an
        # exception whose traceback still holds its checkpoint, gives its lock up)
        self.lock = Lock(self.path, "checkpoint path").acquire(take_over=True)
        weakref.finalize(self, self.lock.release)  # released when the run lets go of its checkpoint

    def read(self) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
        """The state saved in the file, or None if there is none; an error if it is another run's."""
        if not self.path.exists():
            return None
        try:
            arrays, meta = load_checkpoint(self.path)
        except ValueError:
            self.lock.release()  # refused: this run writes nothing here, and leaves no lock file beside it
            raise
        try:
            same = meta["seed"] == self.seed and type(self.cfg).from_dict(meta["config"]) == self.cfg
        except (KeyError, TypeError, ValueError):
            same = False
        if not same or "run" not in meta:
            self.lock.release()
            raise ValueError(
                f"checkpoint {self.path} was made with another seed or config: give another checkpoint path to "
                "start this run (the checkpoint is left as it is, to resume with its own seed and config)"
            )
        return arrays, meta["run"]

    def due(self, before: int, after: int) -> bool:
        """Whether a checkpoint falls between ``before`` and ``after`` finished episodes."""
        every = self.cfg.checkpoint_every
        return after // every > before // every

    def write(self, arrays: dict[str, np.ndarray], run: dict[str, Any]) -> None:
        save_checkpoint(self.path, arrays, {"seed": self.seed, "config": self.cfg.as_dict(), "run": run})


def rng_state(rng: np.random.Generator) -> dict:
    return rng.bit_generator.state


def set_rng_state(rng: np.random.Generator, state: dict) -> None:
    rng.bit_generator.state = state


def single_blas_thread():
    """A context in which NumPy's BLAS uses one thread.

    The learners' matrices are small (batch 16-128, layers of 64-200): threading them costs
    more than it gains, and with several processes on few cores OpenBLAS's spinning threads
    slow everything down by an order of magnitude (measured: 1000 -> 120 steps/s).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")  # in effect at once; a context manager (``with``) too


def progress_bar(total: int | None, enabled: bool, desc: str):
    """A tqdm progress bar over episodes (notebook-aware), or a silent stand-in."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="ep", disable=not enabled, leave=True)  # stays, with its last summary


# --- checkpoints ---------------------------------------------------------------------
def save_checkpoint(path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write arrays and JSON-able metadata to ``path`` (``.npz``) atomically: temp file, then rename."""
    atomic_write(path, lambda f: np.savez(f, __meta__=np.array(json.dumps(meta)), **arrays))


def record_out(argv: list[str] | None, prog: str, doc: str, what: str, example: str) -> str:
    """The ``--out FILE`` of a command that measures and writes one JSON record (``python -m ... --out FILE``),
    checked writable before any measuring (:func:`check_writable`); a bad one ends the command in one line, exit 2."""
    import argparse

    parser = argparse.ArgumentParser(prog=prog, description=doc.split("\n\n")[0])
    parser.add_argument("--out", required=True, help=f"the JSON file to write (e.g. {example})")
    args = parser.parse_args(argv)
    try:
        check_writable(args.out, what, example)
    except ValueError as err:
        parser.exit(2, f"error: {err}\n")
    return args.out


def check_writable(path: str | Path, what: str = "checkpoint", example: str = "run.npz") -> None:
    """A clear error now, before any training, if a file cannot be written at ``path`` (a folder, say).

    Nothing is made on the way: the folders the path names are made when the file is written."""
    if str(path).endswith(("/", os.sep)) and not Path(path).is_dir():  # a folder meant, not a file named like it
        raise ValueError(f"{what} {path} ends in '/', a folder's name: give a file path in it, e.g. {path}{example}")
    path = Path(path)
    if path.is_symlink():
        raise ValueError(f"{what} {path} is a symbolic link: it is left as it is; give the path of the {what} itself")
    if path.is_dir():
        raise ValueError(f"{what} {path} is a folder: give the path of a {what} file in it, e.g. {path / example}")
    there = path.parent
    while not there.exists() and there != there.parent:  # the nearest folder that exists, where the others go
        there = there.parent
    if not there.is_dir():
        raise ValueError(f"cannot write {path}: {there} is a file, not a folder; choose a {what} path in a folder")
    try:
        with tempfile.TemporaryFile(dir=there):
            pass
    except OSError as err:
        raise ValueError(
            f"cannot write {path} ({err.strerror or err}): choose a {what} path in a folder you can write to"
        ) from None


def load_checkpoint(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a checkpoint written by :func:`save_checkpoint`; a clear error if it is damaged."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(str(arrays.pop("__meta__")))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise ValueError(
            f"checkpoint {path} cannot be read as a twolink-edu checkpoint ({type(err).__name__}: "
            f"{' '.join(str(err).split())}); it is left as it is: give another checkpoint path to start the run "
            "(twolink-edu writes its checkpoints whole, so a file it cannot read is not one of its own)"
        ) from err
    return arrays, meta
