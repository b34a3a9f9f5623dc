"""An agent in one file and back: ``agent.save(path)`` and ``<learner>.Agent.load(path)``, for every learner.

The file is a ``.npz`` of the agent's arrays (networks, optimiser statistics, history; DDPG's
replay buffer only if asked for, as Stable-Baselines3 leaves it out of ``save``) and a JSON
record: the learner, its config, the seed, the spaces it acts in and its other values.  No
pickle is written or read, so loading a file runs no code from it.  It is written atomically.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.files import atomic_write

SCHEMA = "twolink-edu/agent/1"


def save(path: str | Path, learner: str, agent: Any, arrays: dict[str, np.ndarray], values: dict) -> Path:
    """Write ``agent`` (its config, ``arrays`` and JSON-able ``values``) to ``path``; returns the path."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path} is a folder: give the path of a file to save the agent to, e.g. {path / 'agent.npz'}")
    record = {
        "schema": SCHEMA,
        "learner": learner,
        "config": agent.cfg.as_dict(),
        "obs_dim": int(agent.obs_dim),
        "action_low": agent.bounds.low.tolist(),
        "action_high": agent.bounds.high.tolist(),
        "values": values,
    }
    atomic_write(path, lambda f: np.savez(f, __agent__=np.array(json.dumps(record)), **arrays))
    return path


def read(path: str | Path, learner: str) -> tuple[dict, dict[str, np.ndarray]]:
    """The record and arrays of an agent saved by :func:`save`; a clear error if it is not one, or another learner's."""
    path = Path(path)
    if not path.is_file():
        where = "is a folder" if path.is_dir() else "does not exist"
        raise ValueError(f"{path} {where}: give the path of a file written by agent.save(path)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        record = json.loads(str(arrays.pop("__agent__")))
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise ValueError(
            f"{path} is not an agent saved by twolink-edu ({type(err).__name__}): save one with agent.save(path)"
        ) from None
    if not isinstance(record, dict) or record.get("schema") != SCHEMA:
        raise ValueError(f"{path} is not an agent saved by twolink-edu (schema {record.get('schema')!r})")
    if record.get("learner") != learner:
        found = record.get("learner")
        raise ValueError(
            f"{path} holds an agent of {found}, not of {learner}: load it with "
            f"twolink_edu.algos.{found}.Agent.load(path)"
        )
    return record, arrays


def spaces(record: dict) -> tuple[int, gym.spaces.Box]:
    """The observation size and the action space an agent was made for."""
    low, high = (np.asarray(record[k], dtype=np.float32) for k in ("action_low", "action_high"))
    return int(record["obs_dim"]), gym.spaces.Box(low, high, dtype=np.float32)
