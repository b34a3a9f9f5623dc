"""Hindsight experience replay (Andrychowicz et al. 2017, "HER"): DDPG's replay strategy on a goal env.

An episode that missed its goal ``g`` still shows how to reach the goals it did achieve.  HER replays a transition
``(s_t || g, a_t, r_t, s_{t+1} || g)`` also with a goal ``g'`` the same episode achieved, and the reward
``r(s_t, a_t, g')`` that goal would have paid (HER §3.3, Algorithm 1).  Which achieved goal is the *strategy*
(HER §4.5): ``future`` -- one achieved at or after step ``t`` (a state observed after the transition); ``final`` --
the episode's last; ``episode`` -- any of the episode's.  With ``k`` such goals replayed per real transition, a
sampled transition carries a new goal with probability ``k / (k + 1)`` (the paper stores them; sampling them so
is what its code and Stable-Baselines3 do, for the same proportions).

* :class:`GoalInput` -- what a goal env's ``Dict`` observation is to the networks: ``[observation, desired_goal /
  scale]``, and the same with another goal put in;
* :func:`hindsight_goals` and :meth:`HindsightReplay.relabel` -- the strategy itself, in 20 lines;
* :class:`HindsightReplay` -- DDPG's ring replay, keeping each transition's achieved goal, what of its ``info``
  the reward reads, and where its episode begins and ends; minibatches drawn from ended episodes and relabelled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.replay import FIELDS, ReplayBuffer

STRATEGIES = ("future", "final", "episode")
"""How a relabelled goal is chosen (HER §4.5): after the transition, the episode's last, anywhere in the episode."""
GOAL_KEYS = ("observation", "achieved_goal", "desired_goal")


@dataclass(frozen=True)
class GoalInput:
    """A goal env's observation as the networks' input, ``[observation, desired_goal / scale]`` (the observation's
    float type); ``scale`` is the env's ``goal_scale`` if it has one (the arms': ``reach_scale``, the unit of their
    state), else the largest bound of the goal's Box (1 if it has none).
    ``env`` (the goal env itself, unwrapped) computes rewards and ends for any goal; ``info`` names the entries
    of a step's ``info`` those read, with their sizes."""

    obs_size: int
    goal_size: int
    scale: float
    dtype: np.dtype
    env: Any = None
    info: tuple[tuple[str, int], ...] = ()

    @classmethod
    def of(cls, env: gym.Env) -> GoalInput | None:
        """The input of a goal env (a ``Dict`` of the three keys, and ``compute_reward``); None for another env."""
        space = env.observation_space
        if not (isinstance(space, gym.spaces.Dict) and set(GOAL_KEYS) <= set(space.spaces)):
            return None
        env = env.unwrapped
        if not callable(getattr(env, "compute_reward", None)):
            raise ValueError("an env with achieved and desired goals needs compute_reward(achieved, desired, info)")
        obs, goal = space["observation"], space["desired_goal"]
        bounds = np.abs(np.concatenate([goal.low, goal.high]))
        scale = float(bounds.max()) if np.all(np.isfinite(bounds)) else 1.0
        scale = float(getattr(env, "goal_scale", scale))
        info = tuple(getattr(env, "reward_info", {}).items())
        return cls(int(obs.shape[0]), int(goal.shape[0]), scale, np.dtype(obs.dtype), env, info)

    @property
    def space(self) -> gym.spaces.Box:
        """The networks' input as a Box (what the learner is built for)."""
        return gym.spaces.Box(-np.inf, np.inf, shape=(self.obs_size + self.goal_size,), dtype=self.dtype)

    def flat(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The networks' input for an observation (or a batch of them)."""
        return self.with_goal(np.asarray(obs["observation"]), obs["desired_goal"])

    def with_goal(self, state: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The input with ``goal`` for ``state``: an ``observation``, or an input whose goal it replaces."""
        g = (np.asarray(goal, dtype=float) / self.scale).astype(self.dtype)
        return np.concatenate([state[..., : self.obs_size].astype(self.dtype), g], axis=-1)

    def step_info(self, infos: list[dict]) -> dict[str, np.ndarray]:
        """What the reward reads of the ``info`` of each of a batch of steps: one array per entry of ``info``."""
        return {key: np.stack([np.asarray(i[key], dtype=float).reshape(n) for i in infos]) for key, n in self.info}


def hindsight_goals(
    t: np.ndarray, T: np.ndarray, strategy: str, k: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """For minibatch transitions at steps ``t`` of episodes of ``T`` steps: which ones get a new goal, and the step
    ``j`` of the same episode whose achieved goal (that of the state ``s_{j+1}`` it reached) it is.
    """
    relabel = rng.random(t.shape) < k / (k + 1)  # k relabelled goals per real one (HER §4.5)
    if strategy == "future":
        j = rng.integers(t, T)  # a state observed after s_t in its episode: s_{t+1} ... s_T (HER §4.5)
    elif strategy == "final":
        j = T - 1  # the episode's last state, s_T (HER §3.3)
    else:
        j = rng.integers(0, T)  # "episode": any state of the episode (HER §4.5)
    return relabel, j


class HindsightReplay(ReplayBuffer):
    """DDPG's replay (:class:`~twolink_edu.replay.ReplayBuffer`, a stack of ``K`` alike) that relabels goals.

    Beside each transition it keeps the goal the step achieved, what of its ``info`` the reward reads (the hold's
    box), its episode's first place and, once the episode has ended, its length (0 before: a transition of an
    episode under way, or of one partly overwritten, is not drawn).  ``add`` needs the step's goals and whether
    the episode ended there.  Minibatches are drawn uniformly from the transitions of ended episodes and
    relabelled by ``strategy`` with ``k`` goals per real transition (before an agent's first episode has ended:
    from what is stored, as stored -- only parameter noise's measure of ``d(pi, pi~)`` draws that early).
    """

    HER_FIELDS = ("achieved", "info", "start", "length", "begin")

    def __init__(self, capacity: int, goals: GoalInput, strategy: str, k: int, dtype=np.float32, agents=None) -> None:
        super().__init__(capacity, goals.obs_size + goals.goal_size, goals.env.action_space.shape[0], dtype, agents)
        self.goals, self.strategy, self.k = goals, strategy, int(k)
        lead = () if agents is None else (int(agents),)
        self.achieved = np.zeros((*lead, self.capacity, goals.goal_size))
        self.info = np.zeros((*lead, self.capacity, sum(n for _, n in goals.info)))
        self.start = np.zeros((*lead, self.capacity), dtype=np.int64)  # where each transition's episode begins
        self.length = np.zeros((*lead, self.capacity), dtype=np.int64)  # its length once it has ended, else 0
        self.begin = np.zeros(lead, dtype=np.int64)  # where the episode under way began

    def add(self, obs, act, rew, next_obs, terminated, goal=None, ended=None) -> None:
        """Store one transition (one per agent), with ``goal``: the achieved goal and ``info`` entries of the step
        (:class:`~twolink_edu.algos.batch.Step`'s ``goal``), and ``ended``: whether its episode ended there."""
        if goal is None or ended is None:
            raise ValueError("a hindsight replay stores each step with its goals and whether its episode ended")
        i, rows = self.ptr, self._rows
        for r in range(len(rows(self.length))):  # an episode about to be overwritten can no longer be drawn whole
            if rows(self.length)[r, i] > 0:
                rows(self.length)[r, (rows(self.start)[r, i] + np.arange(rows(self.length)[r, i])) % self.capacity] = 0
        super().add(obs, act, rew, next_obs, terminated)
        rows(self.achieved)[:, i] = np.asarray(goal["achieved_goal"]).reshape(-1, self.goals.goal_size)
        if self.goals.info:
            rows(self.info)[:, i] = np.concatenate([goal[key] for key, _ in self.goals.info], axis=-1).reshape(
                len(rows(self.info)), -1
            )
        rows(self.start)[:, i] = rows(self.begin)
        for r in np.flatnonzero(np.asarray(ended).reshape(-1)):  # its episode ended: it can be drawn now
            n = (i - rows(self.begin)[r]) % self.capacity + 1
            rows(self.length)[r, (rows(self.begin)[r] + np.arange(n)) % self.capacity] = n
            rows(self.begin)[r] = self.ptr

    def sample(self, batch_size: int, rng: np.random.Generator | list[np.random.Generator]) -> dict[str, np.ndarray]:
        """A minibatch from ended episodes (one per agent, each from its own generator), relabelled."""
        if self.size == 0:
            raise ValueError("the replay buffer is empty: add transitions before sampling")
        rngs, rows = (rng if self.agents is not None else [rng]), self._rows
        idx, whole = [], []
        for r, g in enumerate(rngs):
            ended = np.flatnonzero(rows(self.length)[r] > 0)
            whole.append(len(ended) > 0)  # before any has (parameter noise's first measures): as stored
            pool = ended if whole[-1] else np.arange(self.size)
            idx.append(pool[g.integers(0, len(pool), size=batch_size)])
        idx = np.stack(idx)
        at = (np.arange(len(idx))[:, None], idx)
        batch = {name: rows(getattr(self, name))[at] for name in FIELDS}
        parts = [{k: v[r] for k, v in batch.items()} for r in range(len(idx))]
        parts = [
            self.relabel(p, r, idx[r], g) if whole[r] else p for r, (p, g) in enumerate(zip(parts, rngs, strict=True))
        ]
        batch = {name: np.stack([p[name] for p in parts]) for name in FIELDS}
        return batch if self.agents is not None else {name: v[0] for name, v in batch.items()}

    def relabel(self, batch: dict[str, np.ndarray], r: int, i: np.ndarray, rng: np.random.Generator) -> dict:
        """Agent ``r``'s minibatch (transitions ``i``) with hindsight goals (HER Algorithm 1)."""
        start, T = self._rows(self.start)[r, i], self._rows(self.length)[r, i]
        relabel, j = hindsight_goals((i - start) % self.capacity, T, self.strategy, self.k, rng)
        g = self._rows(self.achieved)[r, (start + j) % self.capacity][relabel]  # g' = m(s_{j+1}) (HER §3.3)
        s_next, info = self._rows(self.achieved)[r, i][relabel], self._info(r, i[relabel])
        env = self.goals.env
        batch["obs"][relabel] = self.goals.with_goal(batch["obs"][relabel], g)  # s_t || g'
        batch["next_obs"][relabel] = self.goals.with_goal(batch["next_obs"][relabel], g)  # s_{t+1} || g'
        batch["rew"][relabel] = env.compute_reward(s_next, g, info)  # r' = r(s_t, a_t, g') (HER Algorithm 1)
        if hasattr(env, "compute_terminated"):  # would g' have ended the episode there? (else: as it ended)
            batch["terminated"][relabel] = env.compute_terminated(s_next, g, info)
        return batch

    def _info(self, r: int, i: np.ndarray) -> dict[str, np.ndarray]:
        """The ``info`` entries the reward reads, of agent ``r``'s transitions ``i``, as a dict of arrays."""
        values, out, at = self._rows(self.info)[r, i], {}, 0
        for key, n in self.goals.info:
            out[key], at = values[:, at : at + n], at + n
        return out

    def _rows(self, x: np.ndarray) -> np.ndarray:
        return x if self.agents is not None else x[None]

    # --- stacks and checkpoints -----------------------------------------------------
    def select(self, agents: int | list[int]) -> HindsightReplay:
        clone = super().select(agents)
        for name in self.HER_FIELDS:
            setattr(clone, name, np.array(getattr(self, name)[agents]))  # a copy (a 0-d array for one agent)
        return clone

    def state(self) -> dict[str, np.ndarray]:
        return {**super().state(), **{f"replay_{n}": getattr(self, n) for n in self.HER_FIELDS}}

    def load(self, state: dict[str, np.ndarray]) -> None:
        super().load(state)
        if self.size and not all(f"replay_{n}" in state for n in self.HER_FIELDS):
            raise ValueError("this replay was kept without its goals and episodes: hindsight replay cannot use it")
        for name in self.HER_FIELDS:
            if f"replay_{name}" in state:
                stored = np.asarray(state[f"replay_{name}"])
                if stored.shape != getattr(self, name).shape:
                    raise ValueError(f"checkpoint replay field {name} has shape {stored.shape}")
                getattr(self, name)[...] = stored
