"""PPO and its distributed form DPPO (paper §3.3, Eqs. 11-12), in NumPy.

Layout: the ``Config``; the clipped surrogate (Eq. 12) and one PPO update; the workers that
collect rollouts; then ``train``.

PPO alternates two phases.  **Collect**: each worker runs the current policy ``pi_old`` for
``rollout_steps`` steps, keeping ``log pi_old(a_t|s_t)``.  **Update**: on the union of the
workers' rollouts, advantages ``A_t`` (GAE), then ``epochs`` passes of minibatch steps on

* the clipped surrogate (Eq. 12):  ``L(theta) = E_t[min(r_t A_t, clip(r_t, 1 - eps, 1 + eps) A_t)]``,
  ``r_t = pi_theta(a_t|s_t) / pi_old(a_t|s_t)``, maximised (plus an optional entropy bonus);
* the value loss ``E_t[(R_t - V(s_t))^2]`` with ``R_t = A_t + V_old(s_t)``.

Eq. 11 (TRPO) maximises the same ratio-weighted advantage under a KL-divergence constraint;
the clip replaces the constraint by removing the incentive to move ``r_t`` outside
``[1 - eps, 1 + eps]``.  **DPPO**: the workers are processes collecting in parallel; the learner
waits for all of them, updates, and publishes the new parameters in shared memory.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np

from twolink_edu.algos.common import (
    History,
    OnPolicySettings,
    TrainingDiverged,
    box_spaces,
    budget,
    check_config,
    check_finite,
    diverged_at,
    progress_bar,
    single_blas_thread,
)
from twolink_edu.algos.onpolicy import (
    ActorCritic,
    EpisodeState,
    OnPolicyAgent,
    Rollout,
    collect,
    gae,
    policy_loss_grad,
    value_loss_grad,
)
from twolink_edu.algos.parallel import CTX, SharedArrays, WorkerPool
from twolink_edu.evaluation import EnvSpec, make_env
from twolink_edu.optim import Adam
from twolink_edu.policies import gaussian_log_prob

HISTORY_FIELDS = ("return", "length", "success", "steps", "wall_time", "worker")


@dataclass(frozen=True)
class Config(OnPolicySettings):
    """PPO / DPPO hyperparameters; defaults are the paper's shared values (§6.2) where it gives them."""

    minibatch_size: int = 16
    """Minibatch of each gradient step (the paper's BATCH_SIZE 16)."""
    rollout_steps: int = 256
    """Steps each worker collects per update (ours)."""
    epochs: int = 10
    """Passes over the collected data per update (lineage)."""
    clip_eps: float = 0.2
    """The epsilon of Eq. 12 (lineage; Schulman et al. 2017)."""
    gae_lambda: float = 0.95
    """GAE's lambda; 1.0 = Monte-Carlo advantages bootstrapped at the rollout's end (ours, Schulman et al.)."""
    entropy_beta: float = 0.0
    """Weight of an entropy bonus (lineage: none)."""
    normalize_advantages: bool = True
    """Standardise the advantages of each update (ours: common practice)."""

    def __post_init__(self) -> None:
        check_config(
            self,
            positive=("lr_actor", "lr_critic", "clip_eps", "min_std"),
            nonnegative=("entropy_beta",),
            unit=("gamma", "gae_lambda"),
            whole=("minibatch_size", "rollout_steps", "epochs", "max_episode_steps"),
            nonnegative_whole=("workers",),
            flags=("parallel", "normalize_advantages"),
        )


def clipped_surrogate(logp: np.ndarray, logp_old: np.ndarray, A: np.ndarray, eps: float) -> tuple[float, np.ndarray]:
    """Eq. 12 as a loss to minimise, ``-mean min(r A, clip(r, 1-eps, 1+eps) A)``, and its derivative in ``log pi``.

    ``d/d log pi`` of ``min(r A, clip(r) A)`` is ``r A`` where the unclipped term is the smaller one
    and 0 where the clip is active (``r > 1 + eps`` with ``A > 0``, or ``r < 1 - eps`` with ``A < 0``):
    there the objective is flat, so nothing pushes ``r`` further out.
    """
    r = np.exp(logp - logp_old)  # Eq. 12: r_t = pi_theta / pi_old
    unclipped, clipped = r * A, np.clip(r, 1.0 - eps, 1.0 + eps) * A
    objective = np.minimum(unclipped, clipped)  # Eq. 12
    active = unclipped <= clipped  # where the min takes the unclipped term, the gradient flows
    return -float(np.mean(objective)), -(r * A * active) / len(A)


class Learner:
    """The PPO update: global networks and their Adam optimisers."""

    def __init__(self, ac: ActorCritic, cfg: Config, rng: np.random.Generator) -> None:
        self.ac, self.cfg, self.rng = ac, cfg, rng
        dtype = np.dtype(cfg.dtype)
        self.opt_pi = Adam(ac.pi.size, lr=cfg.lr_actor, dtype=dtype)
        self.opt_v = Adam(ac.value.size, lr=cfg.lr_critic, dtype=dtype)
        self.grad_pi, self.grad_v = np.empty_like(ac.pi.theta), np.empty_like(ac.value.theta)
        self.updates = 0

    def advantages(self, ro: Rollout) -> tuple[np.ndarray, np.ndarray]:
        """GAE advantages and value targets ``R = A + V(s)`` of one worker's rollout."""
        v = self.ac.value.forward(ro.obs)[:, 0]
        v_next = self.ac.value.forward(ro.next_obs)[:, 0]
        A = gae(ro.rew, ro.terminated, ro.done, v, v_next, self.cfg.gamma, self.cfg.gae_lambda)
        return A, A + v

    def update(self, rollouts: list[Rollout]) -> dict[str, float]:
        """``epochs`` passes of minibatch steps on the clipped surrogate and the value loss."""
        parts = [self.advantages(ro) for ro in rollouts]
        obs = np.concatenate([ro.obs for ro in rollouts])
        act = np.concatenate([ro.act for ro in rollouts])
        logp_old = np.concatenate([ro.logp for ro in rollouts])
        A = np.concatenate([p[0] for p in parts])
        R = np.concatenate([p[1] for p in parts])
        if self.cfg.normalize_advantages and len(A) > 1:
            A = (A - A.mean()) / (A.std() + 1e-8)
        m = self.cfg.minibatch_size
        for _ in range(self.cfg.epochs):
            order = self.rng.permutation(len(A))
            for start in range(0, len(A), m):
                idx = order[start : start + m]
                mu, std = self.ac.policy.forward(obs[idx])
                loss_pi, dloss_dlogp = clipped_surrogate(
                    gaussian_log_prob(act[idx], mu, std), logp_old[idx], A[idx], self.cfg.clip_eps
                )
                g_pi = policy_loss_grad(
                    self.ac, obs[idx], act[idx], dloss_dlogp, self.cfg.entropy_beta, out=self.grad_pi
                )
                loss_v, g_v = value_loss_grad(self.ac, obs[idx], R[idx], out=self.grad_v)
                check_finite("the policy loss", loss_pi)
                check_finite("the value loss", loss_v)
                self.opt_pi.step(self.ac.pi.theta, g_pi)
                self.opt_v.step(self.ac.value.theta, g_v)
        self.updates += 1
        return {"policy_loss": loss_pi, "value_loss": loss_v}


class RolloutWorker:
    """A worker's environment and local copy of the policy."""

    def __init__(self, wid: int, env: EnvSpec, cfg: Config, seed: np.random.SeedSequence) -> None:
        self.wid, self.cfg = wid, cfg
        env = make_env(env)
        obs_dim, action_space = box_spaces(env)
        self.rng = np.random.default_rng(seed)
        self.local = ActorCritic.for_config(obs_dim, action_space, cfg, self.rng)
        self.state = EpisodeState(env, int(self.rng.integers(2**31)), cfg.max_episode_steps)

    def rollout(self, theta_pi: np.ndarray) -> Rollout:
        self.local.pi.theta[:] = theta_pi  # the current policy, pi_old
        return collect(self.state, self.local, self.cfg.rollout_steps, self.rng)


def _process(wid: int, env: EnvSpec, cfg: Config, seed, shared: SharedArrays, round_, *, messages, stop) -> None:
    """A DPPO worker process: for each new policy the learner publishes, collect a rollout and send it."""
    limits = single_blas_thread()
    worker, theta_pi = RolloutWorker(wid, env, cfg, seed), shared.arrays()["pi"]
    done_round = 0
    while not stop.is_set():
        if round_.value <= done_round:
            time.sleep(0.001)  # wait for the learner's next policy
            continue
        done_round = round_.value
        messages.put(("rollout", wid, worker.rollout(theta_pi)))
    messages.put(("stats", wid, {"pid": os.getpid(), "rollouts": done_round}))
    limits.restore_original_limits()


class PPO(OnPolicyAgent):
    """A trained PPO or DPPO agent: the actor-critic, ``act(obs)``, ``history``, ``worker_stats``."""


def train(
    env: EnvSpec,
    cfg: Config | None = None,
    seed: int = 0,
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
) -> PPO:
    """Train PPO (``parallel=False``) or DPPO (``parallel=True``, worker processes) on ``env``.

    The budget counts finished episodes (or env steps) over all workers; training stops after the
    update in which it is reached, and episodes beyond an episode budget are not recorded.
    ``parallel=False`` is deterministic by seed.
    """
    cfg = cfg or Config()
    episodes, total_steps = budget(episodes, total_steps)
    if cfg.parallel and not isinstance(env, str) and not callable(env):
        raise ValueError("DPPO needs an env id or a picklable factory, not an env instance (or parallel=False)")
    obs_dim, action_space = box_spaces(make_env(env))
    init_seed, learn_seed, *worker_seeds = np.random.SeedSequence(seed).spawn(2 + cfg.n_workers)
    dtype = np.dtype(cfg.dtype)
    ac = ActorCritic.for_config(obs_dim, action_space, cfg, np.random.default_rng(init_seed))
    learner = Learner(ac, cfg, np.random.default_rng(learn_seed))
    history = History(HISTORY_FIELDS)
    start, steps = time.perf_counter(), 0
    bar = progress_bar(episodes, progress, f"{'DPPO' if cfg.parallel else 'PPO'} ({cfg.n_workers} workers)")

    def learn(rollouts: list[Rollout]) -> bool:
        """Record the rollouts' finished episodes, update; True once the budget is reached."""
        nonlocal steps
        for wid, ro in enumerate(rollouts):
            for e in ro.episodes:
                if episodes is None or len(history) < episodes:  # the budget is exact
                    history.append(**e, worker=wid, steps=steps + e["length"], wall_time=time.perf_counter() - start)
                    bar.update(1)
            steps += len(ro.rew)
        if len(history):
            bar.set_postfix(ret=f"{history['return'][-1]:.1f}", success=f"{history['success'][-100:].mean():.0%}")
        try:
            learner.update(rollouts)
        except TrainingDiverged as err:
            raise diverged_at(err, len(history), steps) from None
        return (episodes is not None and len(history) >= episodes) or (total_steps is not None and steps >= total_steps)

    stats: list[dict] = []
    limits = single_blas_thread()
    try:
        if cfg.parallel:
            shared = SharedArrays({"pi": ac.pi.size}, dtype=dtype)
            theta_pi = shared.arrays()["pi"]
            theta_pi[:] = ac.pi.theta
            round_ = CTX.Value("i", 1)  # round 1: collect with the initial policy
            with WorkerPool(_process, [(env, cfg, s, shared, round_) for s in worker_seeds]) as pool:
                batch: dict[int, Rollout] = {}
                finished = False
                for kind, wid, payload in pool.messages():
                    if kind == "rollout" and not finished:
                        batch[wid] = payload
                        if len(batch) == pool.n:  # every worker has reported: update, publish, go on
                            finished = learn([batch[w] for w in range(pool.n)])
                            batch = {}
                            theta_pi[:] = ac.pi.theta
                            if finished:
                                pool.stop()
                            else:
                                round_.value += 1
                    elif kind == "stats":
                        stats.append({"worker": wid, **payload})
        else:
            workers = [RolloutWorker(i, env, cfg, s) for i, s in enumerate(worker_seeds)]
            finished = False
            while not finished:
                finished = learn([w.rollout(ac.pi.theta) for w in workers])
            stats = [{"worker": w.wid, "pid": os.getpid(), "rollouts": learner.updates} for w in workers]
    finally:
        bar.close()
        limits.restore_original_limits()
    return PPO(ac, cfg, history, sorted(stats, key=lambda s: s["worker"]))


__all__ = ["PPO", "Config", "clipped_surrogate", "train"]
