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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from twolink_edu.algos.common import (
    History,
    TrainingDiverged,
    box_spaces,
    check_finite,
    check_same_spaces,
    check_seed,
    continued,
    diverged_at,
)
from twolink_edu.algos.loop import Budget, Checkpoint, EpisodeLog, Training, run_identity, single_blas_thread
from twolink_edu.algos.onpolicy import (
    HISTORY_FIELDS,
    ActorCritic,
    LocalWorker,
    OnPolicyAgent,
    check_parallel_env,
    n_step_returns,
    policy_loss_grad,
    value_loss_grad,
)
from twolink_edu.algos.parallel import CTX, SharedArrays, WorkerPool
from twolink_edu.algos.settings import OnPolicySettings, check_config, config_for
from twolink_edu.algos.stack import Stack
from twolink_edu.envs import EnvSpec, make_env
from twolink_edu.optim import OPTIMIZERS
from twolink_edu.policies import gaussian_entropy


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


class Worker(LocalWorker):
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
        super().__init__(wid, env, cfg, seed)  # the local weights are overwritten by the first pull
        self.lock = lock if lock is not None else contextlib.nullcontext()  # held while pushing
        self.global_pi, self.global_v = arrays["pi"], arrays["v"]
        opt, dtype = OPTIMIZERS[cfg.optimizer], np.dtype(cfg.dtype)
        self.opt_pi = opt(self.local.pi.size, lr=cfg.lr_actor, state=arrays["opt_pi"], dtype=dtype)
        self.opt_v = opt(self.local.value.size, lr=cfg.lr_critic, state=arrays["opt_v"], dtype=dtype)
        self.grad_pi, self.grad_v = np.empty_like(self.local.pi.theta), np.empty_like(self.local.value.theta)
        self.updates = 0

    def work(self) -> list[dict]:
        """Pull, run up to ``n_steps`` (or to the end of the episode), push; returns finished episodes (chapter 06),
        each with this update's policy loss and mean entropy.

        Shown in chapter 06.
        """
        self.local.pi.theta[:] = self.global_pi  # pull
        self.local.value.theta[:] = self.global_v
        ro = self.collect(self.cfg.n_steps, stop_at_episode_end=True)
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
        loss_pi = -np.mean(advantage * ro.logp)  # the policy-gradient loss whose gradient Eqs. 8-9 take
        entropy = np.mean(gaussian_entropy(self.local.policy.forward(ro.obs)[1]))
        return [{**e, "worker": self.wid, "actor_loss": loss_pi, "entropy": entropy} for e in ro.episodes]


def _process(wid: int, env: EnvSpec, cfg: Config, seed, shared: SharedArrays, lock, ready, *, messages, stop) -> None:
    """A worker process: wait until every worker is built (``ready``), then work until told to stop.

    The common start keeps a worker that is slow to start (spawn, imports, a busy machine) from
    finding the episode budget already spent by the others.
    """
    with single_blas_thread():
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


class A3C(OnPolicyAgent):
    """A trained A3C agent: the global actor-critic, ``act(obs)``, ``history``, ``worker_stats``."""

    LEARNER, Config = "a3c", Config

    @staticmethod
    def optimiser(cfg: Config) -> type:
        """The optimiser the config names (Adam or RMSProp), whose statistics the workers share."""
        return OPTIMIZERS[cfg.optimizer]


def train(
    env: EnvSpec,
    cfg: Config | None = None,
    seed: int = 0,
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
    checkpoint: str | Path | None = None,
    log: str | Path | Callable[[dict], object] | None = None,
    agent: A3C | None = None,
) -> A3C:
    """Train A3C on ``env`` for ``episodes`` (counted over all workers) or ``total_steps``.

    With ``cfg.parallel`` the workers are processes (``env`` an id or a picklable factory) and the run is not
    repeatable step for step; with ``parallel=False`` they take turns in this process and the same seed gives the
    same numbers.  Episodes that finish after the budget is reached (while the workers stop) are not recorded.

    With ``checkpoint`` (a ``.npz`` path) the run saves itself every ``cfg.checkpoint_every`` episodes and at the end
    (Ctrl-C writes none), and a run started with an existing checkpoint goes on from it: with ``parallel=False`` as
    the uninterrupted run would (the workers' generators and episodes in progress are saved,
    :class:`~twolink_edu.algos.onpolicy.EpisodeState`); a parallel run's workers start new episodes.  ``log`` (a CSV
    path, or a function of one row) receives each episode as it ends.  :func:`textbook_train`: the loop alone.
    ``agent`` goes on training (see :func:`twolink_edu.algos.ppo.train`; here its workers' generators are drawn from
    ``seed`` and the agent's episodes).
    """
    cfg = config_for(cfg, Config, "a3c") if agent is None else continued(agent, A3C, cfg, checkpoint)
    budget, seed = Budget(episodes, total_steps), check_seed(seed)
    check_parallel_env(env, cfg, "parallel A3C")
    saver = None if checkpoint is None else Checkpoint(checkpoint, seed, cfg)
    probe_env, ac, arrays, shared, history, saved, steps, wall, worker_seeds = _begin(env, cfg, seed, saver, agent)
    budget = budget if agent is None else budget.more(len(history), steps)
    lock = CTX.Lock() if cfg.parallel else contextlib.nullcontext()
    done, workers, turn = budget.reached(len(history), steps), [], 0
    with Training(f"A3C ({cfg.n_workers} workers)", budget.bar_total(), progress, len(history), wall,
                  EpisodeLog(log, run_identity("a3c", [seed], cfg))) as run:  # fmt: skip

        def record(e: dict) -> bool:
            """Record one finished episode (checkpoint if one is due); True once the budget is reached."""
            nonlocal steps, done, turn
            if done:
                return True  # the budget is exact: episodes that end while the workers stop are dropped
            steps, turn = steps + e["length"], (e["worker"] + 1) % cfg.n_workers  # the worker that works next
            history.append(**e, steps=steps, wall_time=run.share())
            run.recorded(1, [history], [seed])
            done = budget.reached(len(history), steps)
            if saver and not done and saver.due(len(history) - 1, len(history)):
                saver.write(*_snapshot(arrays, lock, history, steps, workers, turn))
            return done

        if cfg.parallel:
            stats = _run_in_processes(env, cfg, worker_seeds, shared, lock, record)
        else:
            workers = [Worker(i, env if i else probe_env, cfg, s, arrays) for i, s in enumerate(worker_seeds)]
            turn = _resume_workers(workers, saved)
            stats = _run_in_turn(workers, history, record, done, turn)
    if saver:
        saver.write(*_snapshot(arrays, lock, history, steps, workers, turn))
    ac.pi.theta[:], ac.value.theta[:] = arrays["pi"], arrays["v"]
    optimiser_state = {k: arrays[k].copy() for k in ("opt_pi", "opt_v")}
    return A3C(ac, cfg, history, sorted(stats, key=lambda s: s["worker"]), optimiser_state)


def _begin(env: EnvSpec, cfg: Config, seed: int, saver: Checkpoint | None, agent: A3C | None) -> tuple:
    """What a run starts from: an env, the global networks and the arrays the workers share, the history, the
    checkpoint read (or the agent that goes on, as if it were one), the env steps and the wall time done, and each
    worker's seed."""
    probe_env = make_env(env)
    init_seed, *worker_seeds = np.random.SeedSequence(seed).spawn(1 + cfg.n_workers)
    ac, arrays, shared = global_networks(probe_env, cfg, init_seed, processes=cfg.parallel)
    history, saved = History(HISTORY_FIELDS), saver.read() if saver else None
    if agent is not None:
        check_same_spaces(agent, *box_spaces(probe_env))
        weights = {"pi": agent.ac.pi.theta, "v": agent.ac.value.theta, **agent.optimiser_state}
        saved = {**weights, **agent.history.state()}, {"steps": agent.history.steps_so_far()}
    steps, wall_before = _resume(arrays, history, saved)
    if saved and (cfg.parallel or agent is not None):  # new episodes, from generators drawn from the seed and episodes
        worker_seeds = np.random.SeedSequence([seed, len(history)]).spawn(cfg.n_workers)
    return probe_env, ac, arrays, shared, history, saved, steps, wall_before, worker_seeds


def textbook_train(env: EnvSpec, cfg: Config, seed: int, episodes: int) -> A3C:
    """A3C's loop and nothing else: each worker in turn pulls the global parameters, takes ``n_steps`` steps (fewer
    if its episode ends) and pushes its gradients (chapter 06).

    The workers take turns in this process: the numbers :func:`train` gives for the same seed with
    ``parallel=False`` and one BLAS thread; :func:`train` runs them as processes, each on its own (asynchronous), with
    checkpoints, progress and logs around them.

    Shown in chapter 06.
    """
    first = make_env(env)
    init_seed, *worker_seeds = np.random.SeedSequence(seed).spawn(1 + cfg.n_workers)
    ac, shared, _ = global_networks(first, cfg, init_seed, processes=False)  # global theta, optimiser statistics
    workers = [Worker(i, env if i else first, cfg, s, shared) for i, s in enumerate(worker_seeds)]
    history, steps, start = History(HISTORY_FIELDS), 0, time.perf_counter()
    while len(history) < episodes:
        for w in workers:
            for e in w.work():  # pull, n steps, push (Eqs. 7-10, in Worker.work); the episodes that ended
                if len(history) < episodes:
                    steps += e["length"]
                    history.append(**e, steps=steps, wall_time=time.perf_counter() - start)
            if len(history) == episodes:
                break
    ac.pi.theta[:], ac.value.theta[:] = shared["pi"], shared["v"]
    return A3C(ac, cfg, history, [])


def global_networks(
    env: gym.Env, cfg: Config, init_seed: np.random.SeedSequence, processes: bool
) -> tuple[ActorCritic, dict[str, np.ndarray], SharedArrays | None]:
    """The global actor-critic drawn from ``init_seed``, and the arrays its workers share: its parameters and the
    optimiser's statistics (in shared memory, also returned, if the workers are ``processes``)."""
    ac = ActorCritic.for_config(*box_spaces(env), cfg, np.random.default_rng(init_seed))
    sizes, dtype = shared_sizes(ac, cfg), np.dtype(cfg.dtype)
    shared = SharedArrays(sizes, dtype=dtype) if processes else None
    arrays = shared.arrays() if shared else {k: np.zeros(n, dtype=dtype) for k, n in sizes.items()}
    arrays["pi"][:], arrays["v"][:] = ac.pi.theta, ac.value.theta
    return ac, arrays, shared


def _run_in_turn(workers: list[Worker], history: History, record, done: bool, turn: int = 0) -> list[dict]:
    """The workers take turns in this process, one update each, from worker ``turn`` on, until ``record`` says the
    budget is reached."""
    while not done:
        for w in workers[turn:]:
            try:
                finished = w.work()  # pull, n steps, push (Eqs. 7-10)
            except TrainingDiverged as err:
                raise diverged_at(err, len(history), w.states[0].length) from None
            if any([record(e) for e in finished]):
                done = True
                break
        turn = 0
    return [{"worker": w.wid, "pid": os.getpid(), "updates": w.updates} for w in workers]


def _snapshot(arrays: dict[str, np.ndarray], lock, history: History, steps: int, workers: list[Worker],
              turn: int) -> tuple[dict, dict]:  # fmt: skip
    """A checkpoint's arrays and values: the global arrays (as no push is half-way), the history, the steps; the
    workers taking turns in this process (their generators, their episodes in progress) and whose turn is next."""
    with lock:
        copies = {k: v.copy() for k, v in arrays.items()}
    kept = [w.state() for w in workers]
    local = {k: v for w_arrays, _ in kept for k, v in w_arrays.items()}
    workers_meta = [{**meta, "updates": w.updates} for w, (_, meta) in zip(workers, kept, strict=True)]
    return {**copies, **local, **history.state()}, {"steps": steps, "workers": workers_meta, "turn": turn}


def _resume_workers(workers: list[Worker], saved) -> int:
    """The workers as a checkpoint has them (if it has: not a parallel run's); whose turn it is."""
    if not saved or not saved[1].get("workers"):
        return 0
    arrays, run = saved
    for w, meta in zip(workers, run["workers"], strict=True):
        w.restore(arrays, meta)
        w.updates = int(meta["updates"])
    return int(run["turn"])


def _run_in_processes(env: EnvSpec, cfg: Config, worker_seeds: list, shared: SharedArrays, lock, record) -> list[dict]:
    """The workers as processes, each pulling, working and pushing on its own; ``record`` takes their episodes."""
    ready, stats, done = CTX.Barrier(cfg.n_workers), [], False
    with WorkerPool(_process, [(env, cfg, s, shared, lock, ready) for s in worker_seeds]) as pool:
        for kind, wid, payload in pool.messages():
            if kind == "episode" and not done:
                done = record(payload)
                if done:
                    pool.stop()
            elif kind == "stats":
                stats.append({"worker": wid, **payload})
    return stats


def _resume(arrays: dict[str, np.ndarray], history: History, saved) -> tuple[int, float]:
    """Load a checkpoint's (if there is one) global arrays and history; the env steps and the wall time done."""
    if saved is None:
        return 0, 0.0
    saved, run = saved
    Stack(0).load_one(arrays.items(), saved)  # the global arrays of one agent, each checked
    history.load(saved)
    return int(run["steps"]), history.wall_time_so_far()


Agent = A3C
"""What ``train`` returns (every learner module has ``Config``, ``Agent`` and ``train``)."""

__all__ = ["A3C", "Agent", "Config", "Worker", "train"]
