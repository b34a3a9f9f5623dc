"""What every learner shares: the training history, generator states, checks of envs, seeds and numbers.

* :class:`History` -- per-episode records (return, length, success, wall time, ...) as arrays.
* :func:`box_spaces` -- the learners accept any Gymnasium env with Box observations and actions.
* :func:`check_finite` / :class:`TrainingDiverged` -- a NaN stops training with a clear error.

The training loop's plumbing is in :mod:`twolink_edu.algos.loop`, the configs' shared settings
in :mod:`twolink_edu.algos.settings`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.stats import moving_means


class TrainingDiverged(FloatingPointError):
    """A loss or a parameter became NaN or infinite."""


ADDED_FIELDS = frozenset({"actor_loss", "entropy"})
"""History fields the learners record since a later version: an agent file or checkpoint saved before lacks them, and
reads them as NaN."""


class History:
    """Per-episode training records: ``history["return"]`` is an array over the episodes.

    Every learner records ``success`` from ``info["is_success"]`` of an episode's last step: 1 or 0, and NaN where
    ``info`` has no ``is_success`` (an env without a notion of success, e.g. Pendulum-v1), as ``evaluate`` gives NaN
    for its success rate there; the episode log leaves such a cell empty.
    """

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

    def wall_time_so_far(self) -> float:
        """The wall time recorded with the last episode (0 before any): where a resumed run's clock goes on from."""
        return float(self._data["wall_time"][-1]) if len(self) else 0.0

    def steps_so_far(self) -> int:
        """The env steps recorded with the last episode (0 before any): where an agent that goes on counts from."""
        return int(self._data["steps"][-1]) if len(self) else 0

    def row(self, i: int) -> dict[str, float]:
        """Episode ``i``'s records, by field."""
        return {k: self._data[k][i] for k in self.fields}

    def moving_mean(self, field: str = "return", window: int = 100) -> np.ndarray:
        """The mean of the last ``window`` episodes at each episode (the paper's 100-episode smoothing)."""
        return moving_means(self[field], window)

    def head(self, n: int) -> History:
        """The first ``n`` episodes, as a history of their own (e.g. to set beside a shorter run)."""
        first = History(self.fields)
        first._data = {k: v[:n] for k, v in self._data.items()}
        return first

    def state(self) -> dict[str, np.ndarray]:
        return {f"history_{k}": self[k] for k in self.fields}

    def load(self, state: dict[str, np.ndarray]) -> None:
        """The records :meth:`state` gave (a field of :data:`ADDED_FIELDS` that an older file lacks: NaN)."""
        n = len(state[f"history_{self.fields[0]}"])
        missing = {f"history_{k}": np.full(n, np.nan) for k in ADDED_FIELDS}
        state = {**missing, **state}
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
    if not np.isfinite(value).all():  # the method: np.all's wrapper costs more than the check of one loss
        raise TrainingDiverged(f"{name} is not finite")


def diverged_at(err: TrainingDiverged, episode: int, step: int) -> TrainingDiverged:
    """The same error, saying where it happened and what to try."""
    return TrainingDiverged(
        f"training diverged in episode {episode}, step {step}: {err}; "
        "try smaller learning rates, or check the environment's rewards and observations"
    )


def check_seed(seed: Any, name: str = "seed") -> int:
    """A seed as an int: a whole number >= 0 (what NumPy's generators take), or an error naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{name} must be a whole number >= 0, got {seed!r}")
    return int(seed)


def check_seeds(seeds) -> list[int]:
    """The seeds of a stack of agents as a list of ints: at least one, all distinct, or a clear error."""
    try:
        seeds = [check_seed(s, "each seed") for s in seeds]
    except TypeError:
        raise ValueError(f"seeds must be a list of whole numbers >= 0, got {seeds!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct whole numbers, at least one, got {seeds}")
    return seeds


def continued(agent: Any, cls: type, cfg: Any, checkpoint: Any) -> Any:
    """The config of a run that continues ``agent`` (``cfg`` None: the agent's); a one-line error for an agent of
    another learner or a stack, another config, or a checkpoint beside it."""
    learner = cls.LEARNER
    if not isinstance(agent, cls):
        other = getattr(agent, "LEARNER", None)
        what = f"an agent of {other}" if other else f"a {type(agent).__name__}"
        use = f"continue it with twolink_edu.algos.{other}.train" if other else f"pass a {learner} agent"
        raise ValueError(f"agent is {what}: {learner}.train continues an agent of {learner}; {use}")
    if getattr(agent, "stacked", False):
        raise ValueError("agent is a stack of agents: continue one of them, taken out with select(k)")
    if checkpoint is not None:
        raise ValueError(
            "give agent= (continue a trained agent) or checkpoint= (resume a run from its checkpoint), not both"
        )
    if cfg is not None and not isinstance(cfg, type(agent.cfg)):
        raise ValueError(
            f"cfg is a {type(cfg).__module__}.{type(cfg).__qualname__}: {learner} goes on with the agent's "
            f"twolink_edu.algos.{learner}.Config; pass cfg=None"
        )
    if cfg is not None and cfg != agent.cfg:
        ours, theirs = agent.cfg.as_dict(), cfg.as_dict()
        changed = [k for k in ours if theirs.get(k) != ours[k]]
        raise ValueError(
            f"cfg differs from the agent's config in {', '.join(changed[:4])}: pass cfg=None (or agent.cfg) to go on "
            "with the agent's, or train a new agent with this one"
        )
    return agent.cfg


def check_same_spaces(agent: Any, obs_dim: int, action_space: gym.spaces.Box) -> None:
    """A one-line error if ``env``'s spaces are not those ``agent`` was made for (it cannot act or learn there)."""
    low, high = np.asarray(action_space.low, dtype=float), np.asarray(action_space.high, dtype=float)
    if (
        obs_dim != agent.obs_dim
        or low.shape != agent.bounds.low.shape
        or not (np.array_equal(low, agent.bounds.low) and np.array_equal(high, agent.bounds.high))
    ):
        raise ValueError(
            f"the env's spaces (observations of {obs_dim}, actions in {low.tolist()}..{high.tolist()}) are not the "
            f"agent's ({agent.obs_dim}, {agent.bounds.low.tolist()}..{agent.bounds.high.tolist()}): continue it on "
            "an env like the one it was trained on"
        )


def set_weights(nets: dict[str, Any], weights: dict[str, np.ndarray]) -> None:
    """Copy ``weights[name]`` into ``nets[name].theta`` for each net; a clear error if one is missing or misshapen."""
    for name, net in nets.items():
        w = weights.get(name)
        if w is None or np.shape(w) != net.theta.shape:
            got = "nothing" if w is None else f"shape {np.shape(w)}"
            raise ValueError(f"the weights need {name!r} of shape {net.theta.shape}, got {got}")
    for name, net in nets.items():
        net.theta[...] = weights[name]
