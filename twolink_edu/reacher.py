"""The field's own reacher (chapter 11): the package's learners beside Stable-Baselines3's on Gymnasium's Reacher-v5.

``Reacher-v5`` is MuJoCo's planar two-joint arm reaching a random point: 10 observations, two joint torques in
[-1, 1], a reward of minus the tip's distance minus a control cost, 50 steps an episode, no success flag.  It is
the benchmark the field uses for a reaching arm, and the package's learners never saw it while they were written.

Every learner gets the same budget of env steps and the same seeds, and is scored the same way: the deterministic
policy's mean return over a fixed, seeded evaluation set (:func:`twolink_edu.evaluation.evaluate`).

* **DDPG and TD3 of Stable-Baselines3** with its default hyperparameters (networks 400-300, batch 256, Adam 1e-3,
  tau 0.005, gamma 0.99, learning from step 100) and Gaussian action noise of std 0.1, the usual choice on MuJoCo;
* **our DDPG with the same hyperparameters** (:func:`sb3_settings`): the same algorithm, our implementation;
* **our DDPG, A3C and DPPO with the paper's Fig. 6 settings**, as the book trains them on the arm.

Each run's torch and BLAS use one thread.  Run ``python -m twolink_edu.reacher --out FILE`` (it needs
Stable-Baselines3: ``pip install stable-baselines3``); the record is written after every finished run, and
``--resume`` keeps the finished runs of an interrupted one.  The shipped record is
``twolink_edu/results/reacher.json``.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.config import EVAL_SEED

SCHEMA = "twolink-edu/reacher/1"
ENV_ID = "Reacher-v5"
STEPS = 30_000
"""Env steps per run: 600 episodes of 50 steps."""
SEEDS = (0, 1, 2, 3, 4)
EVAL_EPISODES = 50
NOISE_STD = 0.1
"""Gaussian action noise of the off-policy learners, in units of the action half-range."""
CONTENDERS = (
    "SB3 TD3",
    "SB3 DDPG",
    "ours: DDPG, SB3's settings",
    "ours: DDPG, Fig. 6 settings",
    "ours: A3C, Fig. 6 settings",
    "ours: DPPO, Fig. 6 settings",
)


def sb3_settings() -> Any:
    """Our DDPG configured as Stable-Baselines3's DDPG and TD3 are by default (and the same action noise)."""
    from twolink_edu.algos import ddpg

    return ddpg.Config(
        hidden_sizes=(400, 300),
        batch_size=256,
        lr_actor=1e-3,
        lr_critic=1e-3,
        tau=0.005,
        gamma=0.99,
        replay_size=1_000_000,
        learning_starts=100,
        sigma_start=NOISE_STD,
        sigma_end=NOISE_STD,
    )


def _ours(learner: str) -> tuple[Any, Any]:
    from twolink_edu.algos import a3c, ddpg, ppo

    return {
        "ours: DDPG, SB3's settings": (ddpg, sb3_settings()),
        "ours: DDPG, Fig. 6 settings": (ddpg, ddpg.Config()),
        "ours: A3C, Fig. 6 settings": (a3c, a3c.Config(workers=2)),
        "ours: DPPO, Fig. 6 settings": (ppo, ppo.Config(workers=2)),
    }[learner]


def _sb3(learner: str, seed: int, steps: int) -> tuple[Callable[[np.ndarray], np.ndarray], list[float]]:
    import gymnasium as gym
    import torch
    from stable_baselines3 import DDPG, TD3
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(1)
    env = Monitor(gym.make(ENV_ID))
    env.reset(seed=seed)
    n = env.action_space.shape[0]
    noise = NormalActionNoise(np.zeros(n), NOISE_STD * np.ones(n))
    algo = {"SB3 TD3": TD3, "SB3 DDPG": DDPG}[learner]
    model = algo("MlpPolicy", env, action_noise=noise, seed=seed, device="cpu", verbose=0)
    model.learn(total_timesteps=steps)
    return (lambda obs: model.predict(obs, deterministic=True)[0]), [float(r) for r in env.get_episode_rewards()]


def train(learner: str, seed: int, steps: int = STEPS) -> tuple[Callable[[np.ndarray], np.ndarray], list[float]]:
    """Train one of :data:`CONTENDERS` on ``Reacher-v5`` for ``steps`` env steps: its policy and training returns."""
    if learner not in CONTENDERS:
        raise ValueError(f"unknown learner {learner!r}; known: {list(CONTENDERS)}")
    if learner.startswith("SB3"):
        return _sb3(learner, seed, steps)
    module, cfg = _ours(learner)
    agent = module.train(ENV_ID, cfg, seed=seed, total_steps=steps)
    return agent.act, [float(r) for r in agent.history["return"]]


def run_one(learner: str, seed: int, steps: int = STEPS, eval_episodes: int = EVAL_EPISODES) -> dict[str, Any]:
    """Train and evaluate one learner for one seed: the record's entry (returns, time, steps)."""
    from twolink_edu.evaluation import evaluate

    before, start = os.times(), time.perf_counter()
    policy, returns = train(learner, seed, steps)
    wall, after = time.perf_counter() - start, os.times()
    result = evaluate(policy, ENV_ID, episodes=eval_episodes)
    return {
        "learner": learner,
        "seed": seed,
        "steps": steps,
        "eval_return": result.mean_return,
        "eval_returns": [float(r) for r in result.returns],
        "train_returns": returns,
        "wall_s": wall,
        "core_s": sum(after[:4]) - sum(before[:4]),
    }


def _run_task(task: tuple[str, int, int, int]) -> dict[str, Any]:
    return run_one(*task)


def _record(runs: list[dict[str, Any]], steps: int, seeds: tuple[int, ...], learners: tuple[str, ...],
            eval_episodes: int, jobs: int) -> dict[str, Any]:  # fmt: skip
    import gymnasium
    import stable_baselines3
    import torch

    from twolink_edu.runs import made_here

    planned = [(learner, seed) for seed in seeds for learner in learners]
    planned += [(r["learner"], r["seed"]) for r in runs if (r["learner"], r["seed"]) not in planned]  # kept ones
    order = {run: i for i, run in enumerate(planned)}
    return {
        "schema": SCHEMA,
        "env": ENV_ID,
        "how": (
            f"each learner trained for {steps} env steps of {ENV_ID} per seed, the learners interleaved seed by seed, "
            f"{jobs} run(s) at a time, torch and BLAS on one thread; evaluation: the deterministic policy's mean "
            f"return over {eval_episodes} episodes started from reset(seed={EVAL_SEED} + i); SB3 with its default "
            f"hyperparameters and Gaussian action noise of std {NOISE_STD}"
        ),
        "steps": steps,
        "seeds": list(seeds),
        "eval_episodes": eval_episodes,
        "planned": [list(run) for run in planned],
        "complete": len(runs) == len(planned),
        "versions": {
            "stable_baselines3": stable_baselines3.__version__,
            "torch": torch.__version__,
            "gymnasium": gymnasium.__version__,
        },
        "runs": sorted(runs, key=lambda r: order[r["learner"], r["seed"]]),
        "provenance": made_here(),
    }


RETURNS = (-math.inf, 0.0)
"""The returns ``Reacher-v5`` can give: its reward, minus a distance minus a control cost, is never above 0."""
MADE = ("git_commit", "git_dirty", "finished")  # what each run keeps of where it was made


def _kept(out: Path, steps: int, eval_episodes: int) -> list[dict[str, Any]]:
    """The finished runs of the record at ``out`` to resume from; a clear error if they were made otherwise."""
    record = read(out)
    if record.get("eval_episodes", EVAL_EPISODES) != eval_episodes:
        raise ValueError(
            f"{out} holds runs scored on {record.get('eval_episodes')} evaluation episodes, not {eval_episodes}: it is "
            "kept as it is; give another --out to start a record"
        )
    if record.get("steps") != steps:
        raise ValueError(
            f"{out} holds runs of {record.get('steps')} env steps, not the {steps} asked for: it is kept as it is; "
            f"resume it with --steps {record.get('steps')}, or give another --out to start a record of {steps}"
        )
    made = {k: record["provenance"].get(k) for k in MADE}  # runs written before runs carried their own
    return [{**r, "made": r.get("made", made)} for r in record["runs"]]


def measure(
    steps: int = STEPS,
    seeds: tuple[int, ...] = SEEDS,
    learners: tuple[str, ...] = CONTENDERS,
    eval_episodes: int = EVAL_EPISODES,
    report: Callable[[str], object] = print,
    jobs: int = 1,
    out: str | Path | None = None,
    resume: bool = False,
) -> dict[str, Any]:
    """Every learner for every seed (seed by seed, the learners interleaved; ``jobs`` runs at a time, each in a
    process of its own): the record :func:`read` reads.

    With ``out`` the record is written there after every finished run, so an interruption loses only the runs
    still training; with ``resume`` the runs already in ``out`` are kept and only the others are trained."""
    from twolink_edu.files import write_record

    runs = _kept(Path(out), steps, eval_episodes) if resume and out is not None and Path(out).exists() else []
    done = {(r["learner"], r["seed"]) for r in runs}
    tasks = [(learner, seed, steps, eval_episodes) for seed in seeds for learner in learners
             if (learner, seed) not in done]  # fmt: skip
    if runs and not tasks:  # nothing left to train: the record stays as it was written
        report(f"{out} already holds every run asked for: nothing to train")
        return read(out)

    record = _record(runs, steps, seeds, learners, eval_episodes, jobs)

    def finished(r: dict[str, Any]) -> None:
        nonlocal record
        runs.append(r)
        record = _record(runs, steps, seeds, learners, eval_episodes, jobs)
        r["made"] = {k: record["provenance"][k] for k in MADE}  # r is in the record: a resumed one mixes checkouts
        if out is not None:  # written after every run: the last one writes the whole record
            write_record(out, record)
        report(f"seed {r['seed']}: {r['learner']:28s} evaluation return {r['eval_return']:7.2f}  ({r['wall_s']:.0f} s)")

    if jobs == 1:
        for task in tasks:
            finished(_run_task(task))
    else:
        from concurrent.futures import as_completed

        from twolink_edu.processes import run_pool

        with run_pool(jobs) as pool:  # Ctrl-C: the runs still training are stopped, not waited for
            for future in as_completed([pool.submit(_run_task, task) for task in tasks]):
                finished(future.result())
    return record


def read(path: str | Path | None = None) -> dict[str, Any]:
    """A Reacher record (the shipped one by default); a clear error if it is missing or not one."""
    from twolink_edu.files import read_record
    from twolink_edu.runs import RESULTS_DIR

    if path is None:  # the shipped one: a new one goes where its user can write, and is read from there
        path, remedy = Path(RESULTS_DIR) / "reacher.json", "python -m twolink_edu.reacher --out reacher.json, then "
        remedy += "read it with reacher.read('reacher.json')"
    else:
        path, remedy = Path(path), f"python -m twolink_edu.reacher --out {path}"
    return read_record(path, SCHEMA, "Reacher record", remedy)


def table(record: dict[str, Any]) -> list[str]:
    """The comparison as lines: per learner the seed mean of the evaluation return with its 95% t-interval, each
    seed's value, and the mean return of the last 100 training episodes (the record keeps each run's seconds too,
    taken as the runs shared the machine: not a controlled timing)."""
    from twolink_edu.stats import t_interval

    learners = list(dict.fromkeys(r["learner"] for r in record["runs"]))
    lines = [f"{'learner':28s} {'evaluation return [95% CI]':>28s}   {'per seed':40s} training return, last episodes"]
    for learner in learners:
        mine = sorted((r for r in record["runs"] if r["learner"] == learner), key=lambda r: r["seed"])
        values = np.array([r["eval_return"] for r in mine])
        if len(values) > 1:
            mean, lo, hi = t_interval(values, bounds=RETURNS)
            interval = f"{mean:8.2f} [{lo:7.2f}, {hi:7.2f}]"
        else:  # one seed: no interval to give
            interval = f"{values[0]:8.2f} {'(one seed)':>18s}"
        late = [r["train_returns"][-100:] for r in mine]
        seeds = " ".join(f"{v:7.2f}" for v in values)
        lines.append(f"{learner:28s} {interval}   {seeds:40s} {np.mean([np.mean(x) for x in late]):8.2f} "
                     f"(last {min(len(x) for x in late)})")  # fmt: skip
    commits = Counter(r["made"]["git_commit"][:7] for r in record["runs"] if "made" in r)
    if len(commits) > 1:  # a resumed record: which runs came from which checkout
        lines.append("runs made at commits " + ", ".join(f"{c} ({n} run{'s' * (n > 1)})" for c, n in commits.items()))
    planned = record.get("planned", [])
    if len(record["runs"]) < len(planned):  # an interrupted record: say so rather than pass it off as whole
        lines.append(f"({len(record['runs'])} of the {len(planned)} planned runs finished; the others are not here)")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m twolink_edu.reacher", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="the JSON file to write (e.g. reacher.json)")
    parser.add_argument("--steps", type=int, default=STEPS, help=f"env steps per run (default {STEPS})")
    parser.add_argument("--seeds", type=int, default=len(SEEDS), help=f"seeds 0 .. N-1 (default {len(SEEDS)})")
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time, a process each (default 1)")
    parser.add_argument("--resume", action="store_true",
                        help="keep the finished runs already in --out and train only the others")  # fmt: skip
    args = parser.parse_args(argv)
    if args.steps < 1 or args.seeds < 1 or args.jobs < 1:
        parser.exit(2, "error: --steps, --seeds and --jobs must be at least 1\n")
    from twolink_edu.algos.loop import check_writable

    out = Path(args.out)
    try:
        check_writable(out, "Reacher record", "reacher.json")
        if out.exists():
            try:
                read(out)
            except ValueError:
                raise ValueError(f"{out} exists and is not a Reacher record: it is left as it is; give another "
                                 "--out") from None  # fmt: skip
            if not args.resume:
                raise ValueError(f"{out} already holds a Reacher record: it is kept as it is; pass --resume to keep "
                                 "its runs and train the missing ones, or give another --out")  # fmt: skip
            _kept(out, args.steps, EVAL_EPISODES)
        import stable_baselines3  # noqa: F401
    except ValueError as err:
        parser.exit(2, f"error: {err}\n")
    except ImportError:
        parser.exit(2, "error: the comparison needs Stable-Baselines3: pip install stable-baselines3\n")
    try:
        record = measure(args.steps, tuple(range(args.seeds)), jobs=args.jobs, out=out, resume=args.resume)
    except KeyboardInterrupt:
        kept = len(read(out)["runs"]) if out.exists() else 0
        same = "".join(f" --{name} {value}" for name, value, default in (("steps", args.steps, STEPS),
                       ("seeds", args.seeds, len(SEEDS))) if value != default)  # fmt: skip
        parser.exit(130, f"interrupted: {kept} finished run(s) are kept in {out}; to train the others, run "
                         f"python -m twolink_edu.reacher --out {out}{same} --resume\n")  # fmt: skip
    for line in table(record):
        print(line)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
