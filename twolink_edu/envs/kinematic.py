"""The paper's kinematic two-link arm as a Gymnasium environment, scalar and vectorised.

Each step turns the joints by ``a * delta_q`` (``delta_q = 0.1`` rad, the paper's
"rotation speed 1"): ``q <- wrap(q + a * delta_q)``.  Both :class:`ReachEnv` and
:class:`ReachVectorEnv` step the same :class:`KinematicArms` (N arms held as arrays),
so N scalar environments and one vectorised environment with the same seeds give the
same numbers.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from twolink_edu.envs.base import ArmEnv, Arms, action_space, observation_space
from twolink_edu.kinematics import wrap_angle
from twolink_edu.task import ReachTask, check_options


class KinematicArms(Arms):
    """N kinematic arms: the one implementation of the paper's dynamics, ``q <- wrap(q + a * delta_q)``."""

    def __init__(self, n: int, task: ReachTask, target_mode: str = "random", target: Any = None) -> None:
        super().__init__(n, task, target_mode, target)
        self.q = np.zeros((n, task.joints))
        self.in_flight = np.zeros((task.action_delay, n, task.joints))  # commands not yet applied, oldest first

    def place(self, i: int, q: np.ndarray) -> None:
        self.q[i] = q
        self.in_flight[:, i] = 0.0  # a new episode starts with no command in flight

    def move(self, a: np.ndarray) -> None:
        if len(self.in_flight):  # a delayed arm applies the oldest command and queues the new one
            a, self.in_flight = self.in_flight[0], np.concatenate([self.in_flight[1:], a[None]])
        self.q = wrap_angle(self.q + a * self.task.delta_q)

    def positions(self) -> tuple[np.ndarray, np.ndarray]:
        return self.task.forward_kinematics(self.q)


class ReachEnv(ArmEnv):
    """Reach a square target with the tip of a planar two-link arm (``twolink_edu/Reach-v0``).

    Parameters
    ----------
    render_mode : None or "rgb_array"
        ``"rgb_array"`` draws the arm with matplotlib (no window needed).
    target_mode : "random" or "fixed"
        ``"random"`` draws a new target centre uniformly in ``[-100, 100]^2`` each episode;
        ``"fixed"`` keeps ``target`` (default ``config.FIXED_TARGET``).
    target : (x, y), optional
        The fixed target centre.
    task : ReachTask, optional
        Task parameters (link lengths, step size, reward and episode rules).

    Reset options: ``{"target": (x, y)}`` and/or ``{"q": (q1, q2)}`` fix this episode's
    target or start angles.  ``info`` carries ``distance``, ``inside``, ``hold``,
    ``is_success``, ``q`` and ``target``.
    """

    def __init__(
        self,
        render_mode: str | None = None,
        target_mode: str = "random",
        target: Any = None,
        task: ReachTask | None = None,
    ) -> None:
        super().__init__(KinematicArms(1, task or ReachTask(), target_mode, target), render_mode)

    def frame(self) -> np.ndarray:
        from twolink_edu.drawing import render_rgb

        return render_rgb(self.arms.q[0], self.arms.g[0], self.task)


class ReachVectorEnv(VectorEnv):
    """``num_envs`` kinematic arms stepped as arrays (Gymnasium ``VectorEnv`` conventions).

    ``autoreset_mode`` is ``AutoresetMode.NEXT_STEP`` (the default, as Gymnasium's own vector
    envs and wrappers expect), ``SAME_STEP`` or ``DISABLED``.  ``NEXT_STEP``: the step that ends an
    episode returns its last observation, and the next ``step`` resets that arm (ignoring its
    action) with reward 0.  ``SAME_STEP``: an arm whose episode ends is reset within the same
    ``step``; the observation returned is the new episode's first one and the last one of the old
    episode is in ``info["final_obs"]`` (a float array of shape ``(num_envs, 7)``, valid where
    ``info["_final_obs"]``), its info in ``info["final_info"]``.  ``DISABLED`` (what the learners
    use, :class:`~twolink_edu.algos.batch.EnvBatch`): an arm whose episode ended waits for
    ``reset(options={"reset_mask": mask})``, and stepping it before is an error -- so a run can
    save itself between the end of an episode and the draw of the next one.
    ``reset(seed=s)`` seeds arm ``i`` with ``s + i``, as ``SyncVectorEnv`` does, so arm
    ``i`` repeats a scalar :class:`ReachEnv` reset with seed ``s + i`` number for number.
    ``options={"reset_mask": mask}`` resets only the masked arms.  ``max_episode_steps``
    (``gym.make_vec`` passes the registered 300) replaces the task's limit; ``render_mode``
    ``"rgb_array"`` makes ``render()`` return one frame per arm.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}
    AUTORESET_MODES = (AutoresetMode.SAME_STEP, AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED)

    def __init__(
        self,
        num_envs: int,
        target_mode: str = "random",
        target: Any = None,
        task: ReachTask | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ) -> None:
        if isinstance(num_envs, bool) or not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be a whole number >= 1, got {num_envs!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        try:
            autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            autoreset_mode = None
        if autoreset_mode not in self.AUTORESET_MODES:
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in self.AUTORESET_MODES]}")
        self.num_envs = int(num_envs)
        self.task = task or ReachTask()
        if max_episode_steps is not None:
            self.task = replace(self.task, max_episode_steps=max_episode_steps)
        self.render_mode = render_mode
        self.autoreset_mode = autoreset_mode
        self.metadata = {**self.metadata, "autoreset_mode": autoreset_mode}
        self.arms = KinematicArms(self.num_envs, self.task, target_mode, target)
        self.single_observation_space = observation_space(self.task)
        self.single_action_space = action_space(self.task)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._needs_reset = True
        self._ended = np.zeros(self.num_envs, dtype=bool)  # NEXT_STEP: to reset at the next step; DISABLED: ended

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        options = check_options(options)
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=bool)
        mask = np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
            raise ValueError(f"options['reset_mask'] must be a bool array of shape ({self.num_envs},)")
        seeds = _seeds(seed, self.num_envs)
        for i in np.flatnonzero(mask):
            if seeds[i] is not None:
                self.rngs[i] = seeding.np_random(seeds[i])[0]
            self.arms.reset(i, self.rngs[i], options)
        self._needs_reset = False
        self._ended[mask] = False
        obs, info = self.arms.observe()
        return obs, _with_masks(info)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step()")
        a = self.task.check_action(actions, self.num_envs)
        if self.autoreset_mode == AutoresetMode.DISABLED and np.any(self._ended):
            raise RuntimeError(
                f"arms {np.flatnonzero(self._ended).tolist()} ended their episodes: reset them with "
                "reset(options={'reset_mask': mask}) before stepping again (autoreset_mode is DISABLED)"
            )
        obs, reward, terminated, truncated, info = self.arms.step(a)
        done = terminated | truncated
        info = _with_masks({k: v.copy() for k, v in info.items()})  # own arrays: resets below must not touch results
        if self.autoreset_mode == AutoresetMode.DISABLED:
            self._ended = done
            return obs, reward, terminated, truncated, info
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            restart = self._ended
            self._ended = done & ~restart
            if np.any(restart):  # these arms ended last step: this step only starts their new episode
                self._restart(restart, obs, info)
                reward[restart], terminated[restart], truncated[restart] = 0.0, False, False
            return obs, reward, terminated, truncated, info
        if np.any(done):
            info["final_obs"] = obs.copy()
            info["_final_obs"] = done.copy()
            info["final_info"] = _with_masks({k: v.copy() for k, v in info.items() if not k.startswith("_")}, done)
            info["_final_info"] = done.copy()
            self._restart(done, obs, info)
        return obs, reward, terminated, truncated, info

    def _restart(self, mask: np.ndarray, obs: np.ndarray, info: dict[str, np.ndarray]) -> None:
        """Reset the masked arms from their own generators; write their first observation and info in place."""
        for i in np.flatnonzero(mask):
            self.arms.reset(i, self.rngs[i], None)
        new_obs, new_info = self.arms.observe()
        obs[mask] = new_obs[mask]
        for key, value in new_info.items():
            info[key][mask] = value[mask]  # the reset arms report their new episode, as SyncVectorEnv does

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per arm (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        from twolink_edu.drawing import render_rgb

        return tuple(render_rgb(self.arms.q[i], self.arms.g[i], self.task) for i in range(self.num_envs))


def _seeds(seed: int | list[int | None] | None, n: int) -> list[int | None]:
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"a list of seeds must have one seed per arm ({n}), got {len(seeds)}")
    return seeds


def _with_masks(info: dict[str, np.ndarray], mask: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Add Gymnasium's ``_key`` masks (which arms have each key) to a vector info."""
    n = len(next(iter(info.values())))
    mask = np.ones(n, dtype=bool) if mask is None else mask
    return {**info, **{f"_{k}": mask.copy() for k in info}}
