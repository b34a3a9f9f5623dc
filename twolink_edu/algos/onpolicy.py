"""What A3C and PPO/DPPO share (chapters 06-07): a Gaussian actor with a value critic, rollouts, returns.

* :class:`ActorCritic` -- the policy ``pi(a|s)`` (a :class:`~twolink_edu.policies.GaussianPolicy`)
  and the state value ``V(s)`` (an MLP), each with its own flat parameter vector.
* :class:`Rollout` / :func:`collect` -- up to ``n`` steps of one environment with the current
  policy, continuing an episode across calls; finished episodes are reported.
* :func:`n_step_returns` -- the targets of Eq. 7; :func:`gae` -- generalised advantage estimation.
* :class:`LocalWorker` -- a worker's environment, generator and local actor-critic;
  :class:`OnPolicyAgent` -- what training returns.
"""

from __future__ import annotations

import copy
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np

from twolink_edu.algos import saving
from twolink_edu.algos.common import History, box_spaces, set_weights
from twolink_edu.algos.loop import rng_state, set_rng_state
from twolink_edu.algos.stack import Stack
from twolink_edu.envs import EnvSpec, make_env
from twolink_edu.nn import MLP
from twolink_edu.policies import (
    ActionBounds,
    GaussianPolicy,
    gaussian_entropy_grad,
    gaussian_log_prob,
    gaussian_log_prob_grad,
)

HISTORY_FIELDS = ("return", "length", "success", "steps", "wall_time", "worker", "actor_loss", "entropy")
"""What A3C and PPO record of each episode (``success`` as :class:`~twolink_edu.algos.common.History` says):
``worker``, the worker that ran it; ``actor_loss`` and ``entropy``, the policy loss (without the entropy bonus) and
the policy's mean entropy ``H(pi(.|s))`` of the update that learned from the episode's last steps -- A3C: the worker's
update in which the episode ended (its last ``n_steps`` states, or fewer); PPO/DPPO: the update of the round in which
it ended, their means over the update's minibatch steps."""


class ActorCritic:
    """``pi(a|s) = N(mu(s), std(s)^2)`` and ``V(s)``, two MLPs with hidden layers ``hidden``.

    ``rng`` a list of ``K`` generators makes a stack of ``K`` actor-critics (one per seed, see
    :class:`twolink_edu.nn.Network`): states of shape ``(K, N, obs_dim)``, one row of ``theta`` each.
    """

    def __init__(
        self,
        obs_dim: int,
        action_space,
        hidden: tuple[int, ...],
        rng: np.random.Generator | list[np.random.Generator],
        dtype,
        min_std: float = 1e-4,
    ) -> None:
        self.bounds = ActionBounds.of(action_space)
        self.obs_dim = int(obs_dim)
        k = len(self.bounds.low)
        net = MLP([obs_dim, *hidden, 2 * k], rng, final_init=3e-3, dtype=dtype)
        self.policy = GaussianPolicy(net, self.bounds, min_std=min_std)
        self.value = MLP([obs_dim, *hidden, 1], rng, final_init=3e-3, dtype=dtype)

    @classmethod
    def for_config(cls, obs_dim: int, action_space, cfg, rng: np.random.Generator) -> ActorCritic:
        """The networks an A3C or PPO ``Config`` describes (hidden sizes, precision, std floor)."""
        return cls(obs_dim, action_space, cfg.hidden_sizes, rng, np.dtype(cfg.dtype), min_std=cfg.min_std)

    @property
    def pi(self) -> MLP:
        return self.policy.net

    def select(self, k: int) -> ActorCritic:
        """Actor-critic ``k`` of a stack, on its own (a copy)."""
        clone = copy.copy(self)
        clone.policy = GaussianPolicy(self.pi.select(k), self.bounds, min_std=self.policy.min_std)
        clone.value = self.value.select(k)
        return clone

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action used for evaluation: the policy's mean, for one state or a batch."""
        obs = np.asarray(obs)
        a = self.policy.mean_action(np.atleast_2d(obs))
        return a[0] if obs.ndim == 1 else a

    def act_sampled(self, obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """An action drawn from the policy as in training: ``a ~ pi(.|s)``, clipped to the bounds as the workers do."""
        obs = np.asarray(obs)
        a = np.clip(self.policy.sample(np.atleast_2d(obs), rng), self.bounds.low, self.bounds.high)
        return a[0] if obs.ndim == 1 else a


class OnPolicyAgent:
    """A trained A3C or PPO agent: the actor-critic, ``act(obs)`` (the policy mean), ``history``, ``worker_stats``,
    and ``optimiser_state``, the statistics of its optimisers (``opt_pi``, ``opt_v``; zeros, as new, if not given)
    with which ``train(..., agent=)`` goes on."""

    LEARNER = ""
    """The learner's module name (``a3c``, ``ppo``): what a saved agent records."""
    Config: type = object
    """The learner's ``Config``, to read a saved agent's back."""

    def __init__(self, ac: ActorCritic, cfg, history: History, worker_stats: list[dict],
                 optimiser_state: dict[str, np.ndarray] | None = None) -> None:  # fmt: skip
        self.ac, self.cfg, self.history, self.worker_stats = ac, cfg, history, worker_stats
        if optimiser_state is None:
            opt, sizes = self.optimiser(cfg), {"opt_pi": ac.pi.size, "opt_v": ac.value.size}
            optimiser_state = {k: np.zeros(opt.state_size(n), np.dtype(cfg.dtype)) for k, n in sizes.items()}
        self.optimiser_state = optimiser_state

    @staticmethod
    def optimiser(cfg) -> type:
        """The learner's optimiser class (its state's size)."""
        raise NotImplementedError

    @property
    def obs_dim(self) -> int:
        return self.ac.obs_dim

    @property
    def bounds(self) -> ActionBounds:
        return self.ac.bounds

    @classmethod
    def new(cls, env: EnvSpec, cfg, seed: int = 0) -> OnPolicyAgent:
        """An untrained agent for ``env`` (its networks initialised from ``seed``), e.g. to load weights into."""
        ac = ActorCritic.for_config(*box_spaces(make_env(env)), cfg, np.random.default_rng(seed))
        return cls(ac, cfg, History(HISTORY_FIELDS), [])

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.ac.act(obs)

    def sampling(self, seed: int = 0):
        """A policy that acts as the agent trained, drawing ``a ~ pi(.|s)`` from a generator seeded by ``seed``."""
        rng = np.random.default_rng(seed)
        return lambda obs: self.ac.act_sampled(obs, rng)

    def weights(self) -> dict[str, np.ndarray]:
        """The trained networks' parameters, flat: what a stored run keeps of the agent (``policy``, ``value``)."""
        return {"policy": self.ac.pi.theta, "value": self.ac.value.theta}

    def set_weights(self, weights: dict[str, np.ndarray]) -> None:
        """Load :meth:`weights` (of a stored run, say); a clear error if one is missing or of another shape."""
        set_weights({"policy": self.ac.pi, "value": self.ac.value}, weights)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """The agent's arrays (weights, optimiser statistics and history) and values, as :meth:`load_state` takes
        them back."""
        return {**self.weights(), **self.optimiser_state, **self.history.state()}, {"worker_stats": self.worker_stats}

    def load_state(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Take back :meth:`state` (a file saved before optimiser statistics were kept: they stay as new)."""
        self.set_weights(arrays)
        for name, target in self.optimiser_state.items():
            if name in arrays:
                target[...] = arrays[name]
        self.history.load(arrays)
        self.worker_stats = list(meta.get("worker_stats", []))

    def save(self, path: str | Path) -> Path:
        """Write this agent to ``path`` (``.npz`` + JSON, no pickle); ``<learner>.Agent.load(path)`` reads it back."""
        return saving.save(path, self.LEARNER, self, *self.state())

    @classmethod
    def load(cls, path: str | Path) -> OnPolicyAgent:
        """The agent :meth:`save` wrote to ``path``; a one-line error naming the field of a file that is not one.

        Every field and array is checked before it is used (:func:`twolink_edu.algos.saving.load`).
        """

        def build(obs_dim: int, space: gym.spaces.Box, cfg, values: dict) -> OnPolicyAgent:
            return cls(ActorCritic.for_config(obs_dim, space, cfg, np.random.default_rng(0)), cfg,
                       History(HISTORY_FIELDS), [])  # fmt: skip

        return saving.load(path, cls, build)

    @staticmethod
    def value_kinds(cfg) -> dict[str, str]:
        """What the values of a saved agent are (:func:`twolink_edu.algos.saving.check_values`)."""
        return {"worker_stats": "list"}


def check_parallel_env(env: EnvSpec, cfg, name: str) -> None:
    """Worker processes build their own envs: with ``cfg.parallel`` an instance cannot be used, nor a factory that
    cannot be sent to them (a lambda, a function defined inside another)."""
    if not cfg.parallel or isinstance(env, str):
        return
    if not callable(env):
        raise ValueError(f"{name} needs an env id or a picklable factory, not an env instance (or parallel=False)")
    try:
        pickle.dumps(env)
    except (pickle.PicklingError, AttributeError, TypeError) as err:
        raise ValueError(
            f"{name}'s worker processes cannot be sent the env factory {getattr(env, '__qualname__', env)!r} "
            f"({type(err).__name__}): pass an env id, a factory defined at a module's top level "
            "(or functools.partial(gym.make, id, ...)), or run with parallel=False"
        ) from None


@dataclass
class Rollout:
    """Transitions of one environment: ``obs``, ``act`` (as sampled), ``logp``, ``rew``, ``next_obs``
    (the true next state, before any reset), ``terminated`` and ``done`` (terminated or truncated)
    per step, and the records of the episodes that ended."""

    obs: np.ndarray
    act: np.ndarray
    logp: np.ndarray
    rew: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    done: np.ndarray
    episodes: list[dict] = field(default_factory=list)
    worker: tuple[dict[str, np.ndarray], dict] | None = None
    """The worker of one agent as it was at the end of the rollout (:meth:`LocalWorker.state`), for a checkpoint."""

    def ends(self, k: int | None = None) -> list[int]:
        """The step of the rollout (1 for its first) at which each of its finished episodes ended, in the order of
        ``episodes`` (agent ``k``'s, of a stack): where an episode's env-step count stands when it ends."""
        done = self.done if k is None else self.done[k]
        return (np.flatnonzero(done) + 1).tolist()


class EpisodeState:
    """An environment between :func:`collect` calls: its current observation and running episode.

    It keeps what makes the episode in progress again (:meth:`state`, :meth:`restore`): the env's
    generator before the episode was drawn and the actions taken since.  A checkpoint holds these
    rather than the env itself (which may be any Gymnasium env, with no state to save): an env
    whose episodes follow from its generator and the actions it is given, as Gymnasium asks of
    every env, is brought back to the same state, number for number, by replaying them.
    """

    def __init__(self, env: gym.Env, seed: int, max_episode_steps: int) -> None:
        self.env, self.max_steps, self.seed = env, max_episode_steps, int(seed)
        self.obs, _ = env.reset(seed=self.seed)
        self.ret, self.length = 0.0, 0
        self.drawn_from: dict | None = None  # the env's generator before this episode's draw (None: from the seed)
        self.actions: list[np.ndarray] = []  # this episode's actions so far

    def step(self, action: np.ndarray) -> tuple[float, np.ndarray, bool, bool, dict | None]:
        """One step: ``(r, s', terminated, done, record)``; where the episode ended (``done``), its record (return,
        length, success: NaN if ``info`` has no ``is_success``) and the environment reset for the next one, else
        ``record`` None."""
        next_obs, r, terminated, truncated, info = self.env.step(action)
        self.actions.append(np.array(action))
        self.ret, self.length, record = self.ret + float(r), self.length + 1, None
        done = bool(terminated or truncated or self.length >= self.max_steps)
        if done:
            record = {"return": self.ret, "length": self.length, "success": float(info.get("is_success", np.nan))}
            self.drawn_from, self.actions = rng_state(self.env.unwrapped.np_random), []
            (self.obs, _), self.ret, self.length = self.env.reset(), 0.0, 0
        else:
            self.obs = next_obs
        return float(r), np.asarray(next_obs), bool(terminated), done, record

    def state(self) -> tuple[np.ndarray, dict]:
        """The episode in progress as data: its actions so far, ``(length, act_dim)``, and where it was drawn from."""
        shape = (0, *self.env.action_space.shape)
        actions = np.stack(self.actions) if self.actions else np.zeros(shape, self.env.action_space.dtype)
        return actions, {"seed": self.seed, "drawn_from": self.drawn_from}

    def restore(self, actions: np.ndarray, meta: dict) -> None:
        """Make the episode :meth:`state` describes again: draw it from the same generator, replay its actions."""
        self.seed, self.drawn_from = int(meta["seed"]), meta["drawn_from"]
        self.obs, _ = self.env.reset(seed=self.seed)
        if self.drawn_from is not None:
            set_rng_state(self.env.unwrapped.np_random, self.drawn_from)
            self.obs, _ = self.env.reset()
        self.ret, self.length, self.actions = 0.0, 0, []
        for action in actions:
            self.obs, r, *_ = self.env.step(action)
            self.actions.append(np.array(action))
            self.ret, self.length = self.ret + float(r), self.length + 1


class LocalWorker:
    """A worker's environment, generator and local copy of the actor-critic (a stack: one of each per agent).

    ``seed`` a list of ``K`` seed sequences makes a worker for a stack of ``K`` agents.
    """

    def __init__(self, wid: int, env: EnvSpec, cfg, seed) -> None:
        self.wid, self.cfg, self.stack = wid, cfg, Stack.over(seed)
        seeds = seed if self.stack.stacked else [seed]
        envs = [make_env(env) for _ in seeds]
        obs_dim, action_space = box_spaces(envs[0])
        self.rngs = [np.random.default_rng(s) for s in seeds]
        self.local = ActorCritic.for_config(obs_dim, action_space, cfg, self.stack.pick(self.rngs))
        self.states = [
            EpisodeState(e, int(rng.integers(2**31)), cfg.max_episode_steps)
            for e, rng in zip(envs, self.rngs, strict=True)
        ]

    def collect(self, n: int, stop_at_episode_end: bool = False) -> Rollout:
        """Up to ``n`` steps of the local policy (see :func:`collect`)."""
        return collect(self.stack.pick(self.states), self.local, n, self.stack.pick(self.rngs), stop_at_episode_end)

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """What a checkpoint keeps of a worker of one agent: its generator and its episode in progress."""
        if len(self.states) != 1:
            raise ValueError("a checkpoint holds the worker of one agent, not of a stack")
        actions, episode = self.states[0].state()
        return {f"worker{self.wid}_actions": actions}, {"rng": rng_state(self.rngs[0]), "episode": episode}

    def restore(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Go on as the worker :meth:`state` describes: the same generator, the same episode at the same step."""
        set_rng_state(self.rngs[0], meta["rng"])
        self.states[0].restore(arrays[f"worker{self.wid}_actions"], meta["episode"])


def collect(
    state: EpisodeState | list[EpisodeState],
    ac: ActorCritic,
    n: int,
    rng: np.random.Generator | list[np.random.Generator],
    stop_at_episode_end: bool = False,
) -> Rollout:
    """Up to ``n`` steps with ``a ~ pi(.|s)`` (fewer if ``stop_at_episode_end`` and an episode ends).

    Actions are sampled unclipped (their log-probability is of the sampled value) and clipped
    to the action bounds for the environment.  An episode that ends is reset and its record
    (return, length, success) appended to ``episodes``.  For a stack of ``K`` actor-critics give
    ``K`` states and ``K`` generators: the rollout's arrays are then ``(K, n, ...)``, agent ``k``'s
    row what a single agent with ``state[k]`` and ``rng[k]`` collects, and ``episodes[k]`` its records.

    Shown in chapter 06.
    """
    stacked = isinstance(state, list)
    states, rngs = (state, rng) if stacked else ([state], [rng])
    steps: dict[str, list] = {k: [] for k in ("obs", "act", "logp", "rew", "next_obs", "terminated", "done")}
    episodes: list[list[dict]] = [[] for _ in states]
    for _ in range(n):
        s = np.stack([np.asarray(st.obs) for st in states])  # one state per agent
        mu, std = ac.policy.forward(s[:, None] if stacked else s)
        mu, std = (mu[:, 0], std[:, 0]) if stacked else (mu, std)  # (agents, k)
        a = mu + std * np.stack([r.standard_normal(mu.shape[-1]) for r in rngs])
        logp = gaussian_log_prob(a, mu, std)
        clipped = np.clip(a, ac.bounds.low, ac.bounds.high).astype(np.float32)  # what the environments take
        results = [st.step(c) for st, c in zip(states, clipped, strict=True)]  # one per agent
        rew, next_obs, terminated, done, records = zip(*results, strict=True)
        for i, record in enumerate(records):
            if record is not None:
                episodes[i].append(record)
        for key, value in (
            ("obs", s),
            ("act", a),
            ("logp", logp),
            ("rew", rew),
            ("next_obs", np.stack(next_obs)),
            ("terminated", terminated),
            ("done", done),
        ):
            steps[key].append(value)
        if stop_at_episode_end and any(done):
            break
    arrays = {k: np.array(v) for k, v in steps.items()}  # (steps, agents, ...)
    if stacked:
        return Rollout(**{k: np.ascontiguousarray(v.swapaxes(0, 1)) for k, v in arrays.items()}, episodes=episodes)
    return Rollout(**{k: np.ascontiguousarray(v[:, 0]) for k, v in arrays.items()}, episodes=episodes[0])


def n_step_returns(
    rew: np.ndarray, terminated: np.ndarray, done: np.ndarray, v_next: np.ndarray, gamma: float
) -> np.ndarray:
    """Eq. 7's targets: ``R_t = r_t + gamma r_{t+1} + ... + gamma^{n-1} r_{t+n-1} + gamma^n V(s_{t+n})``.

    Computed backwards, ``R_t = r_t + gamma R_{t+1}``, restarting at each episode end:
    ``R_t = r_t`` where the episode terminated (success: nothing follows) and
    ``R_t = r_t + gamma V(s_{t+1})`` where it was truncated.  ``v_next[t] = V(s_{t+1})``.

    Shown in chapter 06.
    """
    R = np.zeros(len(rew))
    running = v_next[-1]  # bootstrap from the state after the segment (overridden if it ended there)
    for t in reversed(range(len(rew))):
        if done[t]:
            running = 0.0 if terminated[t] else v_next[t]
        running = rew[t] + gamma * running  # Eq. 7
        R[t] = running
    return R


def gae(
    rew: np.ndarray,
    terminated: np.ndarray,
    done: np.ndarray,
    v: np.ndarray,
    v_next: np.ndarray,
    gamma: float,
    lam: float,
) -> np.ndarray:
    """Generalised advantage estimation, ``A_t = sum_k (gamma lam)^k delta_{t+k}``.

    ``delta_t = r_t + gamma V(s_{t+1}) - V(s_t)`` is the one-step TD error.
    ``lam = 1`` gives the Monte-Carlo advantage ``R_t - V(s_t)`` (Eq. 7 with ``n`` = the rest of
    the segment); ``lam = 0`` the one-step TD error.  ``V(s_{t+1})`` is 0 after a termination.

    Shown in chapter 07.
    """
    not_term = 1.0 - terminated.astype(float)
    delta = rew + gamma * not_term * v_next - v
    A = np.zeros(len(rew))
    running = 0.0
    for t in reversed(range(len(rew))):
        running = delta[t] + gamma * lam * (0.0 if done[t] else running)
        A[t] = running
    return A


def value_loss_grad(
    ac: ActorCritic, obs: np.ndarray, R: np.ndarray, out: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """Eq. 10: the critic's loss ``mean (R_t - V(s_t))^2`` and its gradient with respect to the value network."""
    v, tape = ac.value.forward(obs, keep=True)
    err = v[..., 0] - R
    _, grad = ac.value.backward(tape, (2.0 * err / err.shape[-1])[..., None], out=out)
    loss = np.mean(err**2, axis=-1)  # Eq. 10
    return (float(loss) if loss.ndim == 0 else loss), grad  # one loss per agent for a stack


def policy_loss_grad(
    ac: ActorCritic,
    obs: np.ndarray,
    act: np.ndarray,
    dloss_dlogp: np.ndarray,
    beta: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Gradient of ``loss(log pi(a|s)) - beta * mean H(pi(.|s))`` with respect to the policy network.

    ``dloss_dlogp[t]`` is the loss's derivative with respect to ``log pi(a_t|s_t)``: ``-A_t / n``
    for the policy gradient of Eqs. 8-9, the clipped version for PPO's Eq. 12.

    Shown in chapter 06.
    """
    mu, std, tape = ac.policy.forward(obs, keep=True)
    dlogp_dmu, dlogp_dstd = gaussian_log_prob_grad(act, mu, std)
    d_mu = dloss_dlogp[..., None] * dlogp_dmu
    d_std = dloss_dlogp[..., None] * dlogp_dstd - (beta / obs.shape[-2]) * gaussian_entropy_grad(std)  # entropy bonus
    return ac.policy.backward(tape, d_mu, d_std, out=out)[1]  # Eqs. 8-9: the chain rule into the network
