"""How often the "abrupt" criterion flags curves whose shape is known: gradual ones (it should not) and jumps.

Not a test: run it by hand, ``python benchmarks/abrupt_null.py``; it writes its record, with its config, seed and
provenance, to ``twolink_edu/results/abrupt_null.json`` (``--out``), which chapter 10 prints.  Each scenario is a
learning curve of 2000 episodes rising from 0 to 1 plus noise like the committed DPPO runs' (Gaussian with a standard
deviation of half the rise, as the return's residuals; or 0/1 episodes, as success).  Every seed is judged as a
committed run is (:func:`~twolink_edu.curves.rise_of`, :class:`~twolink_edu.book.verdicts.AbruptRise`): the share
of seeds whose rise is significant, the share abrupt within the claim's window, and the share of disjoint 5-seed
sets in which the claim holds.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np

from twolink_edu import stats
from twolink_edu.book.fig_verdicts import SCHEMA, SIMULATION, simulation_table
from twolink_edu.book.verdicts import SEEDS, AbruptRise
from twolink_edu.curves import NULL_RESAMPLES, RISE, rise_of
from twolink_edu.files import write_record
from twolink_edu.runs import RESULTS_DIR, made_here

EPISODES, NOISE, JUMP_AT = 2000, 0.5, 500
t = np.arange(EPISODES, dtype=float)


def exponential(onset: float = 0.0, tau: float = 300.0) -> np.ndarray:
    """An exponential approach from 0 to 1 that starts at episode ``onset``."""
    return 1 - np.exp(-np.clip(t - onset, 0, None) / tau)


def logistic(at_10: float, at_90: float) -> np.ndarray:
    """An S-shaped curve from 0 to 1, at 10% at episode ``at_10`` and 90% at ``at_90``."""
    return 1 / (1 + np.exp(-(t - (at_10 + at_90) / 2) * 2 * np.log(9) / (at_90 - at_10)))


def jump(size: float) -> np.ndarray:
    """``size`` of the rise as a step at episode JUMP_AT, the rest the exponential approach from episode 0."""
    return (1 - size) * exponential() + size * (t >= JUMP_AT)


def gaussian(level: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    return level + NOISE * rng.standard_normal(EPISODES)


def ar1(level: np.ndarray, rng: np.random.Generator, phi: float = 0.5) -> np.ndarray:
    """Gaussian noise of the same spread, each episode's correlated with the last one's by ``phi``."""
    e = NOISE * rng.standard_normal(EPISODES)
    e[1:] *= np.sqrt(1 - phi**2)
    for i in range(1, EPISODES):
        e[i] += phi * e[i - 1]
    return level + e


def bernoulli(level: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """0/1 episodes succeeding with a chance from 5% to 85% as the level goes from 0 to 1."""
    return (rng.random(EPISODES) < 0.05 + 0.8 * level).astype(float)


SCENARIOS: dict[str, tuple[str, np.ndarray, Callable]] = {
    "exponential from episode 0 (time constant 300)": ("gradual", exponential(), gaussian),
    "linear ramp over 2000 episodes": ("gradual", t / EPISODES, gaussian),
    "exponential from episode 200 (time constant 400)": ("gradual", exponential(200, 400), gaussian),
    "logistic, 10% to 90% over episodes 270-930": ("gradual", logistic(270, 930), gaussian),
    "exponential from episode 0, AR(1) noise phi = 0.5": ("gradual", exponential(), ar1),
    "exponential from episode 0, AR(1) noise phi = 0.9": ("gradual", exponential(), partial(ar1, phi=0.9)),
    "logistic 270-930, 0/1 success episodes": ("gradual", logistic(270, 930), bernoulli),
    **{f"jump of {s:g} of the rise at episode {JUMP_AT}": ("jump", jump(s), gaussian) for s in (0.2, 0.3, 0.5)},
    f"jump of 0.3 at episode {JUMP_AT}, 0/1 success episodes": ("jump", jump(0.3), bernoulli),
    **{
        f"jump of 0.5 at episode {JUMP_AT}, AR(1) noise phi = {phi:g}": ("jump", jump(0.5), partial(ar1, phi=phi))
        for phi in (0.5, 0.7, 0.9)
    },
}
"""Each scenario: its kind, its noise-free level per episode and the noise added to it."""


def simulate(seeds: int, seed: int, report=print) -> dict:
    """Judge ``seeds`` curves of every scenario; the record :func:`~twolink_edu.book.fig_verdicts.simulation_table`
    prints."""
    criterion, made = AbruptRise("simulated", "return"), made_here()  # the checkout as it starts
    rows, start = [], time.perf_counter()
    for i, (name, (kind, level, noise)) in enumerate(SCENARIOS.items()):
        began = time.perf_counter()
        rises = [rise_of(noise(level, np.random.default_rng([seed, i, s])), np.random.default_rng([seed, i, s, 1]))
                 for s in range(seeds)]  # fmt: skip
        abrupt = np.array([criterion.abrupt(r) for r in rises])
        sets = abrupt[: seeds // SEEDS * SEEDS].reshape(-1, SEEDS).sum(axis=1)
        rows.append({
            "scenario": name,
            "kind": kind,
            "noise_free_share": float(stats.largest_rise(stats.moving_means(level, RISE["window"]), **RISE)[0]),
            "flagged": float(np.mean([r.p <= criterion.p for r in rises])),
            "abrupt": float(abrupt.mean()),
            "holds": float(np.mean(sets >= criterion.holds_from)) if len(sets) else float("nan"),
            "sets": len(sets),
            "seconds": time.perf_counter() - began,
        })  # fmt: skip
        r = rows[-1]
        report(f"{name}: {100 * r['flagged']:.1f}% flagged, holds in {100 * r['holds']:.1f}% ({r['seconds']:.0f} s)")
    return {
        "schema": SCHEMA,
        "config": {
            "episodes": EPISODES,
            "seeds": seeds,
            "resamples": NULL_RESAMPLES,
            "noise": f"Gaussian, standard deviation {NOISE:g} of the rise; or 0/1 episodes at 5% to 85%",
            "rise": RISE,
            "gradual_most": stats.GRADUAL_MOST,
            "block": stats.BLOCK,
            "alpha": criterion.p,
            "window": list(criterion.window),
            "set_size": SEEDS,
            "holds_from": criterion.holds_from,
        },
        "seed": seed,
        "rows": rows,
        "seconds": time.perf_counter() - start,
        "command": "python benchmarks/abrupt_null.py " + " ".join(sys.argv[1:]),
        "provenance": made,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=500, help="simulated seeds per scenario (default 500)")
    parser.add_argument("--seed", type=int, default=0, help="the simulation's seed (default 0)")
    parser.add_argument("--out", default=str(Path(RESULTS_DIR) / SIMULATION), help="the JSON record to write")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        print(f"error: --seeds must be at least 1, got {args.seeds}", file=sys.stderr)
        return 2
    record = simulate(args.seeds, args.seed)
    write_record(args.out, record)
    print(simulation_table(record))
    print(f"{args.seeds} seeds per scenario in {record['seconds']:.0f} s; written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
