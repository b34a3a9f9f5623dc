"""``K`` environments stepped together, one per agent of a stack (chapter 08: several seeds in one process).

:class:`EnvBatch` gives a training loop what it needs from ``K`` environments in lockstep: one
observation per agent, and from each step the transition to store (the state the step reached,
even where the episode ended).  An environment never restarts by itself: the loop restarts an
ended episode with :meth:`EnvBatch.restart` when it is ready to, after any checkpoint, so a
checkpoint written at the end of an episode holds the env's generator before the next episode is
drawn, and a resumed run draws it as the uninterrupted run does.  An id with a native vector
form (the kinematic arm's, :func:`~twolink_edu.envs.native_vector`) runs as one ``gym.make_vec``
of ``K`` arms as arrays; any other environment runs as ``K`` copies stepped in turn.  Either way
agent ``k``'s environment is seeded with its own seed and gives the numbers a single environment
with that seed gives.  A goal env (a ``Dict`` observation, :mod:`twolink_edu.envs.goals`) is seen as its networks'
input (:class:`~twolink_edu.her.GoalInput`), and each step also gives its goals, for hindsight replay.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from twolink_edu.envs import EnvSpec, make_env, native_vector
from twolink_edu.her import GoalInput


@dataclass
class Step:
    """What ``K`` environments return from one step, one row per agent."""

    next_obs: np.ndarray
    """The state each step reached (the last one of an ended episode): what the replay stores."""
    obs: np.ndarray
    """The state to act on next: a copy of ``next_obs``, in which :meth:`EnvBatch.restart` puts a new episode's
    first state where one ended."""
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    success: np.ndarray
    """``info["is_success"]`` of each step (of the last step where an episode ended), as a float: NaN where the
    env's ``info`` has none (an env without a notion of success, e.g. Pendulum-v1)."""
    goal: dict[str, np.ndarray] | None = None
    """On a goal env: the goal each step achieved (``achieved_goal``) and the entries of its ``info`` the reward
    reads (:class:`~twolink_edu.her.GoalInput`), a row per agent; None on another env."""


class EnvBatch:
    """``K`` environments for ``K`` agents in lockstep, built from an env id, a factory or (``K = 1``) an instance."""

    def __init__(self, env: EnvSpec, k: int) -> None:
        self.k = int(k)
        self.vector, self.goals = None, None
        if native_vector(env):  # its registered vector entry point: K arms as arrays
            self.vector = gym.make_vec(
                env, num_envs=self.k, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.DISABLED
            )  # an ended arm waits for restart(): every step's action is an agent's
            self.envs = []
            self.single_observation_space = self.vector.single_observation_space
            self.single_action_space = self.vector.single_action_space
        else:
            if isinstance(env, gym.Env) and self.k > 1:
                raise ValueError("several agents need an env id or a factory (one env each), not one env instance")
            self.envs = [make_env(env) for _ in range(self.k)]
            self.goals = GoalInput.of(self.envs[0])
            self.single_observation_space = self.envs[0].observation_space if self.goals is None else self.goals.space
            self.single_action_space = self.envs[0].action_space
        self.observation_space, self.action_space = self.single_observation_space, self.single_action_space
        self.live = np.arange(self.k)
        """The environments still in use (see :meth:`keep`), in the order of the agents."""

    @property
    def episode_limit(self) -> int | None:
        """The env's own cap on an episode's steps (its ``TimeLimit``, as its spec says), None if it has none known."""
        spec = self.vector.spec if self.vector is not None else self.envs[0].spec
        return getattr(spec, "max_episode_steps", None)

    def reset(self, seeds: list[int]) -> np.ndarray:
        """Start every environment's first episode from its seed; the first observations, ``(K, obs_dim)``."""
        if self.vector is not None:
            obs, _ = self.vector.reset(seed=list(seeds))
            return obs
        return np.stack([self._input(env.reset(seed=int(s))[0]) for env, s in zip(self.envs, seeds, strict=True)])

    def step(self, actions: np.ndarray) -> Step:
        """One step of every live environment, ``actions`` of shape ``(live, act_dim)``; none restarts by itself."""
        actions = actions.astype(self.single_action_space.dtype)
        if self.vector is not None:
            full = np.zeros((self.k, actions.shape[-1]), dtype=actions.dtype)  # retired arms idle
            full[self.live] = actions
            obs, reward, terminated, truncated, info = self.vector.step(full)
            retired = np.ones(self.k, dtype=bool)
            retired[self.live] = False
            if np.any(retired & (terminated | truncated)):  # an idle arm goes on idling (its generator is no one's)
                self.vector.reset(options={"reset_mask": retired & (terminated | truncated)})
            rows = self.live
            next_obs = obs[rows]
            return Step(next_obs, next_obs.copy(), reward[rows], terminated[rows], truncated[rows],
                        info["is_success"][rows].copy())  # fmt: skip
        results = [env.step(a) for env, a in zip(self.envs, actions, strict=True)]
        next_obs = np.stack([self._input(r[0]) for r in results])
        goal = None
        if self.goals is not None:
            goal = {"achieved_goal": np.stack([r[0]["achieved_goal"] for r in results])}
            goal |= self.goals.step_info([r[4] for r in results])
        return Step(
            next_obs,
            next_obs.copy(),
            np.array([float(r[1]) for r in results]),
            np.array([r[2] for r in results]),
            np.array([r[3] for r in results]),
            np.array([float(r[4].get("is_success", np.nan)) for r in results]),
            goal,
        )

    def restart(self, mask: np.ndarray, obs: np.ndarray) -> None:
        """Start a new episode where ``mask`` (episodes that ended, or that the learner cut short); their first states
        into ``obs``."""
        if not np.any(mask):
            return
        if self.vector is not None:
            full = np.zeros(self.k, dtype=bool)
            full[self.live[mask]] = True
            new, _ = self.vector.reset(options={"reset_mask": full})
            obs[mask] = new[self.live[mask]]
            return
        for i in np.flatnonzero(mask):
            obs[i] = self._input(self.envs[i].reset()[0])

    def _input(self, obs):
        """What an env's observation is to the networks: itself, or a goal env's flattened."""
        return obs if self.goals is None else self.goals.flat(obs)

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the environments at positions ``rows`` of the live ones (their agents are still training)."""
        if self.vector is None:
            self.envs = [self.envs[i] for i in rows]
        self.live = self.live[rows]

    @property
    def rngs(self) -> list[np.random.Generator]:
        """Each live environment's generator (for checkpoints)."""
        if self.vector is not None:
            return [self.vector.rngs[i] for i in self.live]
        return [env.unwrapped.np_random for env in self.envs]

    def set_rng_states(self, states: list[dict]) -> None:
        """Restore each live environment's generator (from a checkpoint)."""
        if self.vector is not None:
            for i, state in zip(self.live, states, strict=True):
                self.vector.rngs[i].bit_generator.state = state
            return
        for env, state in zip(self.envs, states, strict=True):
            env.unwrapped.np_random.bit_generator.state = state
