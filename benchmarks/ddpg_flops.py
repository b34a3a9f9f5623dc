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
import copy
import time

import gymnasium as gym
import numpy as np

import twolink_edu  # noqa: F401
from twolink_edu.algos import ddpg
from twolink_edu.nn import Linear, ones, soft_update
from twolink_edu.optim import Adam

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


def layer_work(agent: ddpg.DDPG, k: int, rng: np.random.Generator):
    """The step's elementwise work inside the layers, on the agent's own layers and arrays of the step's shapes, as
    one callable: bias adds, activations and LayerNorm forward and backward (their row sums are matrix-vector
    products: counted here, not as products), the bias gradients' batch sums.  Per step: the actor forward twice
    (target, online) and backward once; the critic forward three times (target, loss, actor gradient) and backward
    twice (with parameter gradients, and for dQ/da only)."""
    lead, b = ((k,) if k > 1 else ()), agent.cfg.batch_size
    column_sum = ones(b, agent.critic.dtype)
    calls = []
    for net, forwards, backwards in ((agent.actor.net, 2, (True,)), (agent.critic, 3, (True, False))):
        x = rng.standard_normal((*lead, b, net.n_in)).astype(net.dtype)
        for layer, views in zip(net.layers, net.views(np.empty(net.shape, net.dtype)), strict=True):
            y, saved = layer.forward(x)
            dy = rng.standard_normal(y.shape).astype(net.dtype)
            if isinstance(layer, Linear):
                bias = layer.params["b"][..., None, :]
                calls += [lambda y=y, bias=bias: np.add(y, bias, out=y)] * forwards
                calls += [lambda dy=dy, g=views["b"]: np.matmul(column_sum, dy, out=g)] * sum(backwards)
            else:
                calls += [lambda layer=layer, x=x: layer.forward(x)] * forwards
                for params in backwards:
                    grads = views if params and layer.shapes else None
                    calls.append(lambda layer=layer, saved=saved, dy=dy, grads=grads: layer.backward(saved, dy, grads))
            x = y

    def run():
        for call in calls:
            call()

    return run


def parts(agent: ddpg.DDPG, cfg: ddpg.Config, k: int, rng: np.random.Generator) -> dict:
    """A learning step's parts, each a callable to time alone: the products, both Adam steps, both soft updates,
    the replay sample and the layers' elementwise work.  What the step takes beyond their sum is the glue between
    them (concatenations, the loss, the action map, array views) and Python's own time."""
    grads = [np.ones_like(agent.actor.net.theta), np.ones_like(agent.critic.theta)]
    thetas = [agent.actor.net.theta.copy(), agent.critic.theta.copy()]
    opts = [copy.deepcopy(agent.opt_actor), copy.deepcopy(agent.opt_critic)]  # the agent's own stay as they are
    targets = [agent.actor_target.theta.copy(), agent.critic_target.theta.copy()]

    def adam():
        for opt, theta, grad in zip(opts, thetas, grads, strict=True):
            opt.step(theta, grad)

    def soft_updates():
        for target, theta in zip(targets, thetas, strict=True):
            soft_update(target, theta, cfg.tau)

    return {
        "products": step_matmuls(cfg, k, rng),
        "Adam x2": adam,
        "soft updates x2": soft_updates,
        "replay sample": agent.sample,
        "layers' elementwise": layer_work(agent, k, rng),
    }


class Float32BiasAdam(Adam):
    """Adam with its bias corrections folded into the step size and epsilon as weak Python floats (Kingma and Ba's
    "more efficient" order): 12 float32 passes instead of 13, one of which computes in float64.  Other rounding: not
    in the package (its committed runs were trained with :class:`~twolink_edu.optim.Adam`)."""

    def _update(self, theta: np.ndarray, grad: np.ndarray, t: int) -> None:
        m, v = self.slots
        buf = self._scratch
        m *= self.beta1
        np.multiply(grad, 1.0 - self.beta1, out=buf)
        m += buf
        v *= self.beta2
        np.multiply(grad, grad, out=buf)
        buf *= 1.0 - self.beta2
        v += buf
        root = float(np.sqrt(1.0 - self.beta2**t))
        np.sqrt(v, out=buf)
        buf += self.eps * root
        np.divide(m, buf, out=buf)
        buf *= self.lr * root / (1.0 - self.beta1**t)
        theta -= buf


def variants(cfg: ddpg.Config, k: int, calls: int, rounds: int) -> dict[str, tuple[float, float]]:
    """Changes the package does not make, each timed against what it does in alternating rounds (median µs per
    agent): the learning step with :class:`Float32BiasAdam` (other rounding), and both Adam steps as one call over
    one contiguous array (the same arithmetic, but DDPG takes the actor's gradient through the critic after the
    critic's step, so its two steps cannot be one)."""
    agents = [filled_agent(cfg, k), filled_agent(cfg, k)]
    for opt in (agents[1].opt_actor, agents[1].opt_critic):
        opt.__class__ = Float32BiasAdam
    n_a, n_c = agents[0].actor.net.size, agents[0].critic.size
    lead = (k,) if k > 1 else ()
    two = [Adam(n, dtype=np.float32, agents=k if k > 1 else None) for n in (n_a, n_c)]
    one = Adam(n_a + n_c, dtype=np.float32, agents=k if k > 1 else None)
    arrays = [np.ones((*lead, n), np.float32) for n in (n_a, n_c, n_a + n_c)]

    def separate():
        two[0].step(arrays[0], arrays[0] * 0.5)
        two[1].step(arrays[1], arrays[1] * 0.5)

    def joint():
        one.step(arrays[2], arrays[2] * 0.5)

    pairs = {"step, Adam in float32": (agents[0].learn, agents[1].learn), "Adam x2 as one call": (separate, joint)}
    out = {}
    for name, (ours, other) in pairs.items():
        times = [[], []]
        for _ in range(rounds):
            for i, fn in enumerate((ours, other)):
                times[i].append(median_time(fn, calls, 1) / k)
        out[name] = (float(np.median(times[0])), float(np.median(times[1])))
    return out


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
    split = []
    for name, cfg in SETUPS.items():
        flops = step_flops(cfg)
        for k in ks:
            agent = filled_agent(cfg, k)
            calls = max(20, int(0.3 / (flops * k / 20e9)))
            t_step = median_time(agent.learn, calls, args.rounds) / k
            times = {part: median_time(fn, calls, args.rounds) / k for part, fn in parts(agent, cfg, k, rng).items()}
            gflops = flops / t_step / 1e9
            print(
                f"| {name:38s} | {k:2d} | {t_step * 1e3:13.3f} | {flops / 1e6:6.1f} | {gflops:7.1f} "
                f"| {gflops / peak:14.0%} | {times['products'] / t_step:14.0%} | {times['Adam x2'] / t_step:10.0%} |"
            )
            split.append((name, k, t_step, times, variants(cfg, k, calls, args.rounds)))
    print("\nWhere a step's time goes (µs per agent; each part timed alone, median; rest: the step minus the parts)")
    names = list(split[0][3])
    header = f"| {'set-up':38s} | {'K':>2s} | {'step':>6s} | " + " | ".join(f"{n:>10s}" for n in names)
    header += f" | {'rest':>6s} | {'floor':>6s} | {'step/floor':>10s} |"
    print(header)
    print("|" + "|".join("-" * len(c) for c in header.split("|")[1:-1]) + "|")
    for name, k, t_step, times, _ in split:
        floor = sum(times.values())
        cells = " | ".join(f"{times[n] * 1e6:{max(10, len(n))}.0f}" for n in names)
        print(
            f"| {name:38s} | {k:2d} | {t_step * 1e6:6.0f} | {cells} | {(t_step - floor) * 1e6:6.0f} "
            f"| {floor * 1e6:6.0f} | {t_step / floor:10.2f} |"
        )
    print(
        "\nWhat changes the package does not make would buy (µs per agent, median of alternating rounds): the step"
        "\nwith Adam's bias corrections in float32 (other rounding), both Adam steps as one call (not DDPG's order)"
    )
    header = f"| {'set-up':38s} | {'K':>2s} | {'step':>6s} | {'Adam in float32':>15s} "
    header += f"| {'Adam x2':>7s} | {'as one call':>11s} |"
    print(header)
    print("|" + "|".join("-" * len(c) for c in header.split("|")[1:-1]) + "|")
    for name, k, _, _, v in split:
        (step, step32), (two, one) = v["step, Adam in float32"], v["Adam x2 as one call"]
        faster32 = f"{step32 * 1e6:.0f} ({step32 / step - 1:+.0%})"
        joint = f"{one * 1e6:.0f} ({one / two - 1:+.0%})"
        print(f"| {name:38s} | {k:2d} | {step * 1e6:6.0f} | {faster32:>15s} | {two * 1e6:7.0f} | {joint:>11s} |")


if __name__ == "__main__":
    main()
