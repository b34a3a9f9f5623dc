"""How close one DDPG learning step comes to the machine's own matrix-multiply speed.

Not a test: run it by hand, ``python benchmarks/ddpg_flops.py``, on an otherwise idle machine.
For the paper's two set-ups (Fig. 6: 2x200, batch 16; Fig. 7: 128-128-64-64 with LayerNorm,
batch 128) and stacks of K = 1, 3, 5 seeds (``ddpg.train_seeds``), it prints the time of one
learning step per agent (median of ``--rounds``), the floating-point operations of its matrix
products counted from the layer sizes, the GFLOP/s that makes, and two ratios measured in the
same run, on one thread:

* to float32 matmul at 1024 x 1024 (the machine's peak for large matrices), and
* to the step's own matrix products timed alone, back to back (the ceiling for these shapes),

and the share of the step that Adam takes (two optimiser steps over all parameters: work that
grows with the parameter count, not the batch, and that no matrix product does).

FLOPs counted: a forward pass of an MLP on a batch B is ``2 B sum_i n_i n_{i+1}`` (F); a
backward pass with parameter gradients is 2F (``dL/dW`` and ``dL/dx``), one for the input
gradient only is F.  A step is: target actor and target critic forward (F_a + F_c), critic
forward and backward (3 F_c), actor forward, critic forward, critic input gradient, actor
backward (F_a + F_c + F_c + 2 F_a): 4 F_a + 6 F_c in all.  LayerNorm, activations and Adam
are not counted (they are elementwise).
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"  # before NumPy loads: one thread, set deliberately
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import time

import gymnasium as gym
import numpy as np

import twolink_edu  # noqa: F401
from twolink_edu.algos import ddpg

SETUPS = {"Fig. 6 (2x200, batch 16)": ddpg.Config(), "Fig. 7 (128-128-64-64 LN, batch 128)": ddpg.Config.fig7()}


def median_time(fn, calls: int, rounds: int) -> float:
    """Median over ``rounds`` of the mean seconds per call of ``fn`` (after a warm-up)."""
    for _ in range(max(5, calls // 10)):
        fn()
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - start) / calls)
    return float(np.median(times))


def layer_shapes(sizes: list[int]) -> list[tuple[int, int]]:
    return list(zip(sizes[:-1], sizes[1:], strict=True))


def step_flops(cfg: ddpg.Config, obs_dim: int = 7, act_dim: int = 2) -> float:
    """Matrix-product FLOPs of one learning step (see the module docstring)."""
    hidden = list(cfg.hidden_sizes)

    def forward(sizes):
        return 2 * cfg.batch_size * sum(a * b for a, b in layer_shapes(sizes))

    f_a, f_c = forward([obs_dim, *hidden, act_dim]), forward([obs_dim + act_dim, *hidden, 1])
    return 4 * f_a + 6 * f_c


def step_matmuls(cfg: ddpg.Config, k: int, rng: np.random.Generator, obs_dim: int = 7, act_dim: int = 2):
    """The step's matrix products on random float32 data, as one callable (the ceiling for these shapes)."""
    hidden, b = list(cfg.hidden_sizes), cfg.batch_size
    lead = (k,) if k > 1 else ()
    products = []
    for sizes, forwards, backwards, input_only in (
        ([obs_dim, *hidden, act_dim], 2, 1, 0),  # actor: target and online forward, one backward
        ([obs_dim + act_dim, *hidden, 1], 3, 1, 1),  # critic: target, online twice; one backward, one dx only
    ):
        for n_in, n_out in layer_shapes(sizes):
            x = rng.standard_normal((*lead, b, n_in)).astype(np.float32)
            w = rng.standard_normal((*lead, n_in, n_out)).astype(np.float32)
            dy = rng.standard_normal((*lead, b, n_out)).astype(np.float32)
            xt, wt = x.swapaxes(-1, -2), w.swapaxes(-1, -2)
            products += [(x, w)] * forwards + [(xt, dy), (dy, wt)] * backwards + [(dy, wt)] * input_only

    def run():
        for p, q in products:
            np.matmul(p, q)

    return run


def filled_agent(cfg: ddpg.Config, k: int) -> ddpg.DDPG:
    env = gym.make("twolink_edu/Reach-v0")
    agent = ddpg.DDPG(7, env.action_space, cfg, list(range(k)) if k > 1 else 0)
    rng = np.random.default_rng(0)
    lead = (k,) if k > 1 else ()
    for _ in range(2000):
        agent.replay.add(
            rng.uniform(-1, 1, (*lead, 7)),
            rng.uniform(-1, 1, (*lead, 2)),
            rng.normal(size=lead),
            rng.uniform(-1, 1, (*lead, 7)),
            rng.random(lead) < 0.02,
        )
    return agent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--stacks", default="1,3,5", help="stack sizes K to measure (comma-separated)")
    args = parser.parse_args()
    ks = [int(k) for k in args.stacks.split(",")]
    rng = np.random.default_rng(0)
    big = rng.standard_normal((1024, 1024)).astype(np.float32)
    peak = 2 * 1024**3 / median_time(lambda: big @ big, 5, args.rounds) / 1e9
    print(f"numpy {np.__version__}, one thread; float32 matmul 1024x1024: {peak:.1f} GFLOP/s")
    header = (
        f"| {'set-up':38s} | {'K':>2s} | {'ms/step/agent':>13s} | {'MFLOP':>6s} | {'GFLOP/s':>7s} "
        f"| {'of 1024^2 peak':>14s} | {'of same shapes':>14s} | {'Adam share':>10s} |"
    )
    print(header)
    print("|" + "|".join("-" * (len(c) + 0) for c in header.split("|")[1:-1]) + "|")
    for name, cfg in SETUPS.items():
        flops = step_flops(cfg)
        for k in ks:
            agent = filled_agent(cfg, k)
            calls = max(20, int(0.3 / (flops * k / 20e9)))
            t_step = median_time(agent.learn, calls, args.rounds) / k
            t_mm = median_time(step_matmuls(cfg, k, rng), calls, args.rounds) / k
            grads = [np.ones_like(agent.actor.net.theta), np.ones_like(agent.critic.theta)]
            thetas = [agent.actor.net.theta.copy(), agent.critic.theta.copy()]
            opts = [agent.opt_actor, agent.opt_critic]

            def adam(opts=opts, thetas=thetas, grads=grads):
                for opt, theta, grad in zip(opts, thetas, grads, strict=True):
                    opt.step(theta, grad)

            t_adam = median_time(adam, calls, args.rounds) / k
            gflops = flops / t_step / 1e9
            print(
                f"| {name:38s} | {k:2d} | {t_step * 1e3:13.3f} | {flops / 1e6:6.1f} | {gflops:7.1f} "
                f"| {gflops / peak:14.0%} | {t_mm / t_step:14.0%} | {t_adam / t_step:10.0%} |"
            )


if __name__ == "__main__":
    main()
