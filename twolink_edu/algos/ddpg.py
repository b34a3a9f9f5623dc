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
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.algos.common import (
    History,
    SharedSettings,
    TrainingDiverged,
    box_spaces,
    budget,
    check_config,
    check_finite,
    check_writable,
    diverged_at,
    load_checkpoint,
    progress_bar,
    rng_state,
    save_checkpoint,
    set_rng_state,
    single_blas_thread,
)
from twolink_edu.evaluation import EnvSpec, make_env
from twolink_edu.nn import MLP, soft_update
from twolink_edu.noise import AdaptiveParamNoise, GaussianNoise, OUNoise, policy_distance
from twolink_edu.optim import Adam
from twolink_edu.policies import ActionBounds, DeterministicActor
from twolink_edu.replay import ReplayBuffer

NOISE_TYPES = ("gaussian", "ou", "param", "none")
HISTORY_FIELDS = ("return", "length", "success", "steps", "wall_time", "sigma", "distance", "delta", "critic_loss")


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
    """Exploration: "gaussian" or "ou" action noise (Eq. 1), "param" (parameter noise, §4), or "none"."""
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
    param_delta: float | None = None
    """Target distance delta of Eq. 13; None: the std the Gaussian schedule would have now (paper: delta = sigma)."""
    final_init: float = 3e-3
    """Output layers initialised U(-final_init, final_init) (Lillicrap et al. 2016)."""
    checkpoint_every: int = 50
    """Episodes between checkpoints when ``train`` is given a checkpoint path (ours)."""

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
            whole=("batch_size", "replay_size", "max_episode_steps", "param_adapt_every", "checkpoint_every"),
            nonnegative_whole=("learning_starts",),
            flags=("layer_norm",),
        )
        if self.sigma_end > self.sigma_start:
            raise ValueError(f"Config.sigma_end ({self.sigma_end}) must be <= sigma_start ({self.sigma_start})")
        if not self.param_alpha > 1:
            raise ValueError(
                f"Config.param_alpha must be > 1 (sigma is multiplied or divided by it), got {self.param_alpha!r}"
            )
        if self.noise not in NOISE_TYPES:
            raise ValueError(f"Config.noise must be one of {NOISE_TYPES}, got {self.noise!r}")
        if self.param_delta is not None and not (
            isinstance(self.param_delta, (int, float))
            and not isinstance(self.param_delta, bool)
            and self.param_delta > 0
        ):
            raise ValueError(f"Config.param_delta must be None or > 0, got {self.param_delta!r}")

    def as_dict(self) -> dict[str, Any]:
        """The config as JSON-able values (recorded with results and checkpoints)."""
        d = asdict(self)
        d["hidden_sizes"] = list(self.hidden_sizes)
        return d


def _config_from_dict(d: dict[str, Any]) -> Config:
    known = {f.name for f in fields(Config)}
    return Config(**{k: (tuple(v) if k == "hidden_sizes" else v) for k, v in d.items() if k in known})


class DDPG:
    """A DDPG agent: actor ``mu``, critic ``Q``, their targets, optimisers, replay and exploration.

    ``act(obs)`` is the deterministic policy (within the action bounds); ``history`` holds the
    per-episode training records once :func:`train` has run.
    """

    def __init__(self, obs_dim: int, action_space, cfg: Config, seed: int = 0) -> None:
        self.cfg = cfg
        self.obs_dim = obs_dim
        self.bounds = ActionBounds.of(action_space)
        self.act_dim = len(self.bounds.low)
        dtype = np.dtype(cfg.dtype)
        init, self.rng_noise, self.rng_replay = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
        )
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
        self.opt_actor = Adam(self.actor.net.size, lr=cfg.lr_actor, dtype=dtype)
        self.opt_critic = Adam(self.critic.size, lr=cfg.lr_critic, dtype=dtype)
        self.replay = ReplayBuffer(cfg.replay_size, obs_dim, self.act_dim, dtype=dtype)
        self.schedule = GaussianNoise(cfg.sigma_start, cfg.sigma_end, cfg.sigma_decay)  # also delta's schedule
        self.ou = OUNoise(self.act_dim, cfg.ou_theta, cfg.ou_sigma) if cfg.noise == "ou" else None
        self.param_noise = AdaptiveParamNoise(cfg.param_sigma_init, cfg.param_alpha) if cfg.noise == "param" else None
        self.perturbed = self.actor.net.copy()  # the actor that explores, under parameter noise
        self.probe = self.actor.net.copy()  # a fresh perturbation, to measure d(pi, pi~)
        self.grad_actor, self.grad_critic = np.empty_like(self.actor.net.theta), np.empty_like(self.critic.theta)
        self.learn_steps = 0
        self.last_distance = float("nan")  # the last d(pi, pi~) measured (parameter noise)
        self.history = History(HISTORY_FIELDS)

    # --- acting --------------------------------------------------------------------------
    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic action ``mu(s)`` for one state (shape (obs_dim,)) or a batch."""
        obs = np.asarray(obs)
        a = self.actor.forward(np.atleast_2d(obs))
        return a[0] if obs.ndim == 1 else a

    def begin_episode(self) -> None:
        """Reset the OU process; under parameter noise, draw this episode's perturbed actor."""
        if self.ou is not None:
            self.ou.reset()
        if self.param_noise is not None:
            self.param_noise.perturb(
                self.actor.net.theta, self.actor.net.perturbable, self.rng_noise, self.perturbed.theta
            )

    def explore(self, obs: np.ndarray) -> np.ndarray:
        """The behaviour policy's action for one state (Eq. 1, or the perturbed actor), within bounds."""
        s = np.asarray(obs)[None]
        if self.param_noise is not None:
            a = self.bounds.centre + self.bounds.half * self.perturbed.forward(s)[0]
        else:
            a = self.actor.forward(s)[0]
            if self.cfg.noise == "gaussian":
                a = a + self.bounds.half * self.schedule.sample(self.act_dim, self.rng_noise)  # Eq. 1
            elif self.cfg.noise == "ou":
                a = a + self.bounds.half * self.ou.sample(self.act_dim, self.rng_noise)  # Eq. 1
        return np.clip(a, self.bounds.low, self.bounds.high)

    @property
    def sigma(self) -> float:
        """The exploration scale now: the parameter-noise std, or the action-noise std."""
        if self.param_noise is not None:
            return self.param_noise.sigma
        return self.ou.sigma if self.ou is not None else (self.schedule.sigma if self.cfg.noise == "gaussian" else 0.0)

    @property
    def delta(self) -> float:
        """The target distance of Eq. 13 (parameter noise): fixed, or the Gaussian schedule's std now."""
        return self.cfg.param_delta if self.cfg.param_delta is not None else self.schedule.sigma

    # --- learning ------------------------------------------------------------------------
    def bellman_target(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        """Eq. 4: ``y = r + gamma (1 - terminated) Q'(s', mu'(s'))``, shape (N, 1)."""
        a_next = self.bounds.centre + self.bounds.half * self.actor_target.forward(batch["next_obs"])
        q_next = self.critic_target.forward(np.concatenate([batch["next_obs"], a_next], axis=1))
        not_done = (1.0 - batch["terminated"])[:, None]
        return batch["rew"][:, None] + self.cfg.gamma * not_done * q_next  # Eq. 4

    def critic_gradient(self, batch: dict[str, np.ndarray], y: np.ndarray) -> tuple[float, np.ndarray]:
        """Critic loss ``L = mean (y - Q(s, a))^2`` and its gradient with respect to ``theta_Q``."""
        q, tape = self.critic.forward(np.concatenate([batch["obs"], batch["act"]], axis=1), keep=True)
        err = q - y
        _, grad = self.critic.backward(tape, 2.0 * err / len(err), out=self.grad_critic)
        return float(np.mean(err**2)), grad

    def actor_gradient(self, obs: np.ndarray) -> np.ndarray:
        """Eq. 5 as a gradient of the loss ``-J = -mean Q(s, mu(s))``: ``dQ/da`` from the critic, through the actor."""
        a, tape_mu = self.actor.forward(obs, keep=True)
        _, tape_q = self.critic.forward(np.concatenate([obs, a], axis=1), keep=True)
        dy = np.full((len(obs), 1), -1.0 / len(obs), dtype=self.critic.dtype)
        dx, _ = self.critic.backward(tape_q, dy, params=False)  # only the input gradient is needed
        dq_da = dx[:, self.obs_dim :]  # the action part of the critic's input gradient  # Eq. 5
        return self.actor.backward(tape_mu, dq_da, out=self.grad_actor)[1]  # Eq. 5: chain rule into theta_mu

    def learn(self, batch: dict[str, np.ndarray] | None = None) -> float:
        """One DDPG update from a replay minibatch (sampled unless given); returns the critic loss."""
        if batch is None:
            batch = self.replay.sample(self.cfg.batch_size, self.rng_replay)
        y = self.bellman_target(batch)
        loss, grad_q = self.critic_gradient(batch, y)
        check_finite("the critic loss", loss)
        self.opt_critic.step(self.critic.theta, grad_q)
        self.opt_actor.step(self.actor.net.theta, self.actor_gradient(batch["obs"]))
        soft_update(self.critic_target.theta, self.critic.theta, self.cfg.tau)  # Eq. 6
        soft_update(self.actor_target.theta, self.actor.net.theta, self.cfg.tau)  # Eq. 6
        self.schedule.decay_step()
        self.learn_steps += 1
        return loss

    def adapt_param_noise(self) -> float:
        """Measure ``d(pi, pi~)`` (Eq. 13) on a replay batch for a fresh perturbation; adapt ``sigma``."""
        obs = self.replay.sample(self.cfg.batch_size, self.rng_replay)["obs"]
        self.param_noise.perturb(self.actor.net.theta, self.actor.net.perturbable, self.rng_noise, self.probe.theta)
        d = policy_distance(self.actor.net.forward(obs), self.probe.forward(obs))  # half-range units: tanh outputs
        self.param_noise.adapt(d, self.delta)
        self.last_distance = d
        return d

    # --- checkpoints ------------------------------------------------------------------------
    def state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays = {
            "actor": self.actor.net.theta,
            "critic": self.critic.theta,
            "actor_target": self.actor_target.theta,
            "critic_target": self.critic_target.theta,
            "perturbed": self.perturbed.theta,
            "opt_actor": self.opt_actor.state,
            "opt_critic": self.opt_critic.state,
            **self.replay.state(),
            **self.history.state(),
        }
        meta = {
            "learn_steps": self.learn_steps,
            "last_distance": self.last_distance,
            "rng_noise": rng_state(self.rng_noise),
            "rng_replay": rng_state(self.rng_replay),
            "schedule": self.schedule.state(),
            "ou": self.ou.state() if self.ou else None,
            "param_noise": self.param_noise.state() if self.param_noise else None,
        }
        return arrays, meta

    def load(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        for name, target in (
            ("actor", self.actor.net.theta),
            ("critic", self.critic.theta),
            ("actor_target", self.actor_target.theta),
            ("critic_target", self.critic_target.theta),
            ("perturbed", self.perturbed.theta),
            ("opt_actor", self.opt_actor.state),
            ("opt_critic", self.opt_critic.state),
        ):
            if arrays[name].shape != target.shape:
                raise ValueError(f"checkpoint {name} has shape {arrays[name].shape}, this agent needs {target.shape}")
            target[...] = arrays[name]
        self.replay.load(arrays)
        self.history.load(arrays)
        self.learn_steps = int(meta["learn_steps"])
        self.last_distance = float(meta["last_distance"])
        set_rng_state(self.rng_noise, meta["rng_noise"])
        set_rng_state(self.rng_replay, meta["rng_replay"])
        self.schedule.load(meta["schedule"])
        if self.ou:
            self.ou.load(meta["ou"])
        if self.param_noise:
            self.param_noise.load(meta["param_noise"])


def train(
    env: EnvSpec,
    cfg: Config | None = None,
    seed: int = 0,
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
    checkpoint: str | Path | None = None,
) -> DDPG:
    """Train DDPG on ``env`` (an id, a factory or an instance) for ``episodes`` or ``total_steps``.

    The first episode starts from ``env.reset(seed=seed)``; the agent's generators come from
    ``seed`` too, so the same seed gives the same numbers.  A ``total_steps`` budget ends after
    the episode in which it is reached.  With ``checkpoint`` (a ``.npz`` path) the run saves
    itself every ``cfg.checkpoint_every`` episodes and at the end, and a run started with an
    existing checkpoint resumes from it -- giving the numbers the uninterrupted run would have.

    Raises :class:`~twolink_edu.algos.common.TrainingDiverged` if a loss becomes NaN or inf.
    """
    cfg = cfg or Config()
    episodes, total_steps = budget(episodes, total_steps)
    if checkpoint is not None:
        check_writable(checkpoint)
    env = make_env(env)
    obs_dim, action_space = box_spaces(env)
    agent = DDPG(obs_dim, action_space, cfg, seed)
    episode, steps, wall_before = 0, 0, 0.0
    if checkpoint is not None and Path(checkpoint).exists():
        arrays, meta = load_checkpoint(checkpoint)
        if meta["seed"] != seed or _config_from_dict(meta["config"]) != cfg:
            raise ValueError(
                f"checkpoint {checkpoint} was made with another seed or config; "
                "use another checkpoint path, or delete it to start over"
            )
        agent.load(arrays, meta["agent"])
        set_rng_state(env.unwrapped.np_random, meta["env_rng"])
        episode, steps = int(meta["episode"]), int(meta["steps"])
        wall_before = float(agent.history["wall_time"][-1]) if len(agent.history) else 0.0

    def save() -> None:
        arrays, agent_meta = agent.state()
        meta = {"seed": seed, "config": cfg.as_dict(), "agent": agent_meta, "episode": episode, "steps": steps}
        save_checkpoint(checkpoint, arrays, {**meta, "env_rng": rng_state(env.unwrapped.np_random)})

    start = time.perf_counter()
    bar = progress_bar(episodes, progress, f"DDPG ({cfg.noise} noise)")
    bar.update(episode)
    blas = single_blas_thread()  # takes effect now; restored below
    try:
        while (episodes is None or episode < episodes) and (total_steps is None or steps < total_steps):
            obs, _ = env.reset(seed=seed if episode == 0 else None)
            agent.begin_episode()
            ret, loss, success = 0.0, float("nan"), False
            for t in range(cfg.max_episode_steps):
                a = agent.explore(obs)
                next_obs, r, terminated, truncated, info = env.step(a.astype(action_space.dtype))
                agent.replay.add(obs, a, r, next_obs, terminated)
                steps += 1
                ret += float(r)
                if steps > cfg.learning_starts:
                    try:
                        loss = agent.learn()
                    except TrainingDiverged as err:
                        raise diverged_at(err, episode, t) from None
                if agent.param_noise is not None and steps % cfg.param_adapt_every == 0:
                    agent.adapt_param_noise()
                obs = next_obs
                if terminated or truncated:
                    success = bool(info.get("is_success", False))
                    break
            agent.history.append(
                **{"return": ret, "length": t + 1, "success": success, "steps": steps, "sigma": agent.sigma},
                distance=agent.last_distance,
                delta=agent.delta if agent.param_noise is not None else float("nan"),
                wall_time=wall_before + time.perf_counter() - start,
                critic_loss=loss,
            )
            episode += 1
            bar.update(1)
            recent = agent.history["success"][-100:]
            bar.set_postfix(ret=f"{ret:.1f}", success=f"{recent.mean():.0%}", sigma=f"{agent.sigma:.3g}")
            if checkpoint is not None and episode % cfg.checkpoint_every == 0:
                save()
    finally:
        bar.close()
        blas.restore_original_limits()
    if checkpoint is not None:
        save()
    return agent


__all__ = ["DDPG", "Config", "train"]
