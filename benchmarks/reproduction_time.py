"""How long the full reproduction (Figs. 6 and 7: 25 runs of 2000 episodes) takes on this machine, estimated from
measured per-step times.

Not a test: run it by hand on an otherwise idle machine, ``python benchmarks/reproduction_time.py``.

``twolink-edu reproduce --jobs J`` trains each DDPG or DPPO curve's seeds as J stacks and each A3C seed as a task of
its own, J tasks at a time, longest first (``experiments.stacks``).  This script times each kind of task on the arm
in its learning phase: a stack of k seeds (k from its size down to 1) for ``--steps`` env steps, the seconds per
step of the stack (all its seeds step once) read from the history's wall times between the first episode that ends
``--skip`` steps after learning starts and the last that ends ``--skip`` steps before the budget (all k seeds still
training).  A task's time is then the committed runs' own step counts at those costs: a stack pays c(k) per step
while k of its seeds still train.  The tasks are scheduled as ``reproduce`` runs them: longest first, J at a time,
except that an A3C task's two worker processes take both cores (the A3C tasks come last, J at a time, each at
half speed: the same as one at a time at full speed).  Not counted: the 100 evaluation episodes per run, starting
processes, writing the runs.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before NumPy loads; the learners pin it too
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import heapq
import time

import numpy as np

import twolink_edu  # noqa: F401
from twolink_edu import experiments
from twolink_edu.algos import registry
from twolink_edu.envs import env_spec
from twolink_edu.runs import RESULTS_DIR, load, run_name

FIGURES = ("fig6", "fig7")


def committed_steps(figure: str, curve: str) -> dict[int, int]:
    """Env steps of each seed's committed run."""
    seeds = range(5)
    return {s: int(load(RESULTS_DIR / f"{run_name(figure, curve, s)}.json").history["steps"][-1]) for s in seeds}


def seconds_per_step(spec: experiments.Curve, k: int, steps: int, skip: int) -> float:
    """Wall seconds per env step of a task of ``k`` seeds (a stack, or an A3C run for k = 1) in its learning phase."""
    starts, env = getattr(spec.cfg, "learning_starts", 0), env_spec(spec.env, spec.env_kwargs)
    if registry.stacks(spec.learner):
        agents = spec.learner.train_seeds(env, spec.cfg, seeds=list(range(k)), total_steps=starts + steps)
        h = agents[0].history
        share = k  # a stack's history holds each seed's share of its wall time: 1/k of it while k seeds train
    else:
        h = spec.learner.train(env, spec.cfg, seed=0, total_steps=starts + steps).history
        share = 1
    step, wall = np.asarray(h["steps"]), np.asarray(h["wall_time"])
    after, before = np.flatnonzero(step >= starts + skip), np.flatnonzero(step <= starts + steps - skip)
    first, last = (int(after[0]), int(before[-1])) if len(after) and len(before) else (0, 0)
    if last <= first:
        raise ValueError(f"--steps {steps} leaves no window after --skip {skip}: give more steps")
    return share * float(wall[last] - wall[first]) / float(step[last] - step[first])


def task_seconds(steps_of: dict[int, int], seeds: tuple[int, ...], cost: dict[int, float]) -> float:
    """A stack's time: c(k) per step while k of its seeds still train (each stops at its own run's step count)."""
    counts, total, done = sorted(steps_of[s] for s in seeds), 0.0, 0
    for i, n in enumerate(counts):
        total += (n - done) * cost[len(counts) - i]
        done = n
    return total


def schedule(tasks: list[tuple[str, float, int]], jobs: int) -> float:
    """Wall seconds of ``tasks`` (name, seconds alone, cores it takes) run ``jobs`` at a time in the given order."""
    free = [0.0] * jobs  # when each core is next free
    end = 0.0
    for _, seconds, cores in tasks:
        taken = [heapq.heappop(free) for _ in range(min(cores, jobs))]
        start = max(taken)
        end = max(end, start + seconds)
        for _ in taken:
            heapq.heappush(free, start + seconds)
    return end


def minutes(seconds: float) -> str:
    return f"{seconds / 60:5.1f} min"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--jobs", type=int, default=2, help="tasks at a time, as reproduce --jobs (default 2)")
    parser.add_argument("--steps", type=int, default=4000, help="env steps after learning starts, per timing")
    parser.add_argument("--skip", type=int, default=500, help="steps left out at each end of the window")
    args = parser.parse_args()
    todo = [(f, c, s) for f in FIGURES for c in experiments.EXPERIMENTS[f] for s in range(5)]
    tasks = experiments.stacks(todo, args.jobs)
    print(f"numpy {np.__version__}, one BLAS thread per process; reproduce --jobs {args.jobs}: {len(tasks)} tasks")
    print(f"| {'task':34s} | {'seeds':9s} | {'env steps':>9s} | {'ms per step, k seeds':28s} | {'time':>9s} |")
    print(f"|{'-' * 36}|{'-' * 11}|{'-' * 11}|{'-' * 30}|{'-' * 11}|")
    costs: dict[tuple[str, str, int], float] = {}
    timed, started = [], time.perf_counter()
    for figure, curve, seeds in tasks:
        spec = experiments.EXPERIMENTS[figure][curve]
        for k in range(len(seeds), 0, -1):
            if (figure, curve, k) not in costs:
                costs[figure, curve, k] = seconds_per_step(spec, k, args.steps, args.skip)
        steps_of = committed_steps(figure, curve)
        cost = {k: costs[figure, curve, k] for k in range(1, len(seeds) + 1)}
        seconds = task_seconds(steps_of, seeds, cost)
        cores = 1 if registry.stacks(spec.learner) else args.jobs  # an A3C run's two workers take both cores
        timed.append((f"{figure} {curve}", seconds, cores))
        per_k = ", ".join(f"{cost[k] * 1e3:.2f} ({k})" for k in sorted(cost, reverse=True))
        n = sum(steps_of[s] for s in seeds)
        print(f"| {figure + ' ' + curve:34s} | {str(list(seeds)):9s} | {n:9d} | {per_k:28s} | {minutes(seconds)} |")
    total = sum(s * c for _, s, c in timed)
    print(f"\nmeasured in {minutes(time.perf_counter() - started).strip()}")
    print(
        f"core time of all tasks: {minutes(total).strip()}; on {args.jobs} cores at best {minutes(total / args.jobs)}"
    )
    print(
        f"estimated wall time of the full reproduction (reproduce --jobs {args.jobs}): "
        f"{minutes(schedule(timed, args.jobs)).strip()}"
    )
    for figure in FIGURES:
        part = [t for t in timed if t[0].startswith(figure)]
        print(f"  {figure} alone: {minutes(schedule(part, args.jobs))}")


if __name__ == "__main__":
    main()
