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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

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
)
from twolink_edu.algos.loop import (
    Budget,
    Checkpoint,
    EpisodeLog,
    Training,
    rng_state,
    run_identity,
    set_rng_state,
    single_blas_thread,
)
from twolink_edu.algos.onpolicy import (
    HISTORY_FIELDS,
    ActorCritic,
    LocalWorker,
    OnPolicyAgent,
    Rollout,
    check_parallel_env,
    gae,
    policy_loss_grad,
    value_loss_grad,
)
from twolink_edu.algos.parallel import CTX, SharedArrays, WorkerPool
from twolink_edu.algos.settings import OnPolicySettings, check_config, config_for
from twolink_edu.algos.stack import Stack
from twolink_edu.envs import EnvSpec, make_env
from twolink_edu.optim import Adam
from twolink_edu.policies import gaussian_entropy, gaussian_log_prob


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

    Shown in chapter 07.
    """
    r = np.exp(logp - logp_old)  # Eq. 12: r_t = pi_theta / pi_old
    unclipped, clipped = r * A, np.clip(r, 1.0 - eps, 1.0 + eps) * A
    objective = np.minimum(unclipped, clipped)  # Eq. 12
    active = unclipped <= clipped  # where the min takes the unclipped term, the gradient flows
    loss = -np.mean(objective, axis=-1)  # one loss per agent for a stack of them (rows)
    return (float(loss) if loss.ndim == 0 else loss), -(r * A * active) / A.shape[-1]


class Learner:
    """The PPO update: global networks and their Adam optimisers (a stack of them with a list of generators)."""

    def __init__(self, ac: ActorCritic, cfg: Config, rng: np.random.Generator | list[np.random.Generator]) -> None:
        self.ac, self.cfg = ac, cfg
        self.stack = Stack.over(rng)
        self.rngs = rng if self.stack.stacked else [rng]
        dtype, agents = np.dtype(cfg.dtype), self.stack.agents
        self.opt_pi = Adam(ac.pi.size, lr=cfg.lr_actor, dtype=dtype, agents=agents)
        self.opt_v = Adam(ac.value.size, lr=cfg.lr_critic, dtype=dtype, agents=agents)
        self.grad_pi, self.grad_v = np.empty_like(ac.pi.theta), np.empty_like(ac.value.theta)
        self.updates = 0

    def advantages(self, ro: Rollout) -> tuple[np.ndarray, np.ndarray]:
        """GAE advantages and value targets ``R = A + V(s)`` of one worker's rollout."""
        v = self.ac.value.forward(ro.obs)[..., 0]
        v_next = self.ac.value.forward(ro.next_obs)[..., 0]
        lam, gamma = self.cfg.gae_lambda, self.cfg.gamma
        if self.stack.stacked:  # one agent's rollout per row
            A = np.stack([gae(*(x[k] for x in (ro.rew, ro.terminated, ro.done, v, v_next)), gamma, lam)
                          for k in range(len(v))])  # fmt: skip
        else:
            A = gae(ro.rew, ro.terminated, ro.done, v, v_next, gamma, lam)
        return A, A + v

    def update(self, rollouts: list[Rollout]) -> dict[str, float | np.ndarray]:
        """``epochs`` passes of minibatch steps on the clipped surrogate and the value loss; returns the policy loss
        (Eq. 12's, without the entropy bonus) and the policy's entropy, each the mean over the minibatch steps.

        Shown in chapter 07.
        """
        parts = [self.advantages(ro) for ro in rollouts]
        steps = 1 if self.stack.stacked else 0  # the axis of time: rows are agents in a stack

        def union(arrays):
            return np.concatenate(arrays, axis=steps)

        obs, act, logp_old = (union([getattr(ro, k) for ro in rollouts]) for k in ("obs", "act", "logp"))
        A, R = union([p[0] for p in parts]), union([p[1] for p in parts])
        n = A.shape[-1]
        if self.cfg.normalize_advantages and n > 1:
            A = (A - A.mean(axis=-1, keepdims=True)) / (A.std(axis=-1, keepdims=True) + 1e-8)
        m = self.cfg.minibatch_size
        rows, losses = np.arange(len(self.rngs))[:, None], []  # each step's policy loss and entropy
        for _ in range(self.cfg.epochs):
            orders = [rng.permutation(n) for rng in self.rngs]  # each agent shuffles with its own generator
            for start in range(0, n, m):
                if self.stack.stacked:
                    idx = (rows, np.stack([order[start : start + m] for order in orders]))
                else:
                    idx = orders[0][start : start + m]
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
                losses.append((loss_pi, np.mean(gaussian_entropy(std), axis=-1)))
        self.updates += 1
        actor_loss, entropy = np.mean(losses, axis=0)  # one per agent for a stack
        return {"actor_loss": actor_loss, "entropy": entropy}

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """One learner's (or a stack of one's) arrays (networks, Adam statistics) and values (generator, updates)."""
        return self.stack.arrays_of_one(self._parts()), {"rng": rng_state(self.rngs[0]), "updates": self.updates}

    def _parts(self) -> list[tuple[str, np.ndarray]]:
        """The arrays a checkpoint keeps (:meth:`~twolink_edu.algos.stack.Stack.arrays_of_one`)."""
        return [("policy", self.ac.pi.theta), ("value", self.ac.value.theta),
                ("opt_pi", self.opt_pi.state), ("opt_v", self.opt_v.state)]  # fmt: skip

    def load(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Restore a single learner (or a stack of one) from :meth:`state`."""
        self.stack.load_one(self._parts(), arrays)
        set_rng_state(self.rngs[0], meta["rng"])
        self.updates = int(meta["updates"])


class RolloutWorker(LocalWorker):
    """A worker's environment and local copy of the policy (for a stack: one environment per agent)."""

    def rollout(self, theta_pi: np.ndarray) -> Rollout:
        """``rollout_steps`` steps of the current policy ``pi_old`` (chapter 07).

        Shown in chapter 07.
        """
        self.local.pi.theta[:] = theta_pi
        ro = self.collect(self.cfg.rollout_steps)
        ro.worker = self.state() if len(self.states) == 1 else None  # what a checkpoint keeps of the worker
        return ro


def _process(wid: int, env: EnvSpec, cfg: Config, seed, saved, shared: SharedArrays, round_, shape, *, messages,
             stop) -> None:  # fmt: skip
    """A DPPO worker process: for each new policy the learner publishes, collect a rollout and send it (``saved``: the
    worker as a checkpoint has it, or None)."""
    with single_blas_thread():
        worker, theta_pi = RolloutWorker(wid, env, cfg, seed), shared.arrays()["pi"].reshape(shape)
        if saved is not None:
            worker.restore(*saved)
        done_round = 0
        while not stop.is_set():
            if round_.value <= done_round:
                time.sleep(0.001)  # wait for the learner's next policy
                continue
            done_round = round_.value
            messages.put(("rollout", wid, worker.rollout(theta_pi)))
        messages.put(("stats", wid, {"pid": os.getpid(), "rollouts": done_round}))


class PPO(OnPolicyAgent):
    """A trained PPO or DPPO agent: the actor-critic, ``act(obs)``, ``history``, ``worker_stats``."""

    LEARNER, Config = "ppo", Config

    @staticmethod
    def optimiser(cfg: Config) -> type:
        """The learner's optimiser: Adam."""
        return Adam


def train(
    env: EnvSpec,
    cfg: Config | None = None,
    seed: int = 0,
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
    checkpoint: str | Path | None = None,
    log: str | Path | Callable[[dict], object] | None = None,
    agent: PPO | None = None,
) -> PPO:
    """Train PPO (``parallel=False``) or DPPO (``parallel=True``, worker processes) on ``env``.

    The budget counts finished episodes (or env steps) over all workers; training stops after the
    update in which it is reached, and episodes beyond an episode budget are not recorded.
    ``parallel=False`` is deterministic by seed.

    With ``checkpoint`` (a ``.npz`` path) the run saves the networks, Adam's statistics, the
    learner's generator, the history and each worker's generator and episode in progress
    (:class:`~twolink_edu.algos.onpolicy.EpisodeState`) after the update in which every
    ``cfg.checkpoint_every``-th episode ends, and at the end.  A run started with an existing
    checkpoint goes on from there and gives the numbers the uninterrupted run would have (PPO and
    DPPO alike).  Ctrl-C writes no checkpoint: a run stopped goes on from its last one.
    ``log`` (a CSV path, or a function of one row) receives each episode as it is recorded.

    ``agent`` (trained, or loaded with ``PPO.load``) goes on training: its networks, Adam's statistics and history;
    ``episodes`` or ``total_steps`` count what is trained more, as Stable-Baselines3's
    ``learn(reset_num_timesteps=False)`` does, and ``cfg`` None means the agent's (another is refused).  The
    generators are not part of an agent: the workers' and the learner's are drawn from ``seed`` and the episodes the
    agent has done, so 3 episodes and 3 more are not in general the 6-episode run (a checkpoint gives that).  The
    agent given is left as it was.
    """
    cfg = config_for(cfg, Config, "ppo") if agent is None else continued(agent, PPO, cfg, checkpoint)
    budget, seed = Budget(episodes, total_steps), check_seed(seed)
    if agent is not None:
        check_same_spaces(agent, *box_spaces(make_env(env)))
        budget = budget.more(len(agent.history), agent.history.steps_so_far())
    saver = None if checkpoint is None else Checkpoint(checkpoint, seed, cfg)
    log = EpisodeLog(log, run_identity("ppo", [seed], cfg))
    return _train(env, cfg, [seed], budget, progress, saver=saver, log=log, agent=agent)[0]  # a stack of one


def textbook_train(env: EnvSpec, cfg: Config, seed: int, episodes: int) -> PPO:
    """PPO's loop and nothing else: the workers collect with ``pi_old``, the learner updates (chapter 07).

    One agent, its ``cfg.n_workers`` workers in turn in this process: the numbers :func:`train`
    gives for the same seed with ``parallel=False`` and one BLAS thread; :func:`train` runs the same rounds in worker
    processes (DPPO) or for a stack of seeds, with checkpoints, progress and logs around them.

    Shown in chapter 07.
    """
    streams = np.random.SeedSequence(seed).spawn(2 + cfg.n_workers)  # the weights, the learner, each worker
    ac = ActorCritic.for_config(*box_spaces(make_env(env)), cfg, np.random.default_rng(streams[0]))
    learner = Learner(ac, cfg, np.random.default_rng(streams[1]))
    workers = [RolloutWorker(w, env, cfg, streams[2 + w]) for w in range(cfg.n_workers)]
    history, steps, start = History(HISTORY_FIELDS), 0, time.perf_counter()
    while len(history) < episodes:
        rollouts = [w.rollout(ac.pi.theta) for w in workers]  # rollout_steps each, with pi_old
        losses = learner.update(rollouts)  # Eq. 12: epochs of minibatch steps on the clipped surrogate, and the critic
        for wid, ro in enumerate(rollouts):  # the episodes they finished, up to the budget, at the step each ended
            for e, end in list(zip(ro.episodes, ro.ends(), strict=True))[: episodes - len(history)]:
                history.append(**e, **losses, worker=wid, steps=steps + end, wall_time=time.perf_counter() - start)
            steps += ro.rew.shape[-1]
    return PPO(ac, cfg, history, [])


def train_seeds(
    env: EnvSpec,
    cfg: Config | None = None,
    seeds: list[int] = (0, 1, 2, 3, 4),
    episodes: int | None = None,
    total_steps: int | None = None,
    progress: bool = False,
    log: str | Path | Callable[[dict], object] | None = None,
) -> list[PPO]:
    """Train one agent per seed as a stack (chapter 08), agent ``k`` as ``train(seed=seeds[k])``; returns them.

    The seeds' networks are stacked (each layer one batched matrix product for all of them) and
    each worker (process) collects for every seed, one environment each; the learner updates all
    seeds at once.  A seed that reaches its budget keeps its history and weights of that update;
    the stack trains on until every seed has.  Each seed's wall time is its share, the elapsed
    time over the number of seeds.
    """
    cfg, budget, seeds = config_for(cfg, Config, "ppo"), Budget(episodes, total_steps), check_seeds(seeds)
    return _train(env, cfg, seeds, budget, progress, log=EpisodeLog(log, run_identity("ppo", seeds, cfg)))


def _train(
    env: EnvSpec,
    cfg: Config,
    seeds: list[int],
    budget: Budget,
    progress: bool,
    saver: Checkpoint | None = None,
    log: EpisodeLog | None = None,
    agent: PPO | None = None,
) -> list[PPO]:
    """The PPO/DPPO loop (chapter 07) for a stack of agents (one per seed): every worker collects, the learner updates.

    :func:`textbook_train` is the same loop for one agent and serial workers, without the rest (chapter 07 prints it).
    """
    check_parallel_env(env, cfg, "DPPO")
    obs_dim, action_space = box_spaces(make_env(env))
    entropy = [[s, len(agent.history)] if agent else s for s in seeds]  # an agent going on: from its episodes too
    streams = [np.random.SeedSequence(e).spawn(2 + cfg.n_workers) for e in entropy]  # init, learner, workers
    ac = ActorCritic.for_config(obs_dim, action_space, cfg, [np.random.default_rng(s[0]) for s in streams])
    learner = Learner(ac, cfg, [np.random.default_rng(s[1]) for s in streams])
    worker_seeds = [[s[2 + w] for s in streams] for w in range(cfg.n_workers)]  # each worker: a seed per agent
    histories = [History(HISTORY_FIELDS) for _ in seeds]
    saved = saver.read() if saver else None
    steps, wall_before, kept, pending = _resume(learner, histories[0], saved, cfg.n_workers)
    if agent is not None:
        steps, wall_before = _go_on(learner, histories[0], agent)
    done: dict[int, PPO] = {}  # seed position -> the agent as it was when its budget was reached
    name = f"{'DPPO' if cfg.parallel else 'PPO'} ({cfg.n_workers} workers{f', {len(seeds)} seeds' * (len(seeds) > 1)})"

    with Training(name, budget.bar_total(len(seeds)), progress, len(histories[0]), wall_before, log) as run:
        pending = _take_pending(pending, histories[0], budget, run, seeds[0])
        if saved and budget.reached(len(histories[0]), steps):  # resumed at its budget: nothing more to train
            done[0] = _agent(learner, 0, histories[0])

        def learn(rollouts: list[Rollout]) -> bool:
            """Update, record the rollouts' finished episodes with its losses; True once every seed's budget is done."""
            nonlocal steps, pending
            first_before = len(histories[0])
            recording = [k not in done for k in range(len(seeds))]
            try:
                losses = learner.update(rollouts)  # Eq. 12, epochs of minibatch steps
            except TrainingDiverged as err:
                raise diverged_at(err, min(len(h) for h in histories), steps) from None
            steps, pending = _record(rollouts, histories, recording, steps, budget, run, seeds, losses)
            for k, history in enumerate(histories):
                if k not in done and budget.reached(len(history), steps):
                    done[k] = _agent(learner, k, history)
            if saver:
                kept[:] = [ro.worker for ro in rollouts]
                if not done and saver.due(first_before, len(histories[0])):
                    saver.write(*_snapshot(learner, histories[0], steps, kept, pending))
            return len(done) == len(seeds)

        run_workers = _run_in_processes if cfg.parallel else _run_in_turn
        stats = [] if done else run_workers(env, cfg, worker_seeds, kept, ac, learn)
    if saver:
        saver.write(*_snapshot(learner, histories[0], steps, kept, pending))
    for agent in done.values():
        agent.worker_stats = sorted(stats, key=lambda s: s["worker"])
    return [done[k] for k in range(len(seeds))]


def _agent(learner: Learner, k: int, history: History) -> PPO:
    """Agent ``k`` of the learner's stack as it is now: its networks, its optimisers' statistics, its history."""
    optimiser_state = {"opt_pi": learner.opt_pi.state[k].copy(), "opt_v": learner.opt_v.state[k].copy()}
    return PPO(learner.ac.select(k), learner.cfg, history, [], optimiser_state)


def _go_on(learner: Learner, history: History, agent: PPO) -> tuple[int, float]:
    """An agent trained before, into the learner (a stack of one) and its history: its networks, optimiser statistics
    and episodes; the env steps and the wall time done."""
    learner.stack.load_one(learner._parts(), {**agent.weights(), **agent.optimiser_state})
    history.load(agent.history.state())
    return history.steps_so_far(), history.wall_time_so_far()


def _run_in_turn(env: EnvSpec, cfg: Config, worker_seeds: list, kept: list, ac: ActorCritic, learn) -> list[dict]:
    """PPO's workers in this process (each as ``kept`` has it, if not None): they collect in turn, ``learn`` updates."""
    workers = [RolloutWorker(i, env, cfg, s) for i, s in enumerate(worker_seeds)]
    for w, state in zip(workers, kept, strict=True):
        if state is not None:
            w.restore(*state)
    rounds = 1
    while not learn([w.rollout(ac.pi.theta) for w in workers]):  # collect with pi_old, update
        rounds += 1
    return [{"worker": w.wid, "pid": os.getpid(), "rollouts": rounds} for w in workers]


def _record(rollouts: list[Rollout], histories: list[History], recording: list[bool], steps: int, budget: Budget,
            run: Training, seeds: list[int], losses: dict[str, np.ndarray]) -> tuple[int, list[dict]]:  # fmt: skip
    """Each seed's episodes finished in this round into its history, with the round's update's ``losses`` (one per
    seed), while it is ``recording`` and its budget takes them; returns the env steps after the round, and the first
    seed's episodes its budget did not take (a checkpoint keeps them for a run that goes on).  Wall time: each seed's
    share of the time (a stack's seeds share it).
    """
    wall, left = run.share(len(seeds)), []
    for k, history in enumerate(histories):
        before, recorded = steps, len(history)  # the steps of the workers before this one count too
        for wid, ro in enumerate(rollouts):
            for e, end in zip(ro.episodes[k], ro.ends(k), strict=True):  # each at the env step where it ended
                row = {**e, "worker": wid, "steps": before + end, "wall_time": wall}
                row |= {name: float(value[k]) for name, value in losses.items()}
                if recording[k] and budget.takes(len(history)):
                    history.append(**row)
                elif recording[k] and k == 0:
                    left.append(row)
            before += ro.rew.shape[-1]
        run.recorded(len(history) - recorded, [history], [seeds[k]])
    return before, left


def _take_pending(pending: list[dict], history: History, budget: Budget, run: Training, seed: int) -> list[dict]:
    """Record the episodes a checkpoint kept beyond its run's budget (as the uninterrupted run recorded them, in the
    round that ended them), as far as this budget takes them; those it does not take."""
    taken = 0
    while taken < len(pending) and budget.takes(len(history)):
        history.append(**pending[taken])
        taken += 1
    run.recorded(taken, [history], [seed])
    return pending[taken:]


def _run_in_processes(env: EnvSpec, cfg: Config, worker_seeds: list, kept: list, ac: ActorCritic, learn) -> list[dict]:
    """DPPO's workers as processes (each as ``kept`` has it, if not None): each round they collect with the published
    policy, ``learn`` updates."""
    shared = SharedArrays({"pi": int(np.prod(ac.pi.theta.shape))}, dtype=np.dtype(cfg.dtype))
    theta_pi = shared.arrays()["pi"].reshape(ac.pi.theta.shape)
    theta_pi[:] = ac.pi.theta
    round_ = CTX.Value("i", 1)  # round 1: collect with the initial policy
    shape = ac.pi.theta.shape
    args = [(env, cfg, s, state, shared, round_, shape) for s, state in zip(worker_seeds, kept, strict=True)]
    stats, batch, finished = [], {}, False
    with WorkerPool(_process, args) as pool:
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
    return stats


def _snapshot(learner: Learner, history: History, steps: int, workers: list,
              pending: list[dict]) -> tuple[dict[str, np.ndarray], dict]:  # fmt: skip
    """A checkpoint after a round: the learner, the history, the steps, each worker (:meth:`LocalWorker.state`) and
    the episodes of the round beyond the budget (``pending``: a run that goes on records them)."""
    arrays, meta = learner.state()
    local = {k: v for w_arrays, _ in workers for k, v in w_arrays.items()}
    run = {"learner": meta, "steps": steps, "workers": [w_meta for _, w_meta in workers], "pending": pending}
    return {**arrays, **local, **history.state()}, run


def _resume(learner: Learner, history: History, saved, workers: int) -> tuple[int, float, list, list[dict]]:
    """Load a checkpoint (if there is one) into a learner (a stack of one) and its history; the env steps and the
    wall time done, each worker as :meth:`LocalWorker.state` gave it (None: a new one) and the episodes kept beyond
    the budget."""
    if saved is None:
        return 0, 0.0, [None] * workers, []
    arrays, run = saved
    if "workers" not in run:
        raise ValueError("the checkpoint keeps no workers (an older version's): give another checkpoint path to start")
    learner.load(arrays, run["learner"])
    history.load(arrays)
    kept = [({f"worker{w}_actions": arrays[f"worker{w}_actions"]}, run["workers"][w]) for w in range(workers)]
    return int(run["steps"]), history.wall_time_so_far(), kept, list(run.get("pending", []))


Agent = PPO
"""What ``train`` returns (every learner module has ``Config``, ``Agent`` and ``train``)."""

__all__ = ["PPO", "Agent", "Config", "clipped_surrogate", "train", "train_seeds"]
