"""Our DDPG against Stable-Baselines3's DDPG: env steps per second while learning, side by side.

Not a test: run it by hand on an idle machine, ``python benchmarks/vs_sb3.py`` (it needs
``pip install -e ".[bench]"``: Stable-Baselines3, a benchmark-only dependency).  Both learn on
``twolink_edu/Reach-v0`` with the paper's Fig. 6 networks (2x200, ReLU) and batch 16, one
learning step per env step after 1000 steps of warm-up, float32, one thread each
(``OPENBLAS_NUM_THREADS=1``, ``torch.set_num_threads(1)``).  The runs alternate ``--rounds``
times; the table shows medians, and the ratio to SB3.  "ours, a stack of 5" is
``ddpg.train_seeds`` with five seeds: env steps per second summed over the seeds.
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import numpy as np

import twolink_edu  # noqa: F401
from twolink_edu.algos import ddpg

ENV = "twolink_edu/Reach-v0"


def ours(steps: int, k: int) -> float:
    cfg = ddpg.Config()  # 2x200, batch 16, learning from step 1000
    start = time.perf_counter()
    if k == 1:
        agent = ddpg.train(ENV, cfg, seed=0, total_steps=steps)
        done = agent.history["steps"][-1]
    else:
        agents = ddpg.train_seeds(ENV, cfg, seeds=list(range(k)), total_steps=steps)
        done = sum(a.history["steps"][-1] for a in agents)
    return done / (time.perf_counter() - start)


def sb3(steps: int) -> float:
    import gymnasium as gym
    import torch
    from stable_baselines3 import DDPG
    from stable_baselines3.common.noise import NormalActionNoise

    torch.set_num_threads(1)
    env = gym.make(ENV)
    model = DDPG(
        "MlpPolicy",
        env,
        learning_rate=1e-4,
        buffer_size=30_000,
        learning_starts=1000,
        batch_size=16,
        tau=0.01,
        gamma=0.9,
        train_freq=1,
        gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
        policy_kwargs={"net_arch": [200, 200]},
        device="cpu",
        seed=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    rates: dict[str, list[float]] = {"Stable-Baselines3 DDPG": [], "ours, one agent": [], "ours, a stack of 5": []}
    for _ in range(args.rounds):
        rates["Stable-Baselines3 DDPG"].append(sb3(args.steps))
        rates["ours, one agent"].append(ours(args.steps, 1))
        rates["ours, a stack of 5"].append(ours(args.steps, 5))
    base = np.median(rates["Stable-Baselines3 DDPG"])
    print(f"env steps/s while learning, Fig. 6 set-up, median of {args.rounds} x {args.steps} steps, one thread")
    print(f"| {'learner':24s} | {'steps/s':>8s} | {'vs SB3':>6s} |")
    print(f"|{'-' * 26}|{'-' * 10}|{'-' * 8}|")
    for name, r in rates.items():
        print(f"| {name:24s} | {np.median(r):8.0f} | {np.median(r) / base:5.2f}x |")


if __name__ == "__main__":
    main()
