"""A3C (paper §3.2, Eqs. 7-10): asynchronous advantage actor-critic with worker processes, in NumPy.

Layout: the ``Config``; the worker -- pull the global parameters, run ``n`` steps, push
gradients; then ``train``, which runs the workers in parallel processes or, for tests and
teaching, interleaved in one process.

One worker step, on its own environment with its local copy ``theta', omega'`` of the global
parameters ``theta`` (policy) and ``omega`` (value):

* n-step targets (Eq. 7):   ``R_t = r_t + gamma r_{t+1} + ... + gamma^n V(s_{t+n})``, advantage ``A_t = R_t - V(s_t)``
* policy gradient (Eqs. 8-9): ``d theta = sum_t grad log pi(a_t|s_t) A_t + beta grad H(pi(.|s_t))``
* value gradient (Eq. 10):  ``d omega = sum_t grad (R_t - V(s_t))^2``
* push: an optimiser step on the *global* parameters with the local gradients (the optimiser's
  statistics are global and shared too), then pull the new global parameters.

The global parameters and optimiser statistics live in shared memory.  The A3C paper updates
them without locks; we hold a lock for the push (one optimiser step, ~0.1 ms): two Adam steps
interleaved element by element can combine one worker's momentum with a variance that does
not yet hold its gradient, a step of ``m / eps`` -- observed here as NaN within a few hundred
updates.  Pulls and everything else run without it.  The paper's "threads" are processes:
Python threads would take turns on one core.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from dataclasses import dataclass
from typing import Any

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
    collect,
    n_step_returns,
    policy_loss_grad,
    value_loss_grad,
)
from twolink_edu.algos.parallel import CTX, SharedArrays, WorkerPool
from twolink_edu.evaluation import EnvSpec, make_env
from twolink_edu.optim import OPTIMIZERS

HISTORY_FIELDS = ("return", "length", "success", "steps", "wall_time", "worker")


@dataclass(frozen=True)
class Config(OnPolicySettings):
    """A3C hyperparameters; defaults are the paper's shared values (§6.2) where it gives them."""

    n_steps: int = 5
    """Steps per worker update, the n of Eq. 7 (lineage)."""
    entropy_beta: float = 0.01
    """Weight c of the entropy bonus, Eqs. 8-9 (lineage)."""
    optimizer: str = "adam"
    """"adam" (the paper's optimiser) or "rmsprop" (the lineage's for A3C)."""

    def __post_init__(self) -> None:
        check_config(
            self,
            positive=("lr_actor", "lr_critic", "min_std"),
            nonnegative=("entropy_beta",),
            unit=("gamma",),
            whole=("n_steps", "max_episode_steps"),
            nonnegative_whole=("workers",),
            flags=("parallel",),
        )
        if self.optimizer not in OPTIMIZERS or self.optimizer == "sgd":
            raise ValueError(f"Config.optimizer must be 'adam' or 'rmsprop', got {self.optimizer!r}")


def shared_sizes(ac: ActorCritic, cfg: Config) -> dict[str, int]:
    opt = OPTIMIZERS[cfg.optimizer]
    return {
        "pi": ac.pi.size,
        "v": ac.value.size,
        "opt_pi": opt.state_size(ac.pi.size),
        "opt_v": opt.state_size(ac.value.size),
    }


class Worker:
    """One A3C worker: its environment, its local networks, and the global ones it updates."""

    def __init__(
        self,
        wid: int,
        env: EnvSpec,
        cfg: Config,
        seed: np.random.SeedSequence,
        arrays: dict[str, np.ndarray],
        lock: Any = None,
    ) -> None:
        self.wid, self.cfg = wid, cfg
        self.lock = lock if lock is not None else contextlib.nullcontext()  # held while pushing
        env = make_env(env)
        obs_dim, action_space = box_spaces(env)
        self.rng = np.random.default_rng(seed)
        self.local = ActorCritic.for_config(
            obs_dim, action_space, cfg, self.rng
        )  # weights are overwritten by the first pull
        self.global_pi, self.global_v = arrays["pi"], arrays["v"]
        opt, dtype = OPTIMIZERS[cfg.optimizer], np.dtype(cfg.dtype)
        self.opt_pi = opt(self.local.pi.size, lr=cfg.lr_actor, state=arrays["opt_pi"], dtype=dtype)
        self.opt_v = opt(self.local.value.size, lr=cfg.lr_critic, state=arrays["opt_v"], dtype=dtype)
        self.state = EpisodeState(env, int(self.rng.integers(2**31)), cfg.max_episode_steps)
        self.grad_pi, self.grad_v = np.empty_like(self.local.pi.theta), np.empty_like(self.local.value.theta)
        self.updates = 0

    def work(self) -> list[dict]:
        """Pull, run up to ``n_steps`` (or to the end of the episode), push; returns finished episodes."""
        self.local.pi.theta[:] = self.global_pi  # pull
        self.local.value.theta[:] = self.global_v
        ro = collect(self.state, self.local, self.cfg.n_steps, self.rng, stop_at_episode_end=True)
        v = self.local.value.forward(ro.obs)[:, 0]
        v_next = self.local.value.forward(ro.next_obs)[:, 0]
        R = n_step_returns(ro.rew, ro.terminated, ro.done, v_next, self.cfg.gamma)  # Eq. 7
        advantage = R - v  # Eq. 7
        n = len(R)
        g_pi = policy_loss_grad(
            self.local, ro.obs, ro.act, -advantage / n, self.cfg.entropy_beta, out=self.grad_pi
        )  # Eqs. 8-9
        loss_v, g_v = value_loss_grad(self.local, ro.obs, R, out=self.grad_v)  # Eq. 10
        check_finite("the value loss", loss_v)
        check_finite("the policy gradient", g_pi)
        with self.lock:  # push into the global parameters
            self.opt_pi.step(self.global_pi, g_pi)
            self.opt_v.step(self.global_v, g_v)
        self.updates += 1
        return [{**e, "worker": self.wid} for e in ro.episodes]


def _process(wid: int, env: EnvSpec, cfg: Config, seed, shared: SharedArrays, lock, ready, *, messages, stop) -> None:
    """A worker process: wait until every worker is built (``ready``), then work until told to stop.

    The common start keeps a worker that is slow to start (spawn, imports, a busy machine) from
    finding the episode budget already spent by the others.
    """
    limits = single_blas_thread()
    try:
        worker = Worker(wid, env, cfg, seed, shared.arrays(), lock)
    except BaseException:
        ready.abort()  # the others stop waiting; the pool reports this worker's error
        raise
    try:
        ready.wait()
    except threading.BrokenBarrierError:
        return
    while not stop.is_set():
        for episode in worker.work():
            messages.put(("episode", wid, episode))
    messages.put(("stats", wid, {"pid": os.getpid(), "updates": worker.updates}))
    limits.restore_original_limits()


class A3C(OnPolicyAgent):
    """A trained A3C agent: the global actor-critic, ``act(obs)``, ``history``, ``worker_stats``."""


def train(
    env: EnvSpec,
    cfg: Config | None = None,
    seed: int = 0,
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
) -> A3C:
    """Train A3C on ``env`` for ``episodes`` (counted over all workers) or ``total_steps``.

    With ``cfg.parallel`` the workers are processes (``env`` must then be an id or a picklable
    factory) and the run is not repeatable step for step; with ``parallel=False`` they take
    turns in this process and the same seed gives the same numbers.  Episodes that finish
    after the budget is reached (while the workers stop) are not recorded.
    """
    cfg = cfg or Config()
    episodes, total_steps = budget(episodes, total_steps)
    if cfg.parallel and not isinstance(env, str) and not callable(env):
        raise ValueError("parallel A3C needs an env id or a picklable factory, not an env instance (or parallel=False)")
    probe_env = make_env(env)
    obs_dim, action_space = box_spaces(probe_env)
    init_seed, *worker_seeds = np.random.SeedSequence(seed).spawn(1 + cfg.n_workers)
    ac = ActorCritic.for_config(obs_dim, action_space, cfg, np.random.default_rng(init_seed))
    history = History(HISTORY_FIELDS)
    shared = SharedArrays(shared_sizes(ac, cfg), dtype=np.dtype(cfg.dtype)) if cfg.parallel else None
    arrays = (
        shared.arrays()
        if shared
        else {k: np.zeros(n, dtype=np.dtype(cfg.dtype)) for k, n in shared_sizes(ac, cfg).items()}
    )
    arrays["pi"][:], arrays["v"][:] = ac.pi.theta, ac.value.theta
    start, steps = time.perf_counter(), 0
    bar = progress_bar(episodes, progress, f"A3C ({cfg.n_workers} workers)")

    def record(e: dict) -> bool:
        """Record one finished episode; True once the budget is reached."""
        nonlocal steps
        steps += e["length"]
        history.append(**e, steps=steps, wall_time=time.perf_counter() - start)
        bar.update(1)
        bar.set_postfix(ret=f"{e['return']:.1f}", success=f"{history['success'][-100:].mean():.0%}")
        return (episodes is not None and len(history) >= episodes) or (total_steps is not None and steps >= total_steps)

    stats: list[dict] = []
    limits = single_blas_thread()
    try:
        if cfg.parallel:
            lock, ready = CTX.Lock(), CTX.Barrier(cfg.n_workers)
            with WorkerPool(_process, [(env, cfg, s, shared, lock, ready) for s in worker_seeds]) as pool:
                done = False
                for kind, wid, payload in pool.messages():
                    if kind == "episode" and not done:
                        done = record(payload)
                        if done:
                            pool.stop()
                    elif kind == "stats":
                        stats.append({"worker": wid, **payload})
        else:
            workers = [Worker(i, env if i else probe_env, cfg, s, arrays) for i, s in enumerate(worker_seeds)]
            done = False
            while not done:
                for w in workers:
                    try:
                        finished = w.work()
                    except TrainingDiverged as err:
                        raise diverged_at(err, len(history), w.state.length) from None
                    for e in finished:
                        if not done:  # the budget is exact
                            done = record(e)
                    if done:
                        break
            stats = [{"worker": w.wid, "pid": os.getpid(), "updates": w.updates} for w in workers]
    finally:
        bar.close()
        limits.restore_original_limits()
    ac.pi.theta[:], ac.value.theta[:] = arrays["pi"], arrays["v"]
    return A3C(ac, cfg, history, sorted(stats, key=lambda s: s["worker"]))


__all__ = ["A3C", "Config", "Worker", "train"]
