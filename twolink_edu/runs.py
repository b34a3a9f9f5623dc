"""A stored run (chapters 08-10): its files, their provenance, and reading them back.

A run is three files in one folder, written atomically, the ``.json`` last (so a run is whole
or absent): ``<name>.npz`` (the per-episode history), ``<name>.weights.npz`` (the final
weights) and ``<name>.json`` (what was trained: figure, curve, learner, seed, budget, config;
the evaluation of the final policy; provenance: package version, git commit, platform, wall
time).  :func:`load` reads one back with a clear error for a damaged or foreign file;
:meth:`StoredRun.agent` rebuilds its trained agent.

The committed full-scale runs ship inside the package (:data:`RESULTS_DIR`, read-only).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
import zipfile
from collections.abc import Collection
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.algos.common import History
from twolink_edu.envs import REACH_ID, EnvSpec, env_spec
from twolink_edu.files import NotOurs, atomic_write

RESULTS_DIR = Path(str(resources.files("twolink_edu") / "results"))
"""The runs shipped with the package (the committed full-scale runs): read them, never write into them."""
SCHEMA = "twolink-edu/run/1"
REQUIRED_META = {"figure": str, "curve": str, "learner": str, "seed": int, "episodes": int, "config": dict}
REQUIRED_HISTORY = ("return", "length", "success")


def run_name(figure: str, curve: str, seed: int) -> str:
    """The file stem of a run, e.g. ``fig7_parameter-noise_seed3``."""
    return f"{figure}_{curve.replace(' ', '-').lower()}_seed{seed}"


RUN_FILES = (".npz", ".weights.npz", ".json")
"""The suffixes of a run's three files, in the order they are written (the ``.json`` last: a run is whole or absent)."""


def files_of(out_dir: Path, name: str) -> list[Path]:
    """The paths of run ``name``'s three files in ``out_dir``."""
    return [Path(out_dir) / f"{name}{suffix}" for suffix in RUN_FILES]


def check_free(out_dir: Path, name: str) -> None:
    """A one-line :class:`~twolink_edu.files.NotOurs` if any of run ``name``'s files is in ``out_dir`` already:
    a stored run, or someone's file of that name, is never replaced."""
    taken = [p for p in files_of(out_dir, name) if p.exists() or p.is_symlink()]
    if taken:
        raise NotOurs(
            f"{taken[0]} is there already: a run is written only where none of its files is, and nothing is "
            f"replaced; move it out of {out_dir}, or use another --results folder"
        )


def write(out_dir: Path, name: str, meta: dict, history: History, weights: dict[str, np.ndarray]) -> Path:
    """Write a run's three files into ``out_dir``, each atomically, the ``.json`` last; returns its path.

    Refused (:func:`check_free`) if any of them is there already."""
    check_free(out_dir, name)
    arrays = {k: history[k] for k in history.keys()}
    atomic_write(out_dir / f"{name}.npz", lambda f: np.savez_compressed(f, **arrays))
    atomic_write(out_dir / f"{name}.weights.npz", lambda f: np.savez_compressed(f, **weights))
    atomic_write(out_dir / f"{name}.json", lambda f: f.write(json.dumps(meta, indent=1).encode()))
    return out_dir / f"{name}.json"


def provenance(commit: str, dirty: bool | None, stack: tuple[list[int], float] | None) -> dict[str, Any]:
    """Where and with what a run was made; ``stack``: the seeds it trained beside and the stack's seconds."""
    return {
        "twolink_edu": __import__("twolink_edu").__version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores",
        "platform": platform_fingerprint(),
        "trained_with": {
            "seeds": stack[0],
            "note": "one stack of seeds in one process; wall_time_s (and the history's wall_time) is this "
            "seed's share of the stack's time: each stretch of it divided by the seeds still training",
            "stack_elapsed_s": stack[1],
        }
        if stack
        else "alone",
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def made_here() -> dict[str, Any]:
    """Where and with what a record that is not a run (a timing, a set of evaluations) was made, now."""
    return {k: v for k, v in provenance(git_commit(), git_dirty(), None).items() if k != "trained_with"}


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


def platform_fingerprint() -> dict[str, Any]:
    """What decides a run's floating-point rounding: the CPU, the BLAS library and its kernel, NumPy's SIMD paths.

    Two machines with the same fingerprint give the same numbers bit for bit; between different
    ones the numbers agree to rounding at first and drift apart over training (see the README).
    """
    from threadpoolctl import threadpool_info

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # NumPy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features
    blas = [
        f"{lib.get('internal_api')} {lib.get('version')} {lib.get('architecture')}"
        for lib in threadpool_info()
        if lib.get("user_api") == "blas"
    ]
    return {
        "cpu": _cpu_model(),
        "blas": blas,
        "numpy_simd": sorted(k for k, on in features.items() if on),
        "numpy": np.__version__,
        "machine": platform.machine(),
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@dataclass
class StoredRun:
    """A run read back: its metadata (``meta``) and per-episode ``history``."""

    meta: dict
    history: History
    path: Path | None = None

    @property
    def wall_time_s(self) -> float:
        """Seconds of training: the history's last ``wall_time``, which a resumed run carries on from its checkpoint.

        A run resumed by an earlier version of the package has only the time since the resume in
        ``meta["wall_time_s"]``; its history holds the whole.
        """
        return float(self.history["wall_time"][-1])

    @property
    def trained_here(self) -> bool:
        """Whether this machine has the platform the run was trained on: then its numbers repeat bit for bit."""
        return self.meta["provenance"].get("platform") == platform_fingerprint()

    @property
    def env_record(self) -> dict:
        """The environment the run trained and was evaluated on (runs stored before this was kept: the paper's arm)."""
        return self.meta.get("env", {"id": REACH_ID, "kwargs": {}})

    @property
    def env(self) -> EnvSpec:
        """That environment, to make: an id, or a factory with its keyword arguments."""
        return env_spec(self.env_record["id"], self.env_record["kwargs"])

    def agent(self) -> Any:
        """The run's trained agent, rebuilt from its config and final weights: ``agent().act(obs)``."""
        weights_path = None if self.path is None else self.path.with_suffix(".weights.npz")
        if weights_path is None or not weights_path.exists():
            raise DamagedRun(f"stored run {self.path} has no weights file ({weights_path}): it kept only its history")
        try:
            with np.load(weights_path, allow_pickle=False) as data:
                weights = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
            raise DamagedRun(f"the weights of stored run {self.path} are damaged ({err})") from None
        from twolink_edu.algos import registry

        try:
            learner = registry.get(self.meta["learner"])
        except ValueError as err:
            raise DamagedRun(f"stored run {self.path}: {err}") from None
        agent = learner.Agent.new(self.env, learner.Config.from_dict(self.meta["config"]), int(self.meta["seed"]))
        try:
            agent.set_weights(weights)
        except ValueError as err:
            raise DamagedRun(f"stored run {self.path}: {err}") from None
        agent.history = self.history
        return agent


class DamagedRun(ValueError):
    """A stored run that cannot be read: damaged, incomplete, or not a twolink-edu run (``path``: its ``.json``;
    ``reason``: what is wrong with it, without the remedy)."""

    def __init__(self, message: str, path: Path | None = None, reason: str | None = None) -> None:
        super().__init__(message)
        self.path, self.reason = path, reason or message


TRAINED: dict[str, Collection[str]] = {"figures": ()}
"""The figures ``twolink-edu reproduce`` trains, as the layer above says (:mod:`twolink_edu.experiments` hands its
table over when it is imported): the remedy of a damaged run may name them, this module knows none of its own."""


def trained_figures(figures: Collection[str]) -> None:
    """Say which figures ``reproduce`` trains (``figures``, a live view: a figure added to it later counts too)."""
    TRAINED["figures"] = figures


def load(json_path: str | Path, figures: Collection[str] | None = None) -> StoredRun:
    """Read a stored run (``.json`` + ``.npz``); a :class:`DamagedRun` error if either is damaged or not ours.

    ``figures``: the figures ``twolink-edu reproduce`` trains, which the error's remedy may name (default: those
    :func:`trained_figures` was handed).
    """
    json_path = Path(json_path)
    figures = TRAINED["figures"] if figures is None else figures
    try:
        meta = _read_meta(json_path)
        arrays = _read_history(json_path.with_suffix(".npz"), meta["episodes"])
    except DamagedRun as err:
        raise DamagedRun(
            f"stored run {json_path} cannot be read: {err}; {_remedy(json_path, figures)}", json_path, str(err)
        ) from None
    history = History(tuple(arrays))
    history.load({f"history_{k}": v for k, v in arrays.items()})
    return StoredRun(meta, history, json_path)


def _remedy(json_path: Path, figures: Collection[str]) -> str:
    """What to do about a damaged run: a command that works where it lies, never one that deletes it."""
    if json_path.parent.resolve() == RESULTS_DIR.resolve():
        return (
            "the runs shipped with twolink-edu are damaged: reinstall it from where you installed it "
            "(pip install --force-reinstall --no-deps followed by that wheel or folder), or in a git checkout "
            "restore them (git checkout -- twolink_edu/results)"
        )
    figure = next((f for f in sorted(figures, key=len, reverse=True) if json_path.stem.startswith(f"{f}_")), None)
    if figure and json_path.stem.rsplit("_seed", 1)[-1].isdigit():
        return (
            f"train it again with `twolink-edu reproduce {figure} --results {json_path.parent} --resume"
            f"{_budget(json_path, figure)}`, which moves damaged runs' files into {json_path.parent / DAMAGED}/ "
            "(nothing is deleted) and trains them anew"
        )
    return f"it is not one of twolink-edu's runs by its name: restore it, or move it out of {json_path.parent}"


def _budget(json_path: Path, figure: str) -> str:
    """The ``--seeds``/``--episodes`` options that train a damaged run again with the budget of its folder's runs.

    Its own metadata says the episodes if it can still be read, else another run of the figure beside it does;
    the seeds cover it and every run beside it. Nothing known: the defaults (the paper's budget).
    """
    beside = sorted(
        p for p in json_path.parent.glob(f"{figure}_*_seed*.json") if p.stem.rsplit("_seed", 1)[1].isdigit()
    )
    seeds = [int(p.stem.rsplit("_seed", 1)[1]) for p in [json_path, *beside]]
    episodes = None
    for path in [json_path, *beside]:
        try:
            episodes = int(json.loads(path.read_text())["episodes"])
            break
        except (OSError, ValueError, KeyError, TypeError):
            continue
    return f" --seeds {max(seeds) + 1}" + (f" --episodes {episodes}" if episodes else "")


DAMAGED = "damaged"
"""The folder, inside a results folder, where ``reproduce --resume`` moves a damaged run's files before training it."""


def set_aside(json_path: Path) -> list[Path]:
    """Move a damaged run's files (``.json``, ``.npz``, ``.weights.npz``) into ``damaged/`` beside them; never delete.

    A file already there of the same name is kept too: the new one gets a numbered name.
    """
    return move_into_damaged(
        [json_path, json_path.with_suffix(".npz"), json_path.with_suffix(".weights.npz")], json_path.parent
    )


def move_into_damaged(paths: list[Path], results: Path) -> list[Path]:
    """Move ``paths`` (those that exist) into ``results/damaged/``, a file already there kept under a numbered name."""
    into = results / DAMAGED
    if into.is_symlink() or (into.exists() and not into.is_dir()):
        raise NotOurs(f"{into} is not a folder of {results} (a link, or a file): move it out of the way, and resume")
    into.mkdir(exist_ok=True)
    moved = []
    for path in paths:
        if not (path.exists() or path.is_symlink()):
            continue
        dest, n = into / path.name, 1
        while dest.exists():
            dest, n = into / f"{path.name}.{n}", n + 1
        os.replace(path, dest)
        moved.append(dest)
    return moved


def _read_meta(path: Path) -> dict:
    try:
        meta = json.loads(path.read_text())
    except OSError as err:
        raise DamagedRun(f"{type(err).__name__}: {err.strerror or err}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DamagedRun(f"its metadata is not valid JSON ({' '.join(str(err).split())})") from None
    if not isinstance(meta, dict):
        raise DamagedRun(f"its metadata is a JSON {type(meta).__name__}, not an object")
    if meta.get("schema") != SCHEMA:
        raise DamagedRun(f"schema is {meta.get('schema')!r}, expected {SCHEMA!r}")
    for key, kind in REQUIRED_META.items():
        if not isinstance(meta.get(key), kind) or isinstance(meta.get(key), bool):
            raise DamagedRun(f"its metadata lacks {key!r} (a {kind.__name__})")
    if meta["episodes"] < 1:
        raise DamagedRun(f"its metadata says {meta['episodes']} episodes")
    evaluation = meta.get("evaluation")
    if not (isinstance(evaluation, dict) and all(k in evaluation for k in ("success_rate", "mean_return"))):
        raise DamagedRun("its metadata lacks 'evaluation' (success_rate and mean_return)")
    return meta


def _read_history(path: Path, episodes: int) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise DamagedRun(f"its history {path.name} is missing") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise DamagedRun(
            f"its history {path.name} is damaged ({' '.join(str(err).split()) or type(err).__name__})"
        ) from None
    for key in REQUIRED_HISTORY:
        if key not in arrays:
            raise DamagedRun(f"its history {path.name} lacks {key!r}")
    for key, a in arrays.items():
        if a.shape != (episodes,) or not np.issubdtype(a.dtype, np.number):
            raise DamagedRun(f"its history {path.name} has {key!r} of shape {a.shape}, expected ({episodes},) numbers")
    return arrays
