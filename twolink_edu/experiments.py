"""The paper's experiments (chapters 08-10): what each figure trains, training them, and their stored runs.

* :data:`EXPERIMENTS` -- Fig. 6 (DDPG, A3C, DPPO with the paper's shared values) and Fig. 7
  (DDPG with action noise and with parameter noise, the Fig. 7 networks).
* :func:`run` / :func:`run_seeds` -- train one curve for one or several seeds, evaluate each
  final policy on the evaluation set, and store each run (see :mod:`twolink_edu.runs`).  A run
  of one seed keeps a checkpoint while it trains, so an interrupted run resumes where it stopped.
* :func:`reproduce` -- every pending run of some figures, on this machine's cores or on Ray.
* :func:`load` / :func:`stored_runs` -- read stored runs back (the committed ones by default).

The committed full-scale runs ship inside the package (:data:`RESULTS_DIR`, read-only); new
runs go to a folder the caller names.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twolink_edu import runs
from twolink_edu.algos import a3c, ddpg, ppo, registry
from twolink_edu.envs import REACH_3D_ID, REACH_ID, REACH_PHYSICS_ID, REACH_SOUND_ID, env_spec
from twolink_edu.evaluation import evaluate
from twolink_edu.files import atomic_write, locked
from twolink_edu.runs import (
    RESULTS_DIR,
    SCHEMA,
    DamagedRun,
    StoredRun,
    git_commit,
    git_dirty,
    load,
    provenance,
    run_name,
    set_aside,
    write,
)

ENV_ID = REACH_ID
"""The environment of every experiment: the paper's kinematic arm."""
__all__ = ["ENV_ID", "EXPERIMENTS", "Curve", "complete", "reproduce", "run", "run_seeds", "stored_runs", "SHIPPED"]
"""A run's files, loading and provenance are :mod:`twolink_edu.runs`' (imported from there, not from here)."""


@dataclass(frozen=True)
class Curve:
    """One curve of a figure: a learner module, its config, and roughly how long one seed trains."""

    learner: Any
    cfg: Any
    minutes: float = 1.0
    """Rough minutes one seed of 2000 episodes trains, relative to the others: the longest tasks start first."""
    env: str = REACH_ID
    """The environment it trains and is evaluated on (an id)."""
    env_kwargs: dict = field(default_factory=dict)
    """JSON-able keyword arguments of that environment (``{"task": {...}}``: see :func:`~twolink_edu.envs.env_spec`)."""

    @property
    def env_record(self) -> dict:
        """The environment as a stored run records it."""
        return {"id": self.env, "kwargs": dict(self.env_kwargs)}


EXPERIMENTS: dict[str, dict[str, Curve]] = {
    "fig6": {
        "DDPG": Curve(ddpg, ddpg.Config(), minutes=2),
        "A3C": Curve(a3c, a3c.Config(workers=2), minutes=1),
        "DPPO": Curve(ppo, ppo.Config(workers=2), minutes=4),
    },
    "fig7": {
        "action noise": Curve(ddpg, ddpg.Config.fig7(), minutes=6),
        "parameter noise": Curve(ddpg, ddpg.Config.fig7(noise="param"), minutes=12),
    },
}
EXPERIMENTS["ablation"] = {
    "Baselines settings": Curve(
        ddpg, ddpg.Config.fig7(noise="param", param_delta=0.2, param_sigma_init=0.2, param_adapt_starts=128), minutes=12
    ),
    "fixed delta 0.1": Curve(ddpg, ddpg.Config.fig7(noise="param", param_delta=0.1), minutes=12),
    "no LayerNorm": Curve(ddpg, ddpg.Config.fig7(noise="param", layer_norm=False), minutes=11),
    "Fig6-sized networks": Curve(ddpg, ddpg.Config(noise="param"), minutes=3),
}
"""Each figure's curves.  A3C and DPPO use two workers (this machine's cores, the paper's one per core).

``ablation``: parameter noise (Fig. 7) with one choice changed each: OpenAI Baselines' settings
(``adaptive-param_0.2``: a fixed delta = 0.2, initial sigma 0.2, adapting once the replay holds a
batch of 128), a fixed delta of 0.1 (the floor of the paper's schedule), no LayerNorm, and the
Fig. 6 DDPG networks with parameter noise in place of action noise.
"""
EXPERIMENTS["sound"] = {
    name: Curve(spec.learner, spec.cfg, spec.minutes, env=REACH_SOUND_ID)
    for name, spec in (*EXPERIMENTS["fig6"].items(), *EXPERIMENTS["fig7"].items())
}
"""The five curves of Figs. 6 and 7 on ``ReachSound-v0``, the reward without the loophole (chapter 10)."""
for _figure in ("fig6", "fig7"):
    EXPERIMENTS[f"{_figure}_3d"] = {
        name: Curve(spec.learner, spec.cfg, spec.minutes, env=REACH_3D_ID)
        for name, spec in EXPERIMENTS[_figure].items()
    }
"""``fig6_3d`` and ``fig7_3d``: the curves of Figs. 6 and 7 on ``Reach3D-v0``, the spatial arm (chapter 11), with the
same learners and settings: the paper's proposed next step."""
MISMATCHED_ARMS = {
    "links 90-110": (REACH_ID, {"task": {"l1": 90.0, "l2": 110.0}}),
    "links 110-90": (REACH_ID, {"task": {"l1": 110.0, "l2": 90.0}}),
    "physics with gravity and weak motors": (REACH_PHYSICS_ID, {"gravity": 981.0, "max_torque": 1.5e5}),
    "commands 3 steps late": (REACH_ID, {"task": {"action_delay": 3}}),
}
"""Arms that differ from the controllers' nominal model (links of 100, no dynamics, no delay), for "applicability".

Two with wrong links (a kinematic error the IK controller cannot absorb, the task-space controller can),
the physical arm (dynamics: gravity and motors too weak to turn at full speed), and commands applied three
steps late (a delay: the error that makes a feedback loop tuned without it overshoot; both controllers feel it)."""
EXPERIMENTS["mismatch"] = {
    name: Curve(ddpg, ddpg.Config(), minutes=8 if env == REACH_PHYSICS_ID else 2, env=env, env_kwargs=kwargs)
    for name, (env, kwargs) in MISMATCHED_ARMS.items()
}
"""DDPG (the Fig. 6 set-up) trained on each mismatched arm itself; the IK controller keeps the nominal model."""
runs.trained_figures(EXPERIMENTS)  # a damaged run's remedy names the figure that trains it again
SHIPPED = ("fig6", "fig7")
"""The paper's figures: their full-scale runs ship complete (in :data:`RESULTS_DIR`), and ``reproduce`` draws them
by default.  The further experiments of chapter 10 ship their finished curves and are drawn when named."""


def _check_figure(figure: str) -> None:
    if figure not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {figure!r}; known: {list(EXPERIMENTS)}")


def _check_experiment(figure: str, curve: str) -> Curve:
    if figure not in EXPERIMENTS or curve not in EXPERIMENTS[figure]:
        known = {f: list(c) for f, c in EXPERIMENTS.items()}
        raise ValueError(f"unknown experiment {figure!r} / {curve!r}; known: {known}")
    return EXPERIMENTS[figure][curve]


def run(
    figure: str,
    curve: str,
    seed: int,
    episodes: int = 2000,
    *,
    out_dir: str | Path,
    eval_episodes: int = 100,
    progress: bool = False,
) -> Path:
    """Train one curve of one figure for one seed and store the result in ``out_dir``; returns the ``.json`` path.

    ``progress`` shows a bar over the run's episodes.  The run keeps a checkpoint while it trains.
    """
    paths = run_seeds(figure, curve, [seed], episodes, out_dir=out_dir, eval_episodes=eval_episodes, progress=progress)
    return paths[0]


def run_seeds(
    figure: str,
    curve: str,
    seeds: list[int],
    episodes: int = 2000,
    *,
    out_dir: str | Path,
    eval_episodes: int = 100,
    progress: bool = False,
) -> list[Path]:
    """Train one curve for several seeds and store each seed's run in ``out_dir``; returns the ``.json`` paths.

    DDPG and DPPO train the seeds as one stack (``train_seeds``: one process, or one set of worker
    processes, batched matrix products, each seed's numbers those of its own run); A3C, whose
    asynchronous workers are its point, trains one seed after the other.  A run of one seed keeps
    a checkpoint while it trains (a stack does not: interrupted, it starts again); see each
    learner's ``train`` for what resuming from it gives.
    """
    spec = _check_experiment(figure, curve)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in seeds]
    commit, dirty = git_commit(), git_dirty()  # the code as it is when the run starts
    if len(seeds) > 1 and registry.stacks(spec.learner):  # DDPG and DPPO: one stack
        start = time.perf_counter()
        env = env_spec(spec.env, spec.env_kwargs)
        agents = spec.learner.train_seeds(env, spec.cfg, seeds=seeds, episodes=episodes, progress=progress)
        elapsed = time.perf_counter() - start
        return [
            _store(figure, curve, seed, episodes, agent, agent.history["wall_time"][-1], out_dir, eval_episodes,
                   commit, dirty, stack=(seeds, elapsed))
            for seed, agent in zip(seeds, agents, strict=True)
        ]  # fmt: skip
    paths = []
    for seed in seeds:
        checkpoint = out_dir / ".checkpoints" / f"{run_name(figure, curve, seed)}_{episodes}.npz"
        resumed = checkpoint.exists()
        agent = spec.learner.train(env_spec(spec.env, spec.env_kwargs), spec.cfg, seed=seed, episodes=episodes,
                                   checkpoint=checkpoint, progress=progress)  # fmt: skip
        wall = agent.history["wall_time"][-1]  # the whole training's, before the interruption too when resumed
        paths.append(_store(figure, curve, seed, episodes, agent, wall, out_dir, eval_episodes, commit, dirty,
                            resumed=resumed))  # fmt: skip
        checkpoint.unlink(missing_ok=True)
    return paths


def _store(
    figure: str,
    curve: str,
    seed: int,
    episodes: int,
    agent: Any,
    wall: float,
    out_dir: Path,
    eval_episodes: int,
    commit: str,
    dirty: bool | None,
    stack: tuple[list[int], float] | None = None,
    resumed: bool = False,
) -> Path:
    """Evaluate a trained agent and write its run: history (``.npz``), final weights (``.weights.npz``), ``.json``."""
    spec = EXPERIMENTS[figure][curve]
    result = evaluate(agent.act, env_spec(spec.env, spec.env_kwargs), episodes=eval_episodes)
    steps_to_success = result.mean_steps_to_success
    meta = {
        "schema": SCHEMA,
        "figure": figure,
        "curve": curve,
        "learner": registry.name_of(spec.learner),
        "seed": seed,
        "episodes": episodes,
        "config": spec.cfg.as_dict(),
        "env": spec.env_record,
        "evaluation": {
            "episodes": eval_episodes,
            "mean_return": result.mean_return,
            "success_rate": result.success_rate,
            "mean_steps_to_success": float(steps_to_success) if math.isfinite(steps_to_success) else None,
        },
        "wall_time_s": float(wall),
        "provenance": {**provenance(commit, dirty, stack), **({"resumed_from_checkpoint": True} if resumed else {})},
    }
    return write(out_dir, run_name(figure, curve, seed), meta, agent.history, agent.weights())


def same_config(stored: StoredRun, cfg: Any) -> bool:
    """Whether a stored run was trained with ``cfg`` (a field added since it was made counts at its default)."""
    try:
        return type(cfg).from_dict(stored.meta["config"]) == cfg
    except (TypeError, ValueError):
        return False


def pending(figures: list[str], seeds: int, episodes: int, out_dir: str | Path, resume: bool) -> list[tuple]:
    """The runs of ``figures`` (seeds ``0 .. seeds-1``) that ``out_dir`` lacks: ``(figure, curve, seed)`` each.

    Nothing stored is ever replaced: a finished run with this budget and config is kept; one with
    another budget or config is an error naming the file (use another folder).  With ``resume``,
    a damaged run's files are moved into ``damaged/`` in ``out_dir`` and the run is trained anew,
    and an interrupted run continues from its checkpoint; without it, both are errors.
    """
    out_dir = Path(out_dir)
    todo = []
    for figure in figures:
        _check_figure(figure)
        for curve, spec in EXPERIMENTS[figure].items():
            for seed in range(seeds):
                name = run_name(figure, curve, seed)
                path = out_dir / f"{name}.json"
                if any(p.exists() or p.is_symlink() for p in runs.files_of(out_dir, name)):
                    try:
                        stored = load(path, EXPERIMENTS)  # a damaged run: its own clear error, unless resuming
                    except DamagedRun:
                        if not resume or out_dir.resolve() == runs.RESULTS_DIR.resolve():
                            raise
                        set_aside(path)
                        todo.append((figure, curve, seed))
                        continue
                    same = same_config(stored, spec.cfg) and stored.env_record == spec.env_record
                    if stored.meta["episodes"] != episodes or not same:
                        raise ValueError(
                            f"{path} holds a run of {stored.meta['episodes']} episodes with "
                            f"{'the same' if same else 'another'} config, "
                            f"not the {episodes} asked for: it is never overwritten (it is kept as it is); "
                            "use another --results folder"
                        )
                    continue
                interrupted = out_dir / ".checkpoints" / f"{name}_{episodes}.npz"
                if interrupted.exists() and not resume:
                    raise ValueError(
                        f"{interrupted} holds an interrupted run: pass --resume to continue it, "
                        "or use another --results folder to start over"
                    )
                if interrupted.exists() and not _readable_checkpoint(interrupted):
                    runs.move_into_damaged([interrupted], out_dir)  # as a damaged run is: kept, and trained anew
                todo.append((figure, curve, seed))
    return todo


def _readable_checkpoint(path: Path) -> bool:
    from twolink_edu.algos.loop import load_checkpoint

    try:
        load_checkpoint(path)
    except ValueError:
        return False
    return True


EXECUTORS = ("local", "ray")


def stacks(todo: list[tuple[str, str, int]], jobs: int) -> list[tuple[str, str, tuple[int, ...]]]:
    """The pending runs as tasks ``(figure, curve, seeds)``, longest first.

    A DDPG or DPPO curve's seeds train as stacks, split into ``jobs`` stacks so that the cores
    share them; A3C runs are one task per seed.
    """
    groups: dict[tuple[str, str], list[int]] = {}
    for figure, curve, seed in todo:
        groups.setdefault((figure, curve), []).append(seed)
    tasks = []
    for (figure, curve), seeds in groups.items():
        if registry.stacks(EXPERIMENTS[figure][curve].learner):
            n = min(jobs, len(seeds))
            tasks += [(figure, curve, tuple(seeds[i::n])) for i in range(n)]
        else:
            tasks += [(figure, curve, (seed,)) for seed in seeds]
    return sorted(tasks, key=lambda t: -EXPERIMENTS[t[0]][t[1]].minutes * len(t[2]))


def _run_task(task: tuple, progress: bool = False) -> dict[str, bytes]:
    """Train one task ``(figure, curve, seeds, episodes, out_dir, eval_episodes)``.

    With ``out_dir`` None (a task on a Ray cluster, whose machines need not share a disk) the runs
    are made in a temporary folder and returned as ``{file name: bytes}`` for the caller to write;
    otherwise they are written to ``out_dir`` and nothing is returned.
    """
    figure, curve, seeds, episodes, out_dir, eval_episodes = task
    if out_dir is not None:
        run_seeds(figure, curve, list(seeds), episodes, out_dir=out_dir, eval_episodes=eval_episodes, progress=progress)
        return {}
    import tempfile

    with tempfile.TemporaryDirectory(prefix="twolink-run-") as tmp:
        paths = run_seeds(figure, curve, list(seeds), episodes, out_dir=tmp, eval_episodes=eval_episodes)
        names = [p.name for p in paths]
        names += [n.replace(".json", ext) for n in names for ext in (".npz", ".weights.npz")]
        return {name: (Path(tmp) / name).read_bytes() for name in names}


def reproduce(
    figures: list[str],
    seeds: int = 5,
    episodes: int = 2000,
    *,
    out_dir: str | Path,
    resume: bool = False,
    jobs: int = 1,
    progress: bool = True,
    eval_episodes: int = 100,
    executor: str = "local",
    address: str | None = None,
) -> dict[str, dict[str, list[StoredRun]]]:
    """Run every curve of ``figures`` for seeds ``0 .. seeds-1`` into ``out_dir``; returns the stored runs.

    Finished runs with the same budget and config are kept, and nothing stored is replaced (see
    :func:`pending`); with ``resume`` interrupted runs of one seed continue from their checkpoints.
    The runs are grouped into tasks by :func:`stacks`.  ``executor="local"`` runs ``jobs`` tasks
    at a time in processes of this machine (A3C and DPPO start two worker processes each on top),
    none outliving this process; ``executor="ray"`` sends the tasks to a Ray cluster (``address``;
    None starts a local one with ``jobs`` CPUs) and writes what they return into ``out_dir``.
    """
    if seeds < 1 or episodes < 1 or jobs < 1:
        raise ValueError(f"seeds, episodes and jobs must be >= 1, got {seeds}, {episodes}, {jobs}")
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    if address is not None and executor != "ray":
        raise ValueError("an address is for executor='ray' (the address of a Ray cluster)")
    out_dir = Path(out_dir)
    if out_dir.is_symlink() or (out_dir.exists() and not out_dir.is_dir()):
        what = "a symbolic link" if out_dir.is_symlink() else "a file"
        raise ValueError(f"--results {out_dir} is {what}, not a folder: choose a folder for the runs, e.g. runs")
    for inner in (".checkpoints", runs.DAMAGED):  # written into by reproduce: never through a link out of the folder
        if (out_dir / inner).is_symlink():
            raise ValueError(f"{out_dir / inner} is a symbolic link: it is left as it is; move it out of {out_dir}")
    with locked(out_dir, "--results folder"):  # a second reproduce into it: one line, nothing written
        tasks = stacks(pending(figures, seeds, episodes, out_dir, resume), jobs)
        if executor == "ray":
            _reproduce_on_ray(tasks, episodes, out_dir, eval_episodes, jobs, address, progress)
        else:
            _reproduce_here(tasks, episodes, out_dir, eval_episodes, jobs, progress)
        with contextlib.suppress(OSError):  # every run finished: the checkpoints' folder, if empty, goes (rmdir)
            (out_dir / ".checkpoints").rmdir()
    return {figure: stored_runs(figure, out_dir, seeds=seeds, episodes=episodes) for figure in figures}


def _reproduce_here(tasks: list, episodes: int, out_dir: Path, eval_episodes: int, jobs: int, progress: bool) -> None:
    from tqdm.auto import tqdm

    from twolink_edu.processes import run_pool

    todo = [(f, c, s, episodes, str(out_dir), eval_episodes) for f, c, s in tasks]
    bar = tqdm(total=sum(len(t[2]) for t in todo), desc="runs", unit="run", disable=not progress)
    try:
        if jobs == 1:
            for task in todo:
                bar.set_postfix_str(f"{task[0]} {task[1]} seeds {','.join(map(str, task[2]))}")
                _run_task(task, progress=progress)  # a bar over the episodes of each task, under the bar of runs
                bar.update(len(task[2]))
        elif todo:
            with run_pool(jobs) as pool:  # Ctrl-C: the tasks still training are stopped, not waited for
                for task, _ in zip(todo, pool.map(_run_task, todo), strict=True):
                    bar.update(len(task[2]))
    finally:
        bar.close()


def _reproduce_on_ray(
    tasks: list, episodes: int, out_dir: Path, eval_episodes: int, jobs: int, address: str | None, progress: bool
) -> None:
    try:
        import ray
    except ImportError:
        raise ValueError("the ray executor needs Ray: pip install 'twolink-edu[ray]' (or pip install ray)") from None
    from tqdm.auto import tqdm

    out_dir.mkdir(parents=True, exist_ok=True)
    started = not ray.is_initialized()
    if started:
        options = {"num_cpus": jobs} if address is None else {"address": address}
        ray.init(**options, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        remote = ray.remote(_run_task)
        futures = {
            remote.options(num_cpus=_cpus(f, c)).remote((f, c, s, episodes, None, eval_episodes)): (f, c, s)
            for f, c, s in tasks
        }
        bar = tqdm(total=sum(len(t[2]) for t in tasks), desc="runs (ray)", unit="run", disable=not progress)
        try:
            waiting = list(futures)
            while waiting:
                ready, waiting = ray.wait(waiting, num_returns=1)
                files = ray.get(ready[0])
                for stem in (n.removesuffix(".json") for n in files if n.endswith(".json")):
                    runs.check_free(out_dir, stem)
                for name in sorted(
                    files, key=lambda n: n.endswith(".json")
                ):  # the .json last: a run is whole or absent
                    atomic_write(out_dir / name, lambda f, data=files[name]: f.write(data))
                bar.update(len(futures[ready[0]][2]))
        finally:
            bar.close()
    finally:
        if started:
            ray.shutdown()


def _cpus(figure: str, curve: str) -> int:
    """CPUs a task occupies: its learner's worker processes, or one."""
    cfg = EXPERIMENTS[figure][curve].cfg
    return max(1, getattr(cfg, "workers", 0) or 1)


def stored_runs(
    figure: str, out_dir: str | Path = RESULTS_DIR, seeds: int | None = None, episodes: int | None = None
) -> dict[str, list[StoredRun]]:
    """The stored runs of a figure, by curve (seeds in order); a clear error if there are none.

    ``seeds`` keeps seeds ``0 .. seeds-1`` only and ``episodes`` the runs of that budget only
    (default: every run in the folder).
    """
    _check_figure(figure)
    out_dir = Path(out_dir)
    runs: dict[str, list[StoredRun]] = {}
    for curve in EXPERIMENTS[figure]:
        prefix = run_name(figure, curve, 0).rsplit("_seed", 1)[0]
        paths = [p for p in out_dir.glob(f"{prefix}_seed*.json") if p.stem.rsplit("_seed", 1)[1].isdigit()]
        paths.sort(key=lambda p: int(p.stem.rsplit("_seed", 1)[1]))
        if seeds is not None:
            paths = [p for p in paths if int(p.stem.rsplit("_seed", 1)[1]) < seeds]
        found = [load(p, EXPERIMENTS) for p in paths]
        if episodes is not None:
            found = [r for r in found if r.meta["episodes"] == episodes]
        if found:
            runs[curve] = found
    if not runs:
        if out_dir.resolve() == RESULTS_DIR.resolve():  # read-only: train into a folder of one's own
            raise ValueError(f"no stored runs of {figure} ship with twolink-edu: train them into a folder of yours "
                             f"with `twolink-edu reproduce {figure} --results DIR` (the paper's budget: hours), or "
                             f"try `twolink-edu reproduce {figure} --quick` (a small run)")  # fmt: skip
        raise ValueError(
            f"no stored runs of {figure} in {out_dir}: train them with "
            f"`twolink-edu reproduce {figure} --results {out_dir}`"
        )
    return runs


def complete(
    figure: str, out_dir: str | Path = RESULTS_DIR, seeds: int = 5, episodes: int = 2000
) -> dict[str, list[StoredRun]]:
    """The curves of a figure whose stored runs hold every seed ``0 .. seeds-1`` at ``episodes``, by curve.

    Where :func:`stored_runs` reads whatever a folder holds, this keeps only finished curves, so
    that a comparison never rests on part of a curve's seeds: ``{}`` if none is finished.
    """
    _check_figure(figure)
    try:
        found = stored_runs(figure, out_dir, seeds=seeds, episodes=episodes)
    except DamagedRun:
        raise  # a damaged run is an error of its own, not a curve left unfinished
    except ValueError:  # none stored
        return {}
    return {curve: runs for curve, runs in found.items() if [r.meta["seed"] for r in runs] == list(range(seeds))}
