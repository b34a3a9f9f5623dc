"""Env steps per second: the kinematic and the physics env, N scalar envs in a SyncVectorEnv, the vectorised env.

Not a test: run it by hand, ``python benchmarks/env_speed.py``.  Each configuration is timed
``--repeats`` times, interleaved, and the median is printed; the ratio column compares the
physics env with the kinematic one, and the vectorised env with N scalar envs stepped by
Gymnasium's ``SyncVectorEnv``, each pair timed in the same run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one thread, as on the CI machine's share of the cores

import argparse
import time

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from twolink_edu.envs.kinematic import ReachEnv, ReachVectorEnv
from twolink_edu.envs.physics import ReachPhysicsEnv


def steps_per_second(env, actions: np.ndarray, n_arms: int) -> float:
    env.reset(seed=0)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    return n_arms * len(actions) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=100, help="env steps per timing (default 100)")
    parser.add_argument("--repeats", type=int, default=7, help="timings per configuration; the median is shown")
    args = parser.parse_args()
    rng = np.random.default_rng(0)

    rows = []
    scalar_actions = rng.uniform(-1, 1, size=(args.steps, 2)).astype(np.float32)
    kinematic, physics = [], []
    for _ in range(args.repeats):  # interleaved
        kinematic.append(steps_per_second(ReachEnv(), scalar_actions, 1))
        physics.append(steps_per_second(ReachPhysicsEnv(), scalar_actions, 1))
    rows.append(("ReachEnv (scalar)", 1, np.median(kinematic), None))
    ratio = np.median(np.array(physics) / np.array(kinematic))
    rows.append(("ReachPhysicsEnv (10 sub-st.)", 1, np.median(physics), f"{ratio:.2f}x of ReachEnv"))
    for n in (1, 64, 1024):
        actions = rng.uniform(-1, 1, size=(args.steps, n, 2)).astype(np.float32)
        sync_env = SyncVectorEnv([ReachEnv for _ in range(n)], autoreset_mode=AutoresetMode.SAME_STEP)
        vec_env = ReachVectorEnv(n)
        sync, vec = [], []
        for _ in range(args.repeats):  # interleaved, so that both see the same machine noise
            sync.append(steps_per_second(sync_env, actions, n))
            vec.append(steps_per_second(vec_env, actions, n))
        rows.append(("SyncVectorEnv of ReachEnv", n, np.median(sync), None))
        rows.append(("ReachVectorEnv", n, np.median(vec), f"{np.median(np.array(vec) / np.array(sync)):.1f}x"))

    print(
        f"arm-steps per second, median of {args.repeats} runs of {args.steps} env steps "
        f"(OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, numpy {np.__version__})"
    )
    print(f"| {'environment':28s} | {'N':>5s} | {'arm-steps/s':>12s} | {'ratio':>18s} |")
    print(f"|{'-' * 30}|{'-' * 7}|{'-' * 14}|{'-' * 20}|")
    for name, n, rate, ratio in rows:
        print(f"| {name:28s} | {n:5d} | {rate:12,.0f} | {ratio or '':>18s} |")


if __name__ == "__main__":
    main()
