"""Training speed of the learners: env steps per second with a learning step at every env step.

Not a test: run it by hand, ``python benchmarks/train_speed.py``, on an otherwise idle machine.
Each configuration trains ``--steps`` env steps (DDPG learning from step 200 on) ``--repeats``
times, interleaved; the table shows the median.  One BLAS thread per process (the learners set
it themselves).  A3C and DPPO rows include starting their worker processes.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import time

import numpy as np

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ddpg, ppo

CONFIGS = {
    "DDPG, Fig. 6 set-up (2x200, batch 16), Gaussian noise": (ddpg, ddpg.Config(learning_starts=200)),
    "DDPG, Fig. 7 set-up (128-128-64-64 LN, batch 128), action noise": (ddpg, ddpg.Config.fig7(learning_starts=200)),
    "DDPG, Fig. 7 set-up, parameter noise": (ddpg, ddpg.Config.fig7(learning_starts=200, noise="param")),
    **{f"A3C, {n} worker process(es)": (a3c, a3c.Config(workers=n)) for n in (1, 2, 4)},
    **{f"DPPO, {n} worker process(es)": (ppo, ppo.Config(workers=n)) for n in (1, 2, 4)},
}


def main() -> None:  # the guard below matters: worker processes are spawned
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--only", default="", help="run only the rows whose name contains this text")
    args = parser.parse_args()
    configs = {name: c for name, c in CONFIGS.items() if args.only in name}
    rates: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(args.repeats):
        for name, (learner, cfg) in configs.items():
            start = time.perf_counter()  # includes starting the worker processes
            agent = learner.train("twolink_edu/Reach-v0", cfg, seed=0, total_steps=args.steps)
            rates[name].append(agent.history["steps"][-1] / (time.perf_counter() - start))
    runs = f"median of {args.repeats} runs of {args.steps} steps"
    print(f"env steps per second while learning, {runs} (numpy {np.__version__})")
    print(f"| {'learner':66s} | {'steps/s':>8s} |")
    print(f"|{'-' * 68}|{'-' * 10}|")
    for name, r in rates.items():
        print(f"| {name:66s} | {np.median(r):8.0f} |")


if __name__ == "__main__":
    main()
