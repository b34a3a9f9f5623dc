"""The paper's experiments (chapters 08-10): what each figure trains, and the stored result of each run.

* :data:`EXPERIMENTS` -- Fig. 6 (DDPG, A3C, DPPO with the paper's shared values) and Fig. 7
  (DDPG with action noise and with parameter noise, the Fig. 7 networks).
* :func:`run` -- train one curve for one seed and store it as ``<dir>/<fig>_<curve>_seed<k>.npz``
  (the per-episode history) and ``.json`` (provenance: config, seed, budget, package version,
  git commit, NumPy and Python versions, wall time, and the evaluation of the final policy on the
  evaluation set), both written atomically.  DDPG runs keep a checkpoint while they train, so an
  interrupted run resumes where it stopped.
* :func:`load` -- read a stored run back, with a clear error for a damaged or foreign file.

The committed full-scale runs ship inside the package (:data:`RESULTS_DIR`, read-only); new
runs go to a folder the caller names.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.algos import a3c, ddpg, ppo
from twolink_edu.algos.common import History
from twolink_edu.evaluation import evaluate
from twolink_edu.files import atomic_write

ENV_ID = "twolink_edu/Reach-v0"
RESULTS_DIR = Path(str(resources.files("twolink_edu") / "results"))
"""The runs shipped with the package (the committed full-scale runs): read them, never write into them."""
SCHEMA = "twolink-edu/run/1"
REQUIRED_META = {"figure": str, "curve": str, "learner": str, "seed": int, "episodes": int, "config": dict}
REQUIRED_HISTORY = ("return", "length", "success")


@dataclass(frozen=True)
class Curve:
    """One curve of a figure: a learner module, its config, and roughly how long one seed trains."""

    learner: Any
    cfg: Any
    minutes: float = 1.0
    """Rough minutes one seed of 2000 episodes trains, relative to the others: the longest tasks start first."""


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
"""Each figure's curves.  A3C and DPPO use two workers (this machine's cores, the paper's one per core)."""


def run_name(figure: str, curve: str, seed: int) -> str:
    """The file stem of a run, e.g. ``fig7_parameter-noise_seed3``."""
    return f"{figure}_{curve.replace(' ', '-').lower()}_seed{seed}"


def git_commit() -> str:
    """The commit of the package's checkout, or "unknown" outside a git checkout."""
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def git_dirty() -> bool | None:
    """Whether the checkout had uncommitted changes (None outside a git checkout)."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=Path(__file__).parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return bool(out.stdout.strip()) if out.returncode == 0 else None


def platform_fingerprint() -> dict[str, Any]:
    """What decides a run's floating-point rounding: the CPU, the BLAS library and its kernel, NumPy's SIMD paths.

    Two machines with the same fingerprint give the same numbers bit for bit; between different
    ones the numbers agree to rounding at first and drift apart over training (see the README).
    """
    from threadpoolctl import threadpool_info

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as features
    except ImportError:  # NumPy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as features
    blas = [
        f"{lib.get('internal_api')} {lib.get('version')} {lib.get('architecture')}"
        for lib in threadpool_info()
        if lib.get("user_api") == "blas"
    ]
    return {
        "cpu": _cpu_model(),
        "blas": blas,
        "numpy_simd": sorted(k for k, on in features.items() if on),
        "numpy": np.__version__,
        "machine": platform.machine(),
    }


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _none_if_nan(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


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

    ``progress`` shows a bar over the run's episodes.  A DDPG run keeps a checkpoint while it trains.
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
    asynchronous workers are its point, trains one seed after the other.  A single DDPG seed keeps
    a checkpoint while it trains (a stack does not: interrupted, it starts again).
    """
    spec = _check_experiment(figure, curve)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in seeds]
    commit, dirty = git_commit(), git_dirty()  # the code as it is when the run starts
    if len(seeds) > 1 and hasattr(spec.learner, "train_seeds"):  # DDPG and DPPO: one stack
        start = time.perf_counter()
        agents = spec.learner.train_seeds(ENV_ID, spec.cfg, seeds=seeds, episodes=episodes, progress=progress)
        elapsed = time.perf_counter() - start
        return [
            _store(figure, curve, seed, episodes, agent, agent.history["wall_time"][-1], out_dir, eval_episodes,
                   commit, dirty, stack=(seeds, elapsed))
            for seed, agent in zip(seeds, agents, strict=True)
        ]  # fmt: skip
    paths = []
    for seed in seeds:
        start = time.perf_counter()
        if spec.learner is ddpg:
            checkpoint = out_dir / ".checkpoints" / f"{run_name(figure, curve, seed)}_{episodes}.npz"
            agent = ddpg.train(ENV_ID, spec.cfg, seed=seed, episodes=episodes, checkpoint=checkpoint, progress=progress)
        else:
            agent = spec.learner.train(ENV_ID, spec.cfg, seed=seed, episodes=episodes, progress=progress)
        wall = time.perf_counter() - start
        paths.append(_store(figure, curve, seed, episodes, agent, wall, out_dir, eval_episodes, commit, dirty))
        if spec.learner is ddpg and checkpoint.exists():
            checkpoint.unlink()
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
) -> Path:
    """Evaluate a trained agent and write its run: history (``.npz``), final weights (``.weights.npz``), ``.json``."""
    spec = EXPERIMENTS[figure][curve]
    name = run_name(figure, curve, seed)
    result = evaluate(agent.act, ENV_ID, episodes=eval_episodes)
    history = agent.history
    arrays = {k: history[k] for k in history.keys()}
    meta = {
        "schema": SCHEMA,
        "figure": figure,
        "curve": curve,
        "learner": spec.learner.__name__.rsplit(".", 1)[-1],
        "seed": seed,
        "episodes": episodes,
        "config": _jsonable(spec.cfg),
        "evaluation": {
            "episodes": eval_episodes,
            "mean_return": result.mean_return,
            "success_rate": result.success_rate,
            "mean_steps_to_success": _none_if_nan(result.mean_steps_to_success),
        },
        "wall_time_s": float(wall),
        "provenance": {
            "twolink_edu": __import__("twolink_edu").__version__,
            "git_commit": commit,
            "git_dirty": dirty,
            "numpy": np.__version__,
            "python": platform.python_version(),
            "machine": f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores",
            "platform": platform_fingerprint(),
            "trained_with": {
                "seeds": stack[0],
                "note": "one stack of seeds in one process; wall_time_s (and the history's wall_time) is this "
                "seed's share of the stack's time: each stretch of it divided by the seeds still training",
                "stack_elapsed_s": stack[1],
            }
            if stack
            else "alone",
            "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        },
    }
    weights = agent.weights()
    atomic_write(out_dir / f"{name}.npz", lambda f: np.savez_compressed(f, **arrays))
    atomic_write(out_dir / f"{name}.weights.npz", lambda f: np.savez_compressed(f, **weights))
    atomic_write(out_dir / f"{name}.json", lambda f: f.write(json.dumps(meta, indent=1).encode()))
    return out_dir / f"{name}.json"


def _jsonable(cfg: Any) -> dict:
    from dataclasses import asdict

    d = asdict(cfg)
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


@dataclass
class StoredRun:
    """A run read back: its metadata (``meta``) and per-episode ``history``."""

    meta: dict
    history: History
    path: Path | None = None

    def agent(self) -> Any:
        """The run's trained agent, rebuilt from its config and final weights: ``agent().act(obs)``."""
        import gymnasium as gym

        from twolink_edu.algos.onpolicy import ActorCritic, OnPolicyAgent

        learners = {"ddpg": ddpg, "a3c": a3c, "ppo": ppo}
        weights_path = None if self.path is None else self.path.with_suffix(".weights.npz")
        if weights_path is None or not weights_path.exists():
            raise DamagedRun(f"stored run {self.path} has no weights file ({weights_path}): it kept only its history")
        try:
            with np.load(weights_path, allow_pickle=False) as data:
                weights = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
            raise DamagedRun(f"the weights of stored run {self.path} are damaged ({err})") from None
        learner = learners[self.meta["learner"]]
        cfg = learner.Config(**{k: tuple(v) if isinstance(v, list) else v for k, v in self.meta["config"].items()})
        env = gym.make(ENV_ID)
        obs_dim = env.observation_space.shape[0]
        if learner is ddpg:
            agent = ddpg.DDPG(obs_dim, env.action_space, cfg, int(self.meta["seed"]))
            nets = {"actor": agent.actor.net, "critic": agent.critic}
        else:
            ac = ActorCritic.for_config(obs_dim, env.action_space, cfg, np.random.default_rng(0))
            agent = OnPolicyAgent(ac, cfg, self.history, [])
            nets = {"policy": ac.pi, "value": ac.value}
        for name, net in nets.items():
            if name not in weights or weights[name].shape != net.theta.shape:
                raise DamagedRun(f"the weights of stored run {self.path} lack {name!r} of shape {net.theta.shape}")
            net.theta[...] = weights[name]
        if learner is ddpg:
            agent.histories = [self.history]
        return agent


class DamagedRun(ValueError):
    """A stored run that cannot be read: damaged, incomplete, or not a twolink-edu run."""


def load(json_path: str | Path) -> StoredRun:
    """Read a stored run (``.json`` + ``.npz``); a :class:`DamagedRun` error if either is damaged or not ours."""
    json_path = Path(json_path)
    try:
        meta = _read_meta(json_path)
        arrays = _read_history(json_path.with_suffix(".npz"), meta["episodes"])
    except DamagedRun as err:
        raise DamagedRun(
            f"stored run {json_path} cannot be read: {err}; restore the file (git checkout, or reinstall "
            f"twolink-edu for the shipped runs) or train it again with `twolink-edu reproduce "
            f"{json_path.stem.split('_', 1)[0]} --results {json_path.parent} --resume`, which replaces damaged runs"
        ) from None
    history = History(tuple(arrays))
    history.load({f"history_{k}": v for k, v in arrays.items()})
    return StoredRun(meta, history, json_path)


def _read_meta(path: Path) -> dict:
    try:
        meta = json.loads(path.read_text())
    except OSError as err:
        raise DamagedRun(f"{type(err).__name__}: {err.strerror or err}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DamagedRun(f"its metadata is not valid JSON ({' '.join(str(err).split())})") from None
    if not isinstance(meta, dict):
        raise DamagedRun(f"its metadata is a JSON {type(meta).__name__}, not an object")
    if meta.get("schema") != SCHEMA:
        raise DamagedRun(f"schema is {meta.get('schema')!r}, expected {SCHEMA!r}")
    for key, kind in REQUIRED_META.items():
        if not isinstance(meta.get(key), kind) or isinstance(meta.get(key), bool):
            raise DamagedRun(f"its metadata lacks {key!r} (a {kind.__name__})")
    if meta["episodes"] < 1:
        raise DamagedRun(f"its metadata says {meta['episodes']} episodes")
    evaluation = meta.get("evaluation")
    if not (isinstance(evaluation, dict) and all(k in evaluation for k in ("success_rate", "mean_return"))):
        raise DamagedRun("its metadata lacks 'evaluation' (success_rate and mean_return)")
    return meta


def _read_history(path: Path, episodes: int) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise DamagedRun(f"its history {path.name} is missing") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise DamagedRun(
            f"its history {path.name} is damaged ({' '.join(str(err).split()) or type(err).__name__})"
        ) from None
    for key in REQUIRED_HISTORY:
        if key not in arrays:
            raise DamagedRun(f"its history {path.name} lacks {key!r}")
    for key, a in arrays.items():
        if a.shape != (episodes,) or not np.issubdtype(a.dtype, np.number):
            raise DamagedRun(f"its history {path.name} has {key!r} of shape {a.shape}, expected ({episodes},) numbers")
    return arrays


def pending(figures: list[str], seeds: int, episodes: int, out_dir: str | Path, resume: bool) -> list[tuple]:
    """The runs of ``figures`` (seeds ``0 .. seeds-1``) that ``out_dir`` lacks: ``(figure, curve, seed)`` each.

    Nothing stored is ever replaced: a finished run with this budget and config is kept; one with
    another budget or config, or a damaged one, is an error naming the file (delete it, or use
    another folder).  An interrupted DDPG run continues from its checkpoint with ``resume``; without
    it, its checkpoint is an error too.
    """
    out_dir = Path(out_dir)
    todo = []
    for figure in figures:
        if figure not in EXPERIMENTS:
            raise ValueError(f"unknown experiment {figure!r}; known: {list(EXPERIMENTS)}")
        for curve, spec in EXPERIMENTS[figure].items():
            for seed in range(seeds):
                name = run_name(figure, curve, seed)
                path = out_dir / f"{name}.json"
                if path.exists() or path.with_suffix(".npz").exists():
                    stored = load(path)  # a damaged run: its own clear error
                    if stored.meta["episodes"] != episodes or stored.meta["config"] != _jsonable(spec.cfg):
                        raise ValueError(
                            f"{path} holds a run of {stored.meta['episodes']} episodes with "
                            f"{'the same' if stored.meta['config'] == _jsonable(spec.cfg) else 'another'} config, "
                            f"not the {episodes} asked for: it is never overwritten; use another --results folder, "
                            "or delete it to train it again"
                        )
                    continue
                interrupted = out_dir / ".checkpoints" / f"{name}_{episodes}.npz"
                if interrupted.exists() and not resume:
                    raise ValueError(
                        f"{interrupted} holds an interrupted run: pass --resume to continue it, "
                        "or delete it to start over"
                    )
                todo.append((figure, curve, seed))
    return todo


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
        if hasattr(EXPERIMENTS[figure][curve].learner, "train_seeds"):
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
    :func:`pending`); with ``resume`` interrupted single DDPG runs continue from their checkpoints.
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
    tasks = stacks(pending(figures, seeds, episodes, out_dir, resume), jobs)
    if executor == "ray":
        _reproduce_on_ray(tasks, episodes, out_dir, eval_episodes, jobs, address, progress)
    else:
        _reproduce_here(tasks, episodes, out_dir, eval_episodes, jobs, progress)
    return {figure: stored_runs(figure, out_dir, seeds=seeds, episodes=episodes) for figure in figures}


def _reproduce_here(tasks: list, episodes: int, out_dir: Path, eval_episodes: int, jobs: int, progress: bool) -> None:
    from concurrent.futures import ProcessPoolExecutor

    from tqdm.auto import tqdm

    from twolink_edu.algos.parallel import CTX, die_with_parent

    todo = [(f, c, s, episodes, str(out_dir), eval_episodes) for f, c, s in tasks]
    bar = tqdm(total=sum(len(t[2]) for t in todo), desc="runs", unit="run", disable=not progress)
    try:
        if jobs == 1:
            for task in todo:
                bar.set_postfix_str(f"{task[0]} {task[1]} seeds {','.join(map(str, task[2]))}")
                _run_task(task, progress=progress)  # a bar over the episodes of each task, under the bar of runs
                bar.update(len(task[2]))
        elif todo:
            with ProcessPoolExecutor(
                max_workers=jobs, mp_context=CTX, initializer=die_with_parent, initargs=(os.getpid(),)
            ) as pool:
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
    if figure not in EXPERIMENTS:
        raise ValueError(f"unknown experiment {figure!r}; known: {list(EXPERIMENTS)}")
    out_dir = Path(out_dir)
    runs: dict[str, list[StoredRun]] = {}
    for curve in EXPERIMENTS[figure]:
        prefix = run_name(figure, curve, 0).rsplit("_seed", 1)[0]
        paths = [p for p in out_dir.glob(f"{prefix}_seed*.json") if p.stem.rsplit("_seed", 1)[1].isdigit()]
        paths.sort(key=lambda p: int(p.stem.rsplit("_seed", 1)[1]))
        if seeds is not None:
            paths = [p for p in paths if int(p.stem.rsplit("_seed", 1)[1]) < seeds]
        found = [load(p) for p in paths]
        if episodes is not None:
            found = [r for r in found if r.meta["episodes"] == episodes]
        if found:
            runs[curve] = found
    if not runs:
        raise ValueError(
            f"no stored runs of {figure} in {out_dir}: train them with "
            f"`twolink-edu reproduce {figure} --results {out_dir}`"
        )
    return runs
