"""The stored PPO/DPPO runs' env steps, corrected from their own episodes (re-runnable).

A PPO/DPPO history used to record an episode's ``steps`` as the env steps before its worker's rollout of
that round plus the episode's length: right only for an episode that began and ended within one rollout as its
first.  An episode that began in an earlier rollout was placed up to a rollout too late, and one that ended after
others in the same rollout too early.  The true index, the env steps done when the episode ended, needs nothing
the history does not hold: a worker's env steps are the sum of its episodes' lengths, every rollout is
``rollout_steps`` long, and a round counts its workers' rollouts in worker order (:func:`true_steps`).

``python -m twolink_edu.book.ppo_steps`` rewrites the steps of every PPO/DPPO run in the committed runs
(``--results DIR``: another folder's) whose steps are exactly what the old rule gives (:func:`old_steps`), and
records the correction in the run's JSON under ``corrections``; a run already corrected is left as it is, and a
run whose steps are neither is refused.  Only the ``steps`` of the history changes.
"""

from __future__ import annotations

import argparse
import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.files import atomic_write
from twolink_edu.runs import RESULTS_DIR

WHAT = (
    "history steps: the env steps done when each episode ended (they were the steps before its worker's rollout "
    "of that round plus the episode's length), from each worker's episode lengths"
)


def _ends(lengths, workers, rollout_steps: int, n_workers: int) -> tuple[np.ndarray, np.ndarray]:
    """Each episode's round-start index for its worker (the env steps of every earlier round and of the workers
    before it in its round) and the step of that rollout at which it ended (1 for the first)."""
    done = np.zeros(n_workers, dtype=np.int64)  # each worker's env steps so far
    start, end = np.empty(len(lengths)), np.empty(len(lengths))
    for i, (length, w) in enumerate(zip(np.asarray(lengths, int), np.asarray(workers, int), strict=True)):
        done[w] += length
        rollout, at = divmod(int(done[w]) - 1, rollout_steps)  # the rollout of worker w in which it ended
        start[i], end[i] = (rollout * n_workers + w) * rollout_steps, at + 1
    return start, end


def true_steps(lengths, workers, rollout_steps: int, n_workers: int) -> np.ndarray:
    """The env steps done when each episode ended, from the episodes' lengths and workers (in recorded order)."""
    start, end = _ends(lengths, workers, rollout_steps, n_workers)
    return start + end


def old_steps(lengths, workers, rollout_steps: int, n_workers: int) -> np.ndarray:
    """What the history recorded before the correction: the round-start index plus the episode's length."""
    start, _ = _ends(lengths, workers, rollout_steps, n_workers)
    return start + np.asarray(lengths, float)


def correct(json_path: Path) -> str:
    """Correct one stored run's steps in place: ``"corrected"``, ``"already correct"`` or ``"not PPO"``; a
    ValueError if its steps are neither the old rule's nor the true ones."""
    meta = json.loads(Path(json_path).read_text())
    if meta["learner"] != "ppo":
        return "not PPO"
    npz = Path(json_path).with_suffix(".npz")
    with np.load(npz, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    args = (arrays["length"], arrays["worker"], meta["config"]["rollout_steps"], meta["config"]["workers"])
    right, wrong = true_steps(*args), old_steps(*args)
    if np.array_equal(arrays["steps"], right):
        return "already correct"
    if not np.array_equal(arrays["steps"], wrong):
        raise ValueError(f"{npz.name}: its steps are neither the old rule's nor the true ones; it is left as it is")
    arrays["steps"] = right.astype(arrays["steps"].dtype)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    atomic_write(npz, lambda f: f.write(buffer.getvalue()))
    from twolink_edu.runs import git_commit

    note = {"what": WHAT, "by": "python -m twolink_edu.book.ppo_steps", "git_commit": git_commit(),
            "when": time.strftime("%Y-%m-%dT%H:%M:%S%z")}  # fmt: skip
    meta["corrections"] = [*meta.get("corrections", []), note]
    atomic_write(json_path, lambda f: f.write(json.dumps(meta, indent=1).encode()))
    return "corrected"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m twolink_edu.book.ppo_steps", description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", default=None, help="the folder of stored runs (default: the committed ones)")
    args = parser.parse_args(argv)
    folder: Any = Path(RESULTS_DIR if args.results is None else args.results)
    try:
        for path in sorted(folder.glob("*_seed*.json")):
            if (found := correct(path)) != "not PPO":
                print(f"{path.name}: {found}")
    except ValueError as err:
        print(f"error: {err}")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
