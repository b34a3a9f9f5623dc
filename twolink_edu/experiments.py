"""The paper's experiments (chapters 08-10): what each figure trains, and the stored result of each run.

* :data:`EXPERIMENTS` -- Fig. 6 (DDPG, A3C, DPPO with the paper's shared values) and Fig. 7
  (DDPG with action noise and with parameter noise, the Fig. 7 networks).
* :func:`run` -- train one curve for one seed and store it as ``<dir>/<fig>_<curve>_seed<k>.npz``
  (the per-episode history) and ``.json`` (provenance: config, seed, budget, package version,
  git commit, NumPy and Python versions, wall time, and the evaluation of the final policy on the
  evaluation set), both written atomically.  DDPG runs keep a checkpoint while they train, so an
  interrupted run resumes where it stopped.
* :func:`load` -- read a stored run back, with a clear error for a damaged or foreign file.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.algos import a3c, ddpg, ppo
from twolink_edu.algos.common import History
from twolink_edu.evaluation import evaluate

ENV_ID = "twolink_edu/Reach-v0"
RESULTS_DIR = Path(__file__).resolve().parents[1] / "book" / "results"
SCHEMA = "twolink-edu/run/1"


@dataclass(frozen=True)
class Curve:
    """One curve of a figure: a learner module and its config."""

    learner: Any
    cfg: Any


EXPERIMENTS: dict[str, dict[str, Curve]] = {
    "fig6": {
        "DDPG": Curve(ddpg, ddpg.Config()),
        "A3C": Curve(a3c, a3c.Config(workers=2)),
        "DPPO": Curve(ppo, ppo.Config(workers=2)),
    },
    "fig7": {
        "action noise": Curve(ddpg, ddpg.Config.fig7()),
        "parameter noise": Curve(ddpg, ddpg.Config.fig7(noise="param")),
    },
}
"""Each figure's curves.  A3C and DPPO use two workers (this machine's cores, the paper's one per core)."""


def run_name(figure: str, curve: str, seed: int) -> str:
    return f"{figure}_{curve.replace(' ', '-').lower()}_seed{seed}"


def git_commit() -> str:
    """The commit of the package's checkout, or "unknown" outside a git checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def git_dirty() -> bool | None:
    """Whether the checkout had uncommitted changes (None outside a git checkout)."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return bool(out.stdout.strip()) if out.returncode == 0 else None


def _none_if_nan(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def run(
    figure: str,
    curve: str,
    seed: int,
    episodes: int = 2000,
    out_dir: str | Path = RESULTS_DIR,
    eval_episodes: int = 100,
) -> Path:
    """Train one curve of one figure for one seed and store the result; returns the ``.json`` path."""
    if figure not in EXPERIMENTS or curve not in EXPERIMENTS[figure]:
        known = {f: list(c) for f, c in EXPERIMENTS.items()}
        raise ValueError(f"unknown experiment {figure!r} / {curve!r}; known: {known}")
    spec = EXPERIMENTS[figure][curve]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    name = run_name(figure, curve, seed)
    commit, dirty = git_commit(), git_dirty()  # the code as it is when the run starts
    start = time.perf_counter()
    if spec.learner is ddpg:
        checkpoint = out_dir / ".checkpoints" / f"{name}_{episodes}.npz"
        agent = ddpg.train(ENV_ID, spec.cfg, seed=seed, episodes=episodes, checkpoint=checkpoint)
    else:
        agent = spec.learner.train(ENV_ID, spec.cfg, seed=seed, episodes=episodes)
    wall = time.perf_counter() - start
    result = evaluate(agent.act, ENV_ID, episodes=eval_episodes)
    history = agent.history
    arrays = {k: history[k] for k in history.keys()}
    meta = {
        "schema": SCHEMA,
        "figure": figure,
        "curve": curve,
        "learner": spec.learner.__name__.rsplit(".", 1)[-1],
        "seed": seed,
        "episodes": episodes,
        "config": _jsonable(spec.cfg),
        "evaluation": {
            "episodes": eval_episodes,
            "mean_return": result.mean_return,
            "success_rate": result.success_rate,
            "mean_steps_to_success": _none_if_nan(result.mean_steps_to_success),
        },
        "wall_time_s": wall,
        "provenance": {
            "twolink_edu": __import__("twolink_edu").__version__,
            "git_commit": commit,
            "git_dirty": dirty,
            "numpy": np.__version__,
            "python": platform.python_version(),
            "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores",
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        },
    }
    _atomic_write(out_dir / f"{name}.npz", lambda f: np.savez_compressed(f, **arrays))
    _atomic_write(out_dir / f"{name}.json", lambda f: f.write(json.dumps(meta, indent=1).encode()))
    if spec.learner is ddpg and checkpoint.exists():
        checkpoint.unlink()
    return out_dir / f"{name}.json"


def _jsonable(cfg: Any) -> dict:
    from dataclasses import asdict

    d = asdict(cfg)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@dataclass
class StoredRun:
    """A run read back: its metadata (``meta``) and per-episode ``history``."""

    meta: dict
    history: History


def load(json_path: str | Path) -> StoredRun:
    """Read a stored run (``.json`` + ``.npz``); a clear error if either is damaged or not ours."""
    json_path = Path(json_path)
    try:
        meta = json.loads(json_path.read_text())
        if meta.get("schema") != SCHEMA:
            raise ValueError(f"schema is {meta.get('schema')!r}, expected {SCHEMA!r}")
        with np.load(json_path.with_suffix(".npz"), allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        history = History(tuple(arrays))
        history.load({f"history_{k}": v for k, v in arrays.items()})
        if len(history) != meta["episodes"]:
            raise ValueError(f"it holds {len(history)} episodes, its metadata says {meta['episodes']}")
    except (OSError, ValueError, KeyError, TypeError, json.JSONDecodeError) as err:
        raise ValueError(
            f"stored run {json_path} cannot be read ({type(err).__name__}: {err}); "
            "rerun it with `twolink-edu reproduce --resume`, which replaces damaged runs"
        ) from err
    return StoredRun(meta, history)


def _run_task(task: tuple[str, str, int, int, str, int]) -> str:
    figure, curve, seed, episodes, out_dir, eval_episodes = task
    return str(run(figure, curve, seed, episodes, out_dir, eval_episodes))


def reproduce(
    figures: list[str],
    seeds: int = 5,
    episodes: int = 2000,
    out_dir: str | Path = RESULTS_DIR,
    resume: bool = False,
    jobs: int = 1,
    progress: bool = True,
    eval_episodes: int = 100,
) -> dict[str, dict[str, list[StoredRun]]]:
    """Run every curve of ``figures`` for seeds ``0 .. seeds-1``; returns the stored runs by figure and curve.

    With ``resume``, finished runs with the same budget and config are kept and interrupted DDPG
    runs continue from their checkpoints; damaged runs are redone.  Without it, an existing
    result is an error (nothing is overwritten silently).  ``jobs`` runs in parallel processes
    (A3C and DPPO start two worker processes each on top).
    """
    from concurrent.futures import ProcessPoolExecutor

    from tqdm.auto import tqdm

    from twolink_edu.algos.parallel import CTX

    if seeds < 1 or episodes < 1 or jobs < 1:
        raise ValueError(f"seeds, episodes and jobs must be >= 1, got {seeds}, {episodes}, {jobs}")
    out_dir = Path(out_dir)
    todo = []
    for figure in figures:
        if figure not in EXPERIMENTS:
            raise ValueError(f"unknown experiment {figure!r}; known: {list(EXPERIMENTS)}")
        for curve, spec in EXPERIMENTS[figure].items():
            for seed in range(seeds):
                path = out_dir / f"{run_name(figure, curve, seed)}.json"
                if path.exists():
                    if not resume:
                        raise ValueError(f"{path} exists: pass --resume to keep finished runs, or delete it to redo it")
                    try:
                        stored = load(path)
                        if stored.meta["episodes"] == episodes and stored.meta["config"] == _jsonable(spec.cfg):
                            continue
                    except ValueError:
                        pass  # damaged: redo it
                todo.append((figure, curve, seed, episodes, str(out_dir), eval_episodes))
    bar = tqdm(total=len(todo), desc="runs", unit="run", disable=not progress)
    try:
        if jobs == 1:
            for task in todo:
                bar.set_postfix_str(f"{task[0]} {task[1]} seed {task[2]}")
                _run_task(task)
                bar.update(1)
        else:
            with ProcessPoolExecutor(max_workers=jobs, mp_context=CTX) as pool:
                for _ in pool.map(_run_task, todo):
                    bar.update(1)
    finally:
        bar.close()
    return {figure: stored_runs(figure, out_dir) for figure in figures}


def stored_runs(figure: str, out_dir: str | Path = RESULTS_DIR) -> dict[str, list[StoredRun]]:
    """Every stored run of a figure, by curve (seeds in order); a clear error if there are none."""
    out_dir = Path(out_dir)
    runs: dict[str, list[StoredRun]] = {}
    for curve in EXPERIMENTS[figure]:
        prefix = run_name(figure, curve, 0).rsplit("_seed", 1)[0]
        paths = sorted(out_dir.glob(f"{prefix}_seed*.json"), key=lambda p: int(p.stem.rsplit("seed", 1)[1]))
        if paths:
            runs[curve] = [load(p) for p in paths]
    if not runs:
        raise ValueError(f"no stored runs of {figure} in {out_dir}: run `twolink-edu reproduce {figure}` first")
    return runs
