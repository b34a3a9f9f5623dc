"""DDPG (paper §3.1, Eqs. 1-6), with action noise or adaptive parameter-space noise (§4), in NumPy.

Layout (the same in every learner): the ``Config``; the agent -- networks, acting, one learning
step; then ``train``, the loop that runs it all.

One learning step, on a minibatch of ``N`` transitions from the replay buffer:

* target (Eq. 4):        ``y_i = r_i + gamma (1 - terminated_i) Q'(s_{i+1}, mu'(s_{i+1}))``
* critic loss:           ``L = 1/N sum_i (y_i - Q(s_i, a_i))^2``, an Adam step on ``theta_Q``
* actor gradient (Eq. 5): ``grad J = 1/N sum_i dQ/da(s_i, mu(s_i)) dmu/dtheta_mu(s_i)``, an Adam step (ascent)
* soft update (Eq. 6):   ``theta' <- tau theta + (1 - tau) theta'`` for both target networks

``terminated`` (the episode ended by success) stops the bootstrap; a truncation at 300 steps
does not -- the state after it still has a future.

On a goal env (one of :data:`twolink_edu.envs.GOALS`, say) the networks see ``[observation, desired_goal]``, and
``Config(her="future")`` makes the replay hindsight experience replay (:mod:`twolink_edu.her`).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.algos import saving
from twolink_edu.algos.batch import EnvBatch
from twolink_edu.algos.common import (
    History,
    TrainingDiverged,
    box_spaces,
    check_finite,
    check_same_spaces,
    check_seed,
    check_seeds,
    continued,
    diverged_at,
    set_weights,
)
from twolink_edu.algos.loop import (
    Budget,
    Checkpoint,
    EpisodeLog,
    Training,
    going_on_seed,
    rng_state,
    run_identity,
    set_rng_state,
)
from twolink_edu.algos.settings import SharedSettings, check_config, config_for
from twolink_edu.algos.stack import Stack
from twolink_edu.envs import EnvSpec, make_env
from twolink_edu.her import STRATEGIES, GoalInput, HindsightReplay
from twolink_edu.nn import MLP, soft_update
from twolink_edu.noise import GaussianNoise, exploration_kind, policy_distance
from twolink_edu.optim import Adam
from twolink_edu.policies import ActionBounds, DeterministicActor
from twolink_edu.replay import ReplayBuffer

SHARED = frozenset({"cfg", "obs_dim", "bounds", "act_dim", "learn_steps"})
"""What a stack's agents share (settings, read-only bounds, counters all of them step together)."""
PER_AGENT = frozenset({"rng_noise", "rng_replay", "last_distance", "last_actor_loss", "histories"})
"""What each agent of a stack has one of, in a list (or a vector) in the order of the seeds."""
HISTORY_FIELDS = (
    "return", "length", "success", "steps", "wall_time", "sigma", "distance", "delta", "critic_loss", "actor_loss",
)  # fmt: skip
"""What DDPG records of each episode (``success`` NaN on an env whose ``info`` has no ``is_success``; see
:class:`~twolink_edu.algos.common.History`): ``critic_loss`` and ``actor_loss`` (``-mean Q(s, mu(s))``) are those of the
episode's last learning step (NaN in an episode without one: before ``learning_starts``)."""


@dataclass(frozen=True)
class Config(SharedSettings):
    """DDPG hyperparameters. Defaults: the paper's Fig. 6 runs (§6.2); ``Config.fig7()`` the Fig. 7 runs."""

    batch_size: int = 16
    """Minibatch size (paper §6.2, Fig. 6 runs)."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer (paper §4 for parameter noise; on in the Fig. 7 preset)."""
    tau: float = 0.01
    """Soft-update rate of the target networks, Eq. 6 (lineage)."""
    replay_size: int = 30_000
    """Replay capacity (ours: the last 100 full-length episodes)."""
    learning_starts: int = 1_000
    """Env steps collected before the first learning step (ours: a few episodes' worth)."""
    noise: str = "gaussian"
    """Exploration, a key of ``noise.EXPLORATION``: "gaussian" or "ou" action noise (Eq. 1), "param" (parameter
    noise, §4), "none"."""
    sigma_start: float = 2.0
    """Gaussian action noise std at the start, in units of the action half-range (lineage)."""
    sigma_end: float = 0.1
    """Its floor (lineage)."""
    sigma_decay: float = 0.9999
    """Its decay factor per learning step (lineage)."""
    ou_theta: float = 0.15
    """OU mean reversion (Lillicrap et al. 2016)."""
    ou_sigma: float = 0.2
    """OU scale, in half-range units (Lillicrap et al. 2016)."""
    param_sigma_init: float = 0.1
    """Initial parameter-noise std (Plappert et al. 2018 / Baselines)."""
    param_alpha: float = 1.01
    """Adaptation factor of the parameter-noise std (paper §4)."""
    param_adapt_every: int = 100
    """Env steps between adaptations of the parameter-noise std (Baselines)."""
    param_adapt_starts: int = 0
    """Env steps before the first adaptation (ours: from the start; Baselines: once the replay holds a batch)."""
    param_delta: float | None = None
    """Target distance delta of Eq. 13; None: the std the Gaussian schedule would have now (paper: delta = sigma)."""
    final_init: float = 3e-3
    """Output layers initialised U(-final_init, final_init) (Lillicrap et al. 2016)."""
    her: str | None = None
    """Hindsight experience replay on a goal env, its strategy: "future", "final" or "episode" (Andrychowicz et al.
    2017, §4.5); None: the replay as stored."""
    her_k: int = 4
    """Relabelled goals per real transition, k: a sampled transition gets a new goal with probability k/(k+1)
    (Andrychowicz et al. 2017, §4.5: k = 4 for "future")."""

    @classmethod
    def fig7(cls, **overrides: Any) -> Config:
        """The paper's Fig. 7 set-up: batch 128, hidden 128-128-64-64 with LayerNorm (paper §6.2)."""
        return cls(**{"batch_size": 128, "hidden_sizes": (128, 128, 64, 64), "layer_norm": True, **overrides})

    def __post_init__(self) -> None:
        check_config(
            self,
            positive=("lr_actor", "lr_critic", "param_sigma_init", "final_init", "tau"),
            nonnegative=("sigma_start", "sigma_end", "ou_theta", "ou_sigma"),
            unit=("gamma", "tau"),
            fraction=("sigma_decay",),
            whole=("batch_size", "replay_size", "max_episode_steps", "param_adapt_every", "checkpoint_every", "her_k"),
            nonnegative_whole=("learning_starts", "param_adapt_starts"),
            flags=("layer_norm",),
        )
        if self.replay_size < self.batch_size:
            raise ValueError(
                f"Config.replay_size ({self.replay_size}) must be >= batch_size ({self.batch_size}): "
                "a minibatch is drawn from the replay buffer"
            )
        if self.sigma_end > self.sigma_start:
            raise ValueError(f"Config.sigma_end ({self.sigma_end}) must be <= sigma_start ({self.sigma_start})")
        if not self.param_alpha > 1:
            raise ValueError(
                f"Config.param_alpha must be > 1 (sigma is multiplied or divided by it), got {self.param_alpha!r}"
            )
        exploration_kind(self.noise)  # one of the package's kinds, or one registered or declared
        if self.param_delta is not None and not (
            isinstance(self.param_delta, (int, float))
            and not isinstance(self.param_delta, bool)
            and self.param_delta > 0
        ):
            raise ValueError(f"Config.param_delta must be None or > 0, got {self.param_delta!r}")
        if self.her is not None and self.her not in STRATEGIES:
            raise ValueError(f"Config.her must be None or one of {', '.join(STRATEGIES)}, got {self.her!r}")
        for field in ("learning_starts", "replay_size"):
            if self.her is not None and getattr(self, field) < self.max_episode_steps:
                raise ValueError(
                    f"Config.{field} ({getattr(self, field)}) must be >= max_episode_steps ({self.max_episode_steps}) "
                    "with her: hindsight replay draws from whole episodes, ended and kept"
                )


class DDPG:
    """A DDPG agent: actor ``mu``, critic ``Q``, their targets, optimisers, replay and exploration.

    ``act(obs)`` is the deterministic policy (within the action bounds); ``history`` holds the
    per-episode training records once :func:`train` has run.

    ``seed`` a list of ``K`` seeds makes a *stack* of ``K`` independent agents held in one set of
    arrays (see :class:`twolink_edu.nn.Network`): every array gains a leading axis of ``K``, the
    learning step is the same code on ``(K, batch, ...)`` arrays, and agent ``k`` draws its
    weights, noise and minibatches from its own generators, so its numbers are those of a single
    agent with seed ``seeds[k]``.  The training loop knows only stacks (:func:`train` runs a stack
    of one, :func:`train_seeds` a stack of ``K``) and hands back single agents, taken out with
    ``select(k)``: the shape the book's equations and ``act`` work on.
    """

    LEARNER, Config = "ddpg", Config
    """The learner's module name (what a saved agent records) and its ``Config``, as every learner's agent has."""

    def __init__(
        self, obs_dim: int, action_space, cfg: Config, seed: int | list[int] = 0, goals: GoalInput | None = None
    ) -> None:
        self.cfg = cfg
        self.obs_dim = obs_dim
        self.bounds = ActionBounds.of(action_space)
        self.act_dim = len(self.bounds.low)
        self.stack = Stack(seed)  # one agent, or K of them in one set of arrays
        k, dtype = self.stack.agents, np.dtype(cfg.dtype)
        streams = [[np.random.default_rng(g) for g in np.random.SeedSequence(s).spawn(3)] for s in self.seeds]
        init = self.stack.pick([g[0] for g in streams])
        self.rng_noise = [g[1] for g in streams]  # one generator per agent
        self.rng_replay = [g[2] for g in streams]
        hidden, ln = list(cfg.hidden_sizes), cfg.layer_norm
        self.actor = DeterministicActor(
            MLP(
                [obs_dim, *hidden, self.act_dim],
                init,
                output_activation="tanh",
                layer_norm=ln,
                final_init=cfg.final_init,
                dtype=dtype,
            ),
            self.bounds,
        )
        self.critic = MLP(
            [obs_dim + self.act_dim, *hidden, 1], init, layer_norm=ln, final_init=cfg.final_init, dtype=dtype
        )
        self.actor_target, self.critic_target = self.actor.net.copy(), self.critic.copy()  # Eqs. 2-3: target copies
        self.opt_actor = Adam(self.actor.net.size, lr=cfg.lr_actor, dtype=dtype, agents=k)
        self.opt_critic = Adam(self.critic.size, lr=cfg.lr_critic, dtype=dtype, agents=k)
        self.replay = ReplayBuffer(cfg.replay_size, obs_dim, self.act_dim, dtype=dtype, agents=k)
        if cfg.her is not None and goals is not None:  # hindsight replay, on a goal env (without one: act, not train)
            self.replay = HindsightReplay(cfg.replay_size, goals, cfg.her, cfg.her_k, dtype=dtype, agents=k)
        self.schedule = GaussianNoise(cfg.sigma_start, cfg.sigma_end, cfg.sigma_decay)  # also delta's schedule
        n = len(self.seeds)
        self.noise = exploration_kind(cfg.noise)(cfg, n, self.act_dim, self.schedule)  # how each agent explores
        self.perturbed = self.actor.net.copy()  # the actor that explores, under parameter noise
        self.probe = self.actor.net.copy()  # a fresh perturbation, to measure d(pi, pi~)
        self.grad_actor, self.grad_critic = np.empty_like(self.actor.net.theta), np.empty_like(self.critic.theta)
        self.learn_steps = 0
        self.last_distance = np.full(n, np.nan)  # the last d(pi, pi~) measured (parameter noise), per agent
        self.last_actor_loss = np.full(n, np.nan)  # the last learning step's -mean Q(s, mu(s)), per agent
        self.histories = [History(HISTORY_FIELDS) for _ in range(n)]

    @classmethod
    def new(cls, env: EnvSpec, cfg: Config, seed: int = 0) -> DDPG:
        """An untrained agent for ``env`` (an id, factory or instance), e.g. to load weights into."""
        env = make_env(env)
        goals = GoalInput.of(env)  # a goal env: its networks' input
        return cls(*(box_spaces(env) if goals is None else (goals.space.shape[0], env.action_space)), cfg, seed, goals)

    @property
    def history(self) -> History:
        """The per-episode training records (of a single agent; a stack has ``histories[k]``)."""
        if self.stacked:
            raise AttributeError("a stack of agents has one history per agent: use histories[k] or select(k)")
        return self.histories[0]

    @history.setter
    def history(self, history: History) -> None:
        self.histories = [history]

    @property
    def seeds(self) -> list[int]:
        """The seed of each agent, in the stack's order (a single agent: one)."""
        return self.stack.seeds

    @property
    def stacked(self) -> bool:
        """Whether this is a stack of agents (its arrays a row per agent), not a single agent."""
        return self.stack.stacked

    # --- acting --------------------------------------------------------------------------
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action ``mu(s)`` for one state (shape (obs_dim,)) or a batch (a stack: one per agent)."""
        obs = np.asarray(obs)
        one = obs.ndim == (2 if self.stacked else 1)
        a = self.actor.forward(obs[..., None, :] if one else obs)
        return a[..., 0, :] if one else a

    def begin_episode(self, agents=None) -> None:
        """Each agent (``agents``: which) starts an episode: its OU process is reset; under parameter noise, its
        perturbed actor for this episode is drawn (:class:`~twolink_edu.noise.ParamExploration`).
        """
        for k in range(len(self.seeds)) if agents is None else agents:
            self.noise.begin_episode(self, k)

    def explore(self, obs: np.ndarray) -> np.ndarray:
        """The behaviour policy's action for one state (per agent of a stack): Eq. 1, or the perturbed actor.

        Shown in chapters 05 and 09.
        """
        s = np.asarray(obs)[..., None, :]  # a batch of one state (per agent)
        actor = self.noise.actor(self)  # mu, or under parameter noise the perturbed actor
        a = self.bounds.centre + self.bounds.half * actor.forward(s)[..., 0, :]
        if self.noise.additive:  # Gaussian or OU action noise, one draw per agent
            noise = [self.noise.sample(k, rng) for k, rng in enumerate(self.rng_noise)]
            a = a + self.bounds.half * (np.stack(noise) if self.stacked else noise[0])  # Eq. 1
        return np.clip(a, self.bounds.low, self.bounds.high)

    @property
    def sigma(self) -> float | np.ndarray:
        """The exploration scale now: the parameter-noise std, or the action-noise std."""
        return self.stack.per_agent(self.noise.sigmas())

    @property
    def delta(self) -> float | np.ndarray:
        """The target distance of Eq. 13 (parameter noise): fixed, or the Gaussian schedule's std now."""
        delta = self.cfg.param_delta if self.cfg.param_delta is not None else self.schedule.sigma
        return self.stack.per_agent([delta] * len(self.seeds))

    # --- learning ------------------------------------------------------------------------
    def bellman_target(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        """Eq. 4: ``y = r + gamma (1 - terminated) Q'(s', mu'(s'))``, shape (N, 1).

        Shown in chapter 05.
        """
        a_next = self.bounds.centre + self.bounds.half * self.actor_target.forward(batch["next_obs"])
        q_next = self.critic_target.forward(np.concatenate([batch["next_obs"], a_next], axis=-1))
        not_done = (1.0 - batch["terminated"])[..., None]
        return batch["rew"][..., None] + self.cfg.gamma * not_done * q_next  # Eq. 4

    def critic_gradient(self, batch: dict[str, np.ndarray], y: np.ndarray) -> tuple[float, np.ndarray]:
        """Critic loss ``L = mean (y - Q(s, a))^2`` and its gradient with respect to ``theta_Q``.

        Shown in chapter 05.
        """
        q, tape = self.critic.forward(np.concatenate([batch["obs"], batch["act"]], axis=-1), keep=True)
        err = q - y
        _, grad = self.critic.backward(tape, 2.0 * err / err.shape[-2], out=self.grad_critic)
        return self.stack.per_agent(np.mean(err**2, axis=(-2, -1))), grad

    def actor_gradient(self, obs: np.ndarray) -> tuple[float, np.ndarray]:
        """Actor loss ``-J = -mean Q(s, mu(s))`` and its gradient, Eq. 5: ``dQ/da`` from the critic, through the actor.

        Shown in chapter 05.
        """
        a, tape_mu = self.actor.forward(obs, keep=True)
        q, tape_q = self.critic.forward(np.concatenate([obs, a], axis=-1), keep=True)
        dy = np.full((*obs.shape[:-1], 1), -1.0 / obs.shape[-2], dtype=self.critic.dtype)
        dx, _ = self.critic.backward(tape_q, dy, params=False)  # only the input gradient is needed
        dq_da = dx[..., self.obs_dim :]  # the action part of the critic's input gradient  # Eq. 5
        grad = self.actor.backward(tape_mu, dq_da, out=self.grad_actor)[1]  # Eq. 5: chain rule into theta_mu
        return self.stack.per_agent(-np.mean(q, axis=(-2, -1))), grad

    def sample(self) -> dict[str, np.ndarray]:
        """A replay minibatch (one per agent of a stack, each from the agent's own generator)."""
        return self.replay.sample(self.cfg.batch_size, self.stack.pick(self.rng_replay))

    def learn(self, batch: dict[str, np.ndarray] | None = None) -> float | np.ndarray:
        """One DDPG update from a replay minibatch (sampled unless given); returns the critic loss (the actor's loss
        is kept in ``last_actor_loss``, one per agent).

        Shown in chapter 05.
        """
        if batch is None:
            batch = self.sample()
        y = self.bellman_target(batch)
        loss, grad_q = self.critic_gradient(batch, y)
        check_finite("the critic loss", loss)
        self.opt_critic.step(self.critic.theta, grad_q)
        loss_mu, grad_mu = self.actor_gradient(batch["obs"])
        self.opt_actor.step(self.actor.net.theta, grad_mu)
        self.last_actor_loss[:] = loss_mu
        soft_update(self.critic_target.theta, self.critic.theta, self.cfg.tau)  # Eq. 6
        soft_update(self.actor_target.theta, self.actor.net.theta, self.cfg.tau)  # Eq. 6
        self.schedule.decay_step()
        self.learn_steps += 1
        return loss

    def adapt_param_noise(self) -> float | np.ndarray:
        """Measure ``d(pi, pi~)`` (Eq. 13) on a replay batch for a fresh perturbation; adapt ``sigma``.

        Shown in chapter 09.
        """
        obs = self.sample()["obs"]
        for k, noise in enumerate(self.noise.scales):
            theta, probe = self.stack.rows(self.actor.net.theta)[k], self.stack.rows(self.probe.theta)[k]
            noise.perturb(theta, self.actor.net.perturbable, self.rng_noise[k], probe)
        d = policy_distance(self.actor.net.forward(obs), self.probe.forward(obs))  # half-range units: tanh outputs
        delta = self.delta
        for k, noise in enumerate(self.noise.scales):
            noise.adapt(float(self.stack.rows(np.asarray(d))[k]), float(self.stack.rows(np.asarray(delta))[k]))
        self.last_distance[:] = d
        return d

    def store(self, obs: np.ndarray, a: np.ndarray, step, ended: np.ndarray) -> None:
        """Put this step's transitions (one per agent of a stack, as :class:`EnvBatch` gives them) into the replay;
        ``ended``: whose episode ends with it (what hindsight replay needs, with the step's goals)."""
        hindsight = {"goal": step.goal, "ended": ended} if isinstance(self.replay, HindsightReplay) else {}
        self.replay.add(obs, a, step.reward, step.next_obs, step.terminated, **hindsight)

    def weights(self) -> dict[str, np.ndarray]:
        """The trained networks' parameters, flat: what a stored run keeps of the agent (``actor``, ``critic``)."""
        return {"actor": self.actor.net.theta, "critic": self.critic.theta}

    def set_weights(self, weights: dict[str, np.ndarray]) -> None:
        """Load :meth:`weights` (of a stored run, say); a clear error if one is missing or of another shape."""
        set_weights({"actor": self.actor.net, "critic": self.critic}, weights)

    # --- a stack's agents ------------------------------------------------------------------
    def select(self, agents: int | list[int]) -> DDPG:
        """From a stack: agent ``k`` as a single agent (an int), or a smaller stack (a list); copies of their arrays.

        Each attribute is split as :data:`SHARED` and :data:`PER_AGENT` say
        (:meth:`~twolink_edu.algos.stack.Stack.split`).  The agents take their generators and histories along (the
        same objects, not copies), so a selected agent goes on as it would have in the stack: go on with the
        selected agents, not with the stack.  ``select([k])`` is a stack of one.
        """
        clone = self.stack.split(self, agents, SHARED, PER_AGENT)
        clone.noise.schedule = clone.schedule  # the copied exploration follows the copied schedule
        return clone

    # --- saving, and checkpoints -------------------------------------------------------------
    def save(self, path: str | Path, replay: bool = False) -> Path:
        """Write this agent to ``path`` (``.npz`` + JSON, no pickle); ``replay=True`` keeps the replay buffer too.

        ``DDPG.load(path)`` reads it back: the same networks, optimiser statistics, noise and
        history (``act`` gives the same actions).
        """
        if self.stacked:
            raise ValueError("save() writes one agent: take agent k out of the stack with select(k) first")
        if replay and isinstance(self.replay, HindsightReplay):
            raise ValueError(
                "an agent file keeps a plain replay: a hindsight replay lives in checkpoints; save without it"
            )
        arrays, meta = self.state()
        if not replay:
            arrays = {k: v for k, v in arrays.items() if not k.startswith("replay_")}
        return saving.save(path, self.LEARNER, self, arrays, {**meta, "seed": self.seeds[0]})

    @classmethod
    def load(cls, path: str | Path) -> DDPG:
        """The agent :meth:`save` wrote to ``path``; a one-line error naming the field of a file that is not one.

        Every field and array is checked before it is used (:func:`twolink_edu.algos.saving.load`).
        """
        return saving.load(path, cls, lambda obs_dim, space, cfg, values: cls(obs_dim, space, cfg, values["seed"]))

    @staticmethod
    def value_kinds(cfg: Config) -> dict[str, Any]:
        """What the values of a saved agent are (:func:`twolink_edu.algos.saving.check_values`)."""
        kinds = {"seed": "count", "learn_steps": "count", "last_distance": "number", "rng_noise": "rng"}
        kinds |= {"rng_replay": "rng", "schedule": {"sigma": "nonnegative"}}
        return {**kinds, "noise": exploration_kind(cfg.noise).STATE}

    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Every array and value of a single agent, or of a stack of one (for a checkpoint)."""
        arrays = self.stack.arrays_of_one(self._parts())
        replay = {k: v if k == "replay_ptr_size" else self.stack.rows(v)[0] for k, v in self.replay.state().items()}
        meta = {
            "learn_steps": self.learn_steps,
            "last_distance": float(self.last_distance[0]),
            "rng_noise": rng_state(self.rng_noise[0]),
            "rng_replay": rng_state(self.rng_replay[0]),
            "schedule": self.schedule.state(),
            "noise": self.noise.state(0),
        }
        return {**arrays, **replay, **self.histories[0].state()}, meta

    def load_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore a single agent (or a stack of one) from :meth:`state` (without ``replay_*`` arrays, the replay
        buffer stays empty)."""
        self.stack.load_one(self._parts(), arrays)
        if "replay_ptr_size" in arrays:
            lead = (1,) if self.stacked else ()
            self.replay.load({k: v.reshape(lead + v.shape) if k != "replay_ptr_size" else v for k, v in arrays.items()})
        self.histories[0].load(arrays)
        self.learn_steps = int(meta["learn_steps"])
        self.last_distance[0] = float(meta["last_distance"])
        set_rng_state(self.rng_noise[0], meta["rng_noise"])
        set_rng_state(self.rng_replay[0], meta["rng_replay"])
        self.schedule.load(meta["schedule"])
        self.noise.load(0, meta["noise"] if "noise" in meta else meta.get("ou") or meta.get("param_noise"))

    def _parts(self) -> list[tuple[str, np.ndarray]]:
        """The arrays a checkpoint or a file keeps (:meth:`~twolink_edu.algos.stack.Stack.arrays_of_one`)."""
        return [
            ("actor", self.actor.net.theta),
            ("critic", self.critic.theta),
            ("actor_target", self.actor_target.theta),
            ("critic_target", self.critic_target.theta),
            ("perturbed", self.perturbed.theta),
            ("opt_actor", self.opt_actor.state),
            ("opt_critic", self.opt_critic.state),
        ]


def train(
    env: EnvSpec,
    cfg: Config | None = None,
    seed: int = 0,
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
    checkpoint: str | Path | None = None,
    log: str | Path | Callable[[dict], object] | None = None,
    agent: DDPG | None = None,
) -> DDPG:
    """Train DDPG on ``env`` (an id, a factory or an instance) for ``episodes`` or ``total_steps``.

    The first episode starts from ``env.reset(seed=seed)``; the agent's generators come from
    ``seed`` too, so the same seed gives the same numbers.  A ``total_steps`` budget ends after
    the episode in which it is reached.  With ``checkpoint`` (a ``.npz`` path) the run saves
    itself every ``cfg.checkpoint_every`` episodes and at the end, and a run started with an
    existing checkpoint resumes from it -- giving the numbers the uninterrupted run would have (Ctrl-C
    writes no checkpoint: a run stopped goes on from its last one).
    ``log`` (a CSV path, or a function of one row) receives each episode as it ends
    (:class:`~twolink_edu.algos.loop.EpisodeLog`).

    ``agent`` (trained, or loaded with ``DDPG.load``) goes on training: its networks, optimiser statistics, noise,
    generators, history and replay (an agent loaded from a file saved without it has an empty replay: learning then
    starts again after ``learning_starts`` new transitions).  ``episodes`` or ``total_steps`` count what is trained
    more, as Stable-Baselines3's ``learn(reset_num_timesteps=False)`` does; ``cfg`` None means the agent's (another
    is refused).  The env's generator is not part of an agent: the env's episodes are drawn anew, from ``seed`` and
    the episodes the agent has done, so 3 episodes and 3 more are not in general the 6-episode run (a checkpoint
    gives that).  The agent given is left as it was; the one returned has the seed of this run.

    Raises :class:`~twolink_edu.algos.common.TrainingDiverged` if a loss becomes NaN or inf.
    """
    cfg = config_for(cfg, Config, "ddpg") if agent is None else continued(agent, DDPG, cfg, checkpoint)
    budget, seed = Budget(episodes, total_steps), check_seed(seed)
    saver = None if checkpoint is None else Checkpoint(checkpoint, seed, cfg)
    envs = EnvBatch(env, 1)
    stack = DDPG(*box_spaces(envs), cfg, [seed], check_goals(cfg, envs))
    if agent is not None:
        check_same_spaces(agent, *box_spaces(envs))
        stack.load_state(*agent.state())
        budget = budget.more(len(agent.history), _steps_done(agent))
    warn_if_nothing_is_learned(cfg, Budget(episodes, total_steps), envs.episode_limit, _steps_done(stack, stored=True))
    log = EpisodeLog(log, run_identity("ddpg", [seed], cfg))
    return _train(stack, envs, budget, progress, saver, log)[0]


def _steps_done(agent: DDPG, stored: bool = False) -> int:
    """The env steps an agent (a single one, or a stack of one) has trained for; ``stored``: those its replay has
    received towards ``learning_starts`` (none if its replay is empty)."""
    return 0 if stored and len(agent.replay) == 0 else agent.histories[0].steps_so_far()


def textbook_train(env: EnvSpec, cfg: Config, seed: int, episodes: int) -> DDPG:
    """DDPG's loop and nothing else, for one agent and one environment: the numbers :func:`train` gives for the same
    seed with one BLAS thread (``train`` runs the same steps, for a stack of seeds, with checkpoints, progress, logs
    and BLAS pinned to one thread).  Shown in chapter 05.
    """
    env = make_env(env)
    agent = DDPG(*box_spaces(env), cfg, seed)
    obs, _ = env.reset(seed=seed)
    steps, start = 0, time.perf_counter()
    for _ in range(episodes):
        agent.begin_episode()  # a fresh OU process, or a fresh perturbed actor (§4)
        ret, length, loss, done = 0.0, 0, float("nan"), False
        while not done:
            a = agent.explore(obs)  # Eq. 1: mu(s) + N, or the perturbed actor
            next_obs, r, terminated, truncated, info = env.step(a.astype(env.action_space.dtype))
            agent.replay.add(obs, a, r, next_obs, terminated)
            steps, ret, length = steps + 1, ret + r, length + 1
            if steps > cfg.learning_starts:
                loss = float(agent.learn())  # Eqs. 4-6: the critic, the actor, the targets
            if agent.noise.adaptive and steps % cfg.param_adapt_every == 0 and steps >= cfg.param_adapt_starts:
                agent.adapt_param_noise()  # Eq. 13
            obs, done = next_obs, terminated or truncated or length >= cfg.max_episode_steps
        delta = agent.delta if agent.noise.adaptive else float("nan")
        agent.history.append(
            **{"return": ret, "length": length, "success": info.get("is_success", np.nan), "steps": steps},
            sigma=agent.sigma, distance=agent.last_distance[0], delta=delta,
            wall_time=time.perf_counter() - start, critic_loss=loss, actor_loss=agent.last_actor_loss[0],
        )  # fmt: skip
        obs, _ = env.reset()
    return agent


def train_seeds(
    env: EnvSpec,
    cfg: Config | None = None,
    seeds: list[int] = (0, 1, 2, 3, 4),
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
    log: str | Path | Callable[[dict], object] | None = None,
) -> list[DDPG]:
    """Train one agent per seed in one process, as a stack (chapter 08); agent ``k`` as ``train(seed=seeds[k])``.

    The ``K`` agents' networks are stacked, so each layer is one batched matrix product for all
    of them, and their ``K`` arms step as one vectorised environment: the same numbers as ``K``
    separate runs (to rounding), for a fraction of the time.  Each agent stops at its own budget
    and leaves the stack; returns the trained agents as single agents, in the order of ``seeds``.
    """
    cfg, budget, seeds = config_for(cfg, Config, "ddpg"), Budget(episodes, total_steps), check_seeds(seeds)
    envs = EnvBatch(env, len(seeds))
    warn_if_nothing_is_learned(cfg, budget, envs.episode_limit)
    log = EpisodeLog(log, run_identity("ddpg", seeds, cfg))
    return _train(DDPG(*box_spaces(envs), cfg, seeds, check_goals(cfg, envs)), envs, budget, progress, None, log)


def check_goals(cfg: Config, envs: EnvBatch) -> GoalInput | None:
    """The goal env's input for hindsight replay; a one-line error if ``cfg.her`` is set and the env has no goals."""
    if cfg.her is not None and envs.goals is None:
        raise ValueError(
            f"Config.her={cfg.her!r} relabels goals: train on a goal env (a Dict observation with observation, "
            "achieved_goal and desired_goal, and compute_reward), e.g. an id of twolink_edu.envs.GOALS"
        )
    return envs.goals


def warn_if_nothing_is_learned(cfg: Config, budget: Budget, env_limit: int | None, stored: int = 0) -> None:
    """A warning (one line) when a budget cannot take the replay past ``learning_starts``, where learning begins: a
    step budget not above it, or episodes that, all as long as they may be, are not (``stored``: steps an agent that
    goes on has put in its replay towards it already)."""
    left = cfg.learning_starts - stored
    if left <= 0:
        return
    if budget.total_steps is not None and budget.total_steps <= left:
        warnings.warn(
            f"total_steps={budget.total_steps} is not more than learning_starts={cfg.learning_starts}: DDPG learns "
            "only once the replay holds more transitions than that, so little or nothing is learned (critic_loss NaN "
            "until then); give a larger budget or a smaller learning_starts",
            stacklevel=3,
        )
    longest = min(cfg.max_episode_steps, env_limit or cfg.max_episode_steps)
    if budget.episodes is not None and budget.episodes * longest <= left:
        warnings.warn(
            f"{budget.episodes} episodes of at most {longest} steps are not more than learning_starts="
            f"{cfg.learning_starts} env steps: DDPG learns nothing (critic_loss stays NaN); give more episodes or a "
            "smaller learning_starts",
            stacklevel=3,
        )


def _train(
    agent: DDPG, envs: EnvBatch, budget: Budget, progress: bool, saver: Checkpoint | None, log: EpisodeLog
) -> list[DDPG]:
    """The DDPG loop (chapter 05) for a stack of ``K`` agents in lockstep (``K = 1`` for train): act, store, learn.

    Every step each agent acts with its exploration policy, stores the transition and, once the
    replay holds more than ``learning_starts`` of them, learns from a minibatch; under parameter noise it
    adapts sigma every ``param_adapt_every`` steps.  When an agent's episode ends it is
    recorded, and the agent explores anew (a fresh perturbation) or, its budget spent, leaves.
    :func:`textbook_train` is the same loop for one agent, without the rest (what chapter 05 prints).
    """
    cfg, n = agent.cfg, len(agent.seeds)
    obs, steps, wall_before, learns_after = _start(agent, envs, saver)
    episode = np.array([len(h) for h in agent.histories])
    if saver and budget.reached(int(episode[0]), steps):  # resumed at its budget: nothing more to train
        return [agent.select(0)]
    finished: dict[int, DDPG] = {}  # position in the seeds -> the agent, once its budget is spent
    live = list(range(n))  # positions of the agents still training
    label = f"DDPG ({cfg.noise} noise)" + (f", {n} seeds" if n > 1 else "")
    with Training(label, budget.bar_total(n), progress, int(episode.sum()), wall_before, log) as run:
        agent.begin_episode()
        ret, length, loss = np.zeros(n), np.zeros(n, dtype=int), np.full((2, n), np.nan)  # critic's, actor's
        while live:
            a = agent.explore(obs)  # Eq. 1, or the perturbed actor
            step = envs.step(a)
            steps, ret, length = steps + 1, ret + step.reward, length + 1
            ended = step.terminated | step.truncated | (length >= cfg.max_episode_steps)
            agent.store(obs, a, step, ended)
            if steps > learns_after:  # the replay holds more than learning_starts transitions
                try:
                    loss[:] = agent.learn(), agent.last_actor_loss  # Eqs. 4-6
                except TrainingDiverged as err:
                    raise diverged_at(err, int(episode[live].min()), int(length.max()) - 1) from None
            if agent.noise.adaptive and steps % cfg.param_adapt_every == 0 and steps >= cfg.param_adapt_starts:
                agent.adapt_param_noise()  # Eq. 13
            obs, wall = step.obs, run.share(len(live))
            if not ended.any():
                continue
            _record(agent, ended, ret, length, step.success, steps, wall, loss)
            episode[np.asarray(live)[ended]] += 1
            run.recorded(int(ended.sum()), agent.histories, agent.seeds)
            stay = np.array([not budget.reached(episode[k], steps) for k in live])
            if saver and stay[0] and saver.due(episode[0] - 1, episode[0]):
                saver.write(*_snapshot(agent, envs, steps))
            envs.restart(ended & stay, obs)  # after the checkpoint: it holds the env before the next draw
            ret[ended], length[ended], loss[:, ended] = 0.0, 0, np.nan
            agent.begin_episode(np.flatnonzero(ended & stay))
            if not stay.all():  # agents whose budget is spent leave the stack
                for i in np.flatnonzero(~stay):
                    finished[live[i]] = agent.select(int(i))
                if stay.any():
                    keep = np.flatnonzero(stay)
                    agent = agent.select(list(keep))
                    envs.keep(keep)
                    obs, ret, length, loss = obs[keep], ret[keep], length[keep], loss[:, keep]
                live = [k for k, s in zip(live, stay, strict=True) if s]
    if saver:
        saver.write(*_snapshot(finished[0], envs, steps))
    return [finished[k] for k in range(n)]


def _record(agent: DDPG, ended, ret, length, success, steps: int, wall: float, loss) -> None:
    """Append each ended episode to its agent's history (``loss``: each agent's last critic and actor losses)."""
    sigma, delta = agent.sigma, agent.delta
    for i in np.flatnonzero(ended):
        agent.histories[i].append(
            **{"return": ret[i], "length": length[i], "success": success[i], "steps": steps},
            sigma=sigma[i],
            distance=agent.last_distance[i],
            delta=delta[i] if agent.noise.adaptive else float("nan"),
            wall_time=wall,
            critic_loss=loss[0, i],
            actor_loss=loss[1, i],
        )


def _snapshot(agent: DDPG, envs: EnvBatch, steps: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """A single agent's checkpoint, taken at the end of an episode: its state, the env's generator, the steps."""
    arrays, meta = agent.state()
    return arrays, {"agent": meta, "steps": steps, "env_rng": rng_state(envs.rngs[0])}


def _start(agent: DDPG, envs: EnvBatch, saver: Checkpoint | None) -> tuple[np.ndarray, int, float, int]:
    """The first observations, the env steps done, the wall time spent, and the step after which learning begins:
    none and ``learning_starts``, a checkpoint's, or those of an agent trained before that goes on.

    From a checkpoint the agent (a stack of one) is loaded and its env starts the next episode as
    the uninterrupted run would.  An agent that goes on with an empty replay (loaded from a file saved
    without it) learns again once it holds more than ``learning_starts`` new transitions.
    """
    done = len(agent.histories[0])  # an agent trained before goes on: its env's episodes drawn from the seed and them
    obs = envs.reset([going_on_seed(agent.seeds[0], done)] if done else agent.seeds)
    resumed = saver.read() if saver else None
    steps, wall = _steps_done(agent), agent.histories[0].wall_time_so_far()  # a trained agent going on, or none
    if resumed:
        arrays, run = resumed
        agent.load_state(arrays, run["agent"])
        envs.set_rng_states([run["env_rng"]])
        envs.restart(np.ones(1, dtype=bool), obs)
        steps, wall = int(run["steps"]), agent.histories[0].wall_time_so_far()
    return obs, steps, wall, agent.cfg.learning_starts + (steps if len(agent.replay) == 0 else 0)


Agent = DDPG
"""What ``train`` returns (every learner module has ``Config``, ``Agent`` and ``train``)."""

__all__ = ["DDPG", "Agent", "Config", "train", "train_seeds"]
