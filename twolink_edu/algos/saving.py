"""An agent in one file and back: ``agent.save(path)`` and ``<learner>.Agent.load(path)``, for every learner.

The file is a ``.npz`` of the agent's arrays (networks, optimiser statistics, history; DDPG's
replay buffer only if asked for, as Stable-Baselines3 leaves it out of ``save``) and a JSON
record: the learner, its config, the seed, the spaces it acts in and its other values.  No
pickle is written or read, so loading a file runs no code from it.  It is written atomically,
and never over a file that is not an agent of twolink-edu.

A file is not trusted: :func:`load` reads the record and the arrays' headers first (their shapes
and types, from the ``.npz``'s members, without their data), checks every field, the size the
config implies and each array's shape against the agent the config makes, and only then reads
the arrays -- refusing NaN or infinite weights.  Each defect is one ``ValueError`` naming the field.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.lib import format as npy

from twolink_edu.algos.common import ADDED_FIELDS
from twolink_edu.files import atomic_write

SCHEMA = "twolink-edu/agent/1"
RECORD = "__agent__"
MAX_RECORD_CHARS = 1 << 20
"""The longest JSON record a saved agent may have (its config, spaces and values: a few kilobytes)."""
MAX_DIM = 10_000
"""The most observation or action dimensions a saved agent may have."""
MAX_FLOATS = 1 << 28
"""The most floats a saved agent's config may imply (networks, their copies and optimisers, the replay): 1 GiB in
float32.  Ten times the paper's replay and a network of 2000 x 2000 fit."""
MAX_EPISODES = 10_000_000
"""The most episodes a saved agent's history may hold."""


def save(path: str | Path, learner: str, agent: Any, arrays: dict[str, np.ndarray], values: dict) -> Path:
    """Write ``agent`` (its config, ``arrays`` and JSON-able ``values``) to ``path``; returns the path.

    A file already at ``path`` is replaced only if it is an agent saved by twolink-edu (only its record is read).
    """
    if str(path).endswith(("/", os.sep)):
        raise ValueError(f"{path} names a folder: give the path of a file to save the agent to, e.g. {path}agent.npz")
    path = Path(path)
    if path.is_symlink():
        raise ValueError(f"{path} is a symbolic link: it is left as it is; save the agent to a file's own path")
    if path.is_dir():
        raise ValueError(f"{path} is a folder: give the path of a file to save the agent to, e.g. {path / 'agent.npz'}")
    if path.exists() and not is_agent_file(path):
        raise ValueError(
            f"{path} exists and is not an agent saved by twolink-edu: it is left as it is; "
            "choose another path or remove the file"
        )
    record = {
        "schema": SCHEMA,
        "learner": learner,
        "config": agent.cfg.as_dict(),
        "obs_dim": int(agent.obs_dim),
        "action_low": agent.bounds.low.tolist(),
        "action_high": agent.bounds.high.tolist(),
        "values": values,
    }
    atomic_write(path, lambda f: np.savez(f, **{RECORD: np.array(json.dumps(record))}, **arrays))
    return path


def is_agent_file(path: str | Path) -> bool:
    """Whether ``path`` is a file :func:`save` wrote (its record has our schema), reading only the record."""
    try:
        with zipfile.ZipFile(path) as zf:
            return _record(zf).get("schema") == SCHEMA
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return False


def learner_of(path: str | Path) -> str:
    """The learner whose agent :func:`save` wrote at ``path`` (its record's ``learner``), reading only the record;
    a one-line error for a file that is not one."""
    record, _ = _opened(Path(path))
    if not isinstance(record.get("learner"), str):
        raise ValueError(f"{path} is not an agent saved by twolink-edu (its record names no learner)")
    return record["learner"]


def _opened(path: Path) -> tuple[dict, dict[str, tuple[tuple[int, ...], np.dtype]]]:
    """The record and the arrays' headers of an agent file (no array read), or a one-line error if it is not one."""
    if not path.is_file():
        where = "is a folder" if path.is_dir() else "does not exist"
        raise ValueError(f"{path} {where}: give the path of a file written by agent.save(path)")
    try:
        with zipfile.ZipFile(path) as zf:
            record, headers = _record(zf), _headers(zf)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise ValueError(
            f"{path} is not an agent saved by twolink-edu ({type(err).__name__}): save one with agent.save(path)"
        ) from None
    if record.get("schema") != SCHEMA:
        raise ValueError(f"{path} is not an agent saved by twolink-edu (schema {record.get('schema')!r})")
    return record, headers


def load(path: str | Path, cls: Any, build: Callable[[int, gym.spaces.Box, Any, dict], Any]) -> Any:
    """The agent of learner ``cls.LEARNER`` saved at ``path``: every field and array checked before it is used.

    ``build(obs_dim, action_space, cfg, values)`` makes the untrained agent the record describes; its
    ``state()`` says which arrays the file must hold and of what shape, its ``value_kinds(cfg)`` what
    the values are (see :func:`check_values`), and ``load_state`` takes them.
    """
    path = Path(path)
    record, headers = _opened(path)
    learner = cls.LEARNER
    if record.get("schema") != SCHEMA:
        raise ValueError(f"{path} is not an agent saved by twolink-edu (schema {record.get('schema')!r})")
    if record.get("learner") != learner:
        found = record.get("learner")
        raise ValueError(
            f"{path} holds an agent of {found}, not of {learner}: load it with "
            f"twolink_edu.algos.{found}.Agent.load(path)"
        )
    cfg = _config(path, record, cls.Config)
    obs_dim, space = spaces(record, path)
    _check_size(path, cfg, obs_dim, space.shape[0])
    values = record.get("values")
    if not isinstance(values, dict):
        raise ValueError(f"{path}: the record's values must be a JSON object, got {type(values).__name__}")
    check_values(path, values, cls.value_kinds(cfg), space.shape[0])
    agent = build(obs_dim, space, cfg, values)
    expected = {k: (v.shape, v.dtype) for k, v in agent.state()[0].items()}
    arrays = _arrays(path, headers, expected)
    agent.load_state(arrays, values)
    return agent


def spaces(record: dict, path: str | Path = "the record") -> tuple[int, gym.spaces.Box]:
    """The observation size and the action space an agent was made for; a clear error for a bad one."""
    obs_dim = record.get("obs_dim")
    if isinstance(obs_dim, bool) or not isinstance(obs_dim, int) or not 1 <= obs_dim <= MAX_DIM:
        raise ValueError(f"{path}: obs_dim must be a whole number in [1, {MAX_DIM}], got {obs_dim!r:.60}")
    bounds = []
    for key in ("action_low", "action_high"):
        value = record.get(key)
        if not (isinstance(value, list) and 1 <= len(value) <= MAX_DIM and all(_number(v) for v in value)):
            raise ValueError(f"{path}: {key} must be a list of 1 to {MAX_DIM} finite numbers, got {value!r:.60}")
        bounds.append(np.asarray(value, dtype=np.float32))
    low, high = bounds
    if low.shape != high.shape or not np.all(low < high):
        raise ValueError(f"{path}: action_low and action_high must be as long as each other, each low < its high")
    return obs_dim, gym.spaces.Box(low, high, dtype=np.float32)


def check_values(path: str | Path, values: dict, kinds: dict[str, Any], act_dim: int, prefix: str = "values") -> None:
    """Each of ``values``' fields of the kind ``kinds`` names, or an error naming the field.

    A kind is ``"count"`` (a whole number >= 0), ``"number"`` (NaN allowed, as JSON writes it),
    ``"positive"`` / ``"nonnegative"`` (finite numbers > 0 / >= 0), ``"rng"`` (a NumPy generator's
    state), ``"list"``, ``"actions"`` (``act_dim`` finite numbers), ``None`` (the field is null) or a
    dict of kinds (the field an object with those fields).
    """
    for key, kind in kinds.items():
        field = f"{prefix}.{key}"
        if key not in values:
            raise ValueError(f"{path}: the record lacks {field}: the file is not a whole agent; save it again")
        value = values[key]
        if isinstance(kind, dict):
            if not isinstance(value, dict):
                raise ValueError(f"{path}: {field} must be a JSON object, got {value!r:.60}")
            check_values(path, value, kind, act_dim, field)
            continue
        ok, what = {
            "count": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 0, "a whole number >= 0"),
            "number": (lambda v: isinstance(v, (int, float)) and not isinstance(v, bool), "a number"),
            "positive": (lambda v: _number(v) and v > 0, "a number > 0"),
            "nonnegative": (lambda v: _number(v) and v >= 0, "a number >= 0"),
            "rng": (_rng_state, "a NumPy generator's state"),
            "list": (lambda v: isinstance(v, list), "a list"),
            "actions": (lambda v: isinstance(v, list) and len(v) == act_dim and all(_number(x) for x in v),
                        f"a list of {act_dim} finite numbers"),
            None: (lambda v: v is None, "null"),
        }[kind]  # fmt: skip
        if not ok(value):
            raise ValueError(f"{path}: {field} must be {what}, got {value!r:.60}")


# --- reading without trusting ---------------------------------------------------------------------
def _record(zf: zipfile.ZipFile) -> dict:
    """The JSON record of an open ``.npz``, its size checked from its header before it is read."""
    with zf.open(f"{RECORD}.npy") as f:
        shape, dtype = _header(f)
        if shape != () or dtype.kind != "U" or dtype.itemsize // 4 > MAX_RECORD_CHARS:
            raise ValueError(f"the record is not a JSON text of at most {MAX_RECORD_CHARS} characters")
        record = json.loads(str(np.frombuffer(f.read(dtype.itemsize), dtype=dtype)[0]))
    if not isinstance(record, dict):
        raise ValueError("the record is not a JSON object")
    return record


def _header(f) -> tuple[tuple[int, ...], np.dtype]:
    """The shape and dtype in an ``.npy`` header (the stream is left at the data)."""
    version = npy.read_magic(f)
    if version not in ((1, 0), (2, 0)):
        raise ValueError(f"an .npy format version {version} that np.savez does not write")
    read = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
    shape, _, dtype = read(f)
    return tuple(int(n) for n in shape), np.dtype(dtype)


def _headers(zf: zipfile.ZipFile) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each array's shape and dtype, by name, from the members' headers alone."""
    headers = {}
    for name in zf.namelist():
        if not name.endswith(".npy"):
            raise ValueError(f"a member {name!r} that np.savez does not write")
        if name != f"{RECORD}.npy":
            with zf.open(name) as f:
                headers[name[: -len(".npy")]] = _header(f)
    return headers


def _config(path: Path, record: dict, config_class: type) -> Any:
    config = record.get("config")
    if not isinstance(config, dict):
        raise ValueError(f"{path}: the record's config must be a JSON object, got {config!r:.60}")
    try:
        return config_class.from_dict(config)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path}: the record's config is not a valid one ({' '.join(str(err).split())})") from None


def _check_size(path: Path, cfg: Any, obs_dim: int, act_dim: int) -> None:
    """Refuse a config that implies more floats than :data:`MAX_FLOATS`, before anything of that size is made."""
    sizes = [obs_dim + act_dim, *cfg.hidden_sizes, 2 * act_dim]  # a bound on each of the learners' networks
    parameters = sum((n_in + 1) * n_out for n_in, n_out in zip(sizes, sizes[1:], strict=False))
    parameters += 2 * sum(cfg.hidden_sizes)  # LayerNorm's gains and biases
    replay = getattr(cfg, "replay_size", 0) * (2 * obs_dim + act_dim + 2)
    floats = 10 * parameters + replay  # networks, targets, perturbed copies, optimiser moments; the replay
    if floats > MAX_FLOATS:
        raise ValueError(
            f"{path}: the record's config (hidden_sizes {list(cfg.hidden_sizes)}, obs_dim {obs_dim}, "
            f"replay_size {getattr(cfg, 'replay_size', 0)}) implies {floats:.3g} floats, more than the "
            f"{MAX_FLOATS:.3g} a saved agent may hold: the file is damaged or not an agent of twolink-edu"
        )


def _arrays(path: Path, headers: dict, expected: dict[str, tuple[tuple[int, ...], np.dtype]]) -> dict[str, np.ndarray]:
    """The file's arrays, read once each header matches what the agent needs; weights must be finite.

    Every array of ``expected`` but the history's (``history_*``, any one length; a field of
    :data:`~twolink_edu.algos.common.ADDED_FIELDS` may be absent) and the replay's (``replay_*``, all or none) must be
    there with its shape and dtype; nothing else may be.  A3C's and PPO's optimiser statistics (``opt_pi``, ``opt_v``)
    may be absent too: files saved before they were kept have none.
    """
    history = {k for k in expected if k.startswith("history_")}
    replay = {k for k in expected if k.startswith("replay_")}
    unknown = sorted(set(headers) - set(expected))
    if unknown:
        raise ValueError(f"{path} holds arrays an agent of this learner does not have: {unknown[:5]}")
    need = set(expected) - history - replay
    if replay & set(headers):
        need |= replay
    for name in sorted(need | history):
        if name not in headers and (name.removeprefix("history_") in ADDED_FIELDS or name in ("opt_pi", "opt_v")):
            continue  # what the learners save since a later version: a history reads NaN, an optimiser starts anew
        if name not in headers:
            raise ValueError(f"{path} lacks the array {name!r}: the file is not a whole agent; save it again")
        shape, dtype = headers[name]
        want_shape, want_dtype = expected[name]
        if name in history:
            want_shape = shape if len(shape) == 1 and shape[0] <= MAX_EPISODES else (f"<= {MAX_EPISODES}",)
            want_dtype = np.dtype(np.float64)
        if shape != want_shape or dtype != want_dtype:
            raise ValueError(
                f"{path}: the array {name!r} is {dtype} of shape {shape}; this agent's config needs {want_dtype} "
                f"of shape {want_shape}"
            )
    if len({headers[k][0] for k in history if k in headers}) > 1:
        raise ValueError(f"{path}: the history's arrays are not all as long (one value per episode each)")
    with np.load(path, allow_pickle=False) as data:
        arrays = {name: data[name] for name in headers}
    for name, value in arrays.items():
        if name not in history and value.dtype.kind == "f" and not np.isfinite(value).all():
            raise ValueError(
                f"{path}: the array {name!r} holds NaN or infinite values (a diverged agent): save another one"
            )
    return arrays


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)


def _rng_state(state: Any) -> bool:
    """Whether ``state`` is the state of NumPy's default bit generator (tried on a scratch generator)."""
    try:
        np.random.PCG64().state = state
    except (TypeError, ValueError, KeyError, OverflowError):
        return False
    return True
