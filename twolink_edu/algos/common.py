"""What every learner shares: the training history, checkpoints, progress bars, environment checks.

* :class:`History` -- per-episode records (return, length, success, wall time, ...) as arrays.
* :func:`save_checkpoint` / :func:`load_checkpoint` -- one ``.npz`` file of arrays plus JSON
  metadata, written to a temporary file and renamed, so an interrupted write never leaves a
  half-written checkpoint; a corrupt file gives a clear error.
* :func:`progress_bar` -- tqdm (notebook-aware) over episodes, or nothing.
* :func:`box_spaces` -- the learners accept any Gymnasium env with Box observations and actions.
"""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.files import atomic_write


@dataclass(frozen=True)
class SharedSettings:
    """The values the paper gives for all three learners (§6.2); every learner's ``Config`` extends these."""

    gamma: float = 0.9
    """Discount factor (paper §6.2)."""
    lr_actor: float = 1e-4
    """Adam learning rate of the actor / policy (paper §6.2)."""
    lr_critic: float = 2e-4
    """Adam learning rate of the critic / value network (paper §6.2)."""
    hidden_sizes: tuple[int, ...] = (200, 200)
    """Hidden layers (paper §6.2: two fully connected layers of 200, for all learners)."""
    max_episode_steps: int = 300
    """Cap on episode length (paper §6.2)."""
    dtype: str = "float32"
    """Network precision (ours: float32 for speed; the tests use float64)."""


@dataclass(frozen=True)
class OnPolicySettings(SharedSettings):
    """What A3C and PPO/DPPO add: their worker processes and the Gaussian policy's floor."""

    workers: int = 0
    """Worker processes; 0 = one per CPU core (paper: "each core of the server is a thread")."""
    parallel: bool = True
    """Worker processes (True) or the same workers taking turns in one process, deterministic (False)."""
    min_std: float = 1e-4
    """Floor of the policy's standard deviation, in half-range units (lineage)."""

    @property
    def n_workers(self) -> int:
        return self.workers or os.cpu_count() or 1


class TrainingDiverged(FloatingPointError):
    """A loss or a parameter became NaN or infinite."""


class History:
    """Per-episode training records: ``history["return"]`` is an array over the episodes."""

    def __init__(self, fields: tuple[str, ...]) -> None:
        self.fields = fields
        self._data: dict[str, list[float]] = {f: [] for f in fields}

    def append(self, **values: float) -> None:
        if set(values) != set(self.fields):
            raise ValueError(f"history needs exactly the fields {self.fields}, got {sorted(values)}")
        for k, v in values.items():
            self._data[k].append(float(v))

    def __getitem__(self, field: str) -> np.ndarray:
        return np.asarray(self._data[field])

    def __len__(self) -> int:
        return len(self._data[self.fields[0]])

    def keys(self) -> tuple[str, ...]:
        return self.fields

    def moving_mean(self, field: str = "return", window: int = 100) -> np.ndarray:
        """The mean of the last ``window`` episodes at each episode (the paper's 100-episode smoothing)."""
        x = self[field]
        c = np.cumsum(np.insert(x, 0, 0.0))
        n = np.minimum(np.arange(1, len(x) + 1), window)
        return (c[1:] - c[np.arange(1, len(x) + 1) - n]) / n

    def state(self) -> dict[str, np.ndarray]:
        return {f"history_{k}": self[k] for k in self.fields}

    def load(self, state: dict[str, np.ndarray]) -> None:
        self._data = {k: list(np.asarray(state[f"history_{k}"], dtype=float)) for k in self.fields}


def box_spaces(env: gym.Env) -> tuple[int, gym.spaces.Box]:
    """Observation size and action space of an env with flat Box spaces, or a clear error."""
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
        raise ValueError(f"the learners need a flat Box observation space, got {obs_space}")
    if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
        raise ValueError(f"the learners need a flat Box action space (continuous actions), got {act_space}")
    if not (np.all(np.isfinite(act_space.low)) and np.all(np.isfinite(act_space.high))):
        raise ValueError(f"the action space must be bounded (actions are scaled to its bounds), got {act_space}")
    return int(obs_space.shape[0]), act_space


def check_finite(name: str, value: float | np.ndarray) -> None:
    """Raise :class:`TrainingDiverged` if ``value`` is NaN or infinite (before it reaches the weights)."""
    if not np.all(np.isfinite(value)):
        raise TrainingDiverged(f"{name} is not finite")


def diverged_at(err: TrainingDiverged, episode: int, step: int) -> TrainingDiverged:
    """The same error, saying where it happened and what to try."""
    return TrainingDiverged(
        f"training diverged in episode {episode}, step {step}: {err}; "
        "try smaller learning rates, or check the environment's rewards and observations"
    )


def single_blas_thread():
    """A context in which NumPy's BLAS uses one thread.

    The learners' matrices are small (batch 16-128, layers of 64-200): threading them costs
    more than it gains, and with several processes on few cores OpenBLAS's spinning threads
    slow everything down by an order of magnitude (measured: 1000 -> 120 steps/s).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")  # call .restore_original_limits() when done


def progress_bar(total: int | None, enabled: bool, desc: str):
    """A tqdm progress bar over episodes (notebook-aware), or a silent stand-in."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="ep", disable=not enabled, leave=False)


def budget(episodes: int | None, total_steps: int | None) -> tuple[int | None, int | None]:
    """Check that exactly one of ``episodes`` and ``total_steps`` is a positive whole number."""
    if (episodes is None) == (total_steps is None):
        raise ValueError("give exactly one budget: episodes=N or total_steps=N")
    value = episodes if episodes is not None else total_steps
    if not (isinstance(value, (int, np.integer)) and value >= 1):
        raise ValueError(f"the budget must be a whole number >= 1, got {value!r}")
    return episodes, total_steps


def check_seeds(seeds) -> list[int]:
    """The seeds of a stack of agents as a list of ints: at least one, all distinct, or a clear error."""
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct whole numbers, at least one, got {seeds}")
    return seeds


def rng_state(rng: np.random.Generator) -> dict:
    return rng.bit_generator.state


def set_rng_state(rng: np.random.Generator, state: dict) -> None:
    rng.bit_generator.state = state


# --- checkpoints ---------------------------------------------------------------------
def save_checkpoint(path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    """Write arrays and JSON-able metadata to ``path`` (``.npz``) atomically: temp file, then rename."""
    atomic_write(path, lambda f: np.savez(f, __meta__=np.array(json.dumps(meta)), **arrays))


def check_writable(path: str | Path) -> None:
    """A clear error now, before any training, if a file cannot be written at ``path``."""
    import tempfile

    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path.parent):
            pass
    except OSError as err:
        raise ValueError(
            f"cannot write {path} ({err.strerror or err}): choose a checkpoint path in a folder you can write to"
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
            f"checkpoint {path} cannot be read ({type(err).__name__}: {err}); "
            "it may be damaged: delete it to start the run over"
        ) from err
    return arrays, meta


def describe_config(cfg: Any) -> list[tuple[str, Any, str]]:
    """``(field, value, docstring)`` for each field of a learner's ``Config`` dataclass, in order.

    The docstring under each field names its source (paper §6.2, lineage, ours, or a reference).
    """
    import ast
    import dataclasses
    import inspect
    import textwrap

    docs: dict[str, str] = {}
    for klass in reversed(type(cfg).__mro__):  # base classes first; a subclass's docstring wins
        if not dataclasses.is_dataclass(klass):
            continue
        body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        for node, nxt in zip(body, body[1:], strict=False):
            if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())
    return [(f.name, getattr(cfg, f.name), docs.get(f.name, "")) for f in dataclasses.fields(cfg)]


def check_config(
    cfg: Any,
    positive: tuple[str, ...] = (),
    unit: tuple[str, ...] = (),
    whole: tuple[str, ...] = (),
    nonnegative_whole: tuple[str, ...] = (),
    nonnegative: tuple[str, ...] = (),
    fraction: tuple[str, ...] = (),
    flags: tuple[str, ...] = (),
) -> None:
    """Validate a learner's ``Config`` fields by kind, naming the first bad field and what it must be.

    ``positive``: finite numbers > 0; ``nonnegative``: finite numbers >= 0; ``unit``: numbers in
    [0, 1]; ``fraction``: numbers in (0, 1]; ``whole``: whole numbers >= 1; ``nonnegative_whole``:
    whole numbers >= 0; ``flags``: True or False.  Also checks ``dtype`` and ``hidden_sizes``
    (a non-empty sequence of whole numbers >= 1, stored as a tuple).  A bool is not a number here.
    """
    name = type(cfg).__name__

    def fail(field: str, what: str) -> None:
        raise ValueError(f"{name}.{field} must be {what}, got {getattr(cfg, field)!r}")

    def number(v: Any) -> bool:
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and np.isfinite(v)

    def integer(v: Any) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    kinds = [
        (positive, lambda v: number(v) and v > 0, "a positive number"),
        (nonnegative, lambda v: number(v) and v >= 0, "a number >= 0"),
        (unit, lambda v: number(v) and 0.0 <= v <= 1.0, "in [0, 1]"),
        (fraction, lambda v: number(v) and 0.0 < v <= 1.0, "in (0, 1]"),
        (whole, lambda v: integer(v) and v >= 1, "a whole number >= 1"),
        (nonnegative_whole, lambda v: integer(v) and v >= 0, "a whole number >= 0"),
        (flags, lambda v: isinstance(v, (bool, np.bool_)), "True or False"),
    ]
    for fields, ok, what in kinds:
        for f in fields:
            if not ok(getattr(cfg, f)):
                fail(f, what)
    h = cfg.hidden_sizes
    if not (isinstance(h, (tuple, list)) and len(h) >= 1 and all(integer(x) and x >= 1 for x in h)):
        fail("hidden_sizes", "a non-empty tuple of whole numbers >= 1, e.g. (200, 200)")
    if cfg.dtype not in ("float32", "float64"):
        fail("dtype", "'float32' or 'float64'")
    object.__setattr__(cfg, "hidden_sizes", tuple(int(x) for x in h))
