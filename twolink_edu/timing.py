"""Controlled timings (chapter 10): each Fig. 6 learner trained alone and timed, to judge "A3C trains fastest".

The seconds a stored run records depend on how it was trained: a DDPG or DPPO run's are its share
of a five-seed stack, and a run trained beside other work is slower by whatever the machine was
doing.  Such seconds cannot carry a claim about speed.  This module measures each learner's
**cost per env step** under controlled conditions instead:

* each learner of Fig. 6, with its own config, trains **alone** (one seed, no stack) for a fixed
  number of env steps from the start of a run, on a machine with nothing else running;
* the learners are **interleaved** (DDPG, A3C, DPPO, then again in a rotated order), ``repeats``
  times, so a slow spell of the machine falls on all of them;
* each timing keeps **wall seconds and core-seconds** (CPU time of this process and of the worker
  processes it started: A3C and DPPO use two) and the load average before and after.

The wall-clock claim then reads each stored run's own env steps (its history's ``steps``, which
the machine does not change) at the episode where it reached a level, at the median cost per step
measured here: :func:`seconds_at`.

Run ``python -m twolink_edu.timing --out FILE`` on an idle machine; the shipped measurement is
``twolink_edu/results/timing.json``.  ``--figure fig6_3d`` times the same learners on the spatial arm (chapter 11;
shipped as ``timing_3d.json``).  The timer warns when the load average says other work is running; it does not wait
for it to fall.

A cost per step depends on the CPU.  The committed runs' own histories give a second measurement, on the machine that
trained them: :func:`from_runs` reads the stretches where a learner trained alone.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA = "twolink-edu/timing/1"
CURVES = ("DDPG", "A3C", "DPPO")
"""The learners of Fig. 6, timed with their Fig. 6 configs."""
STEPS = {"DDPG": 40_000, "A3C": 250_000, "DPPO": 200_000}
"""Env steps per timing: about as many as each learner needs to reach 90% success (DDPG, A3C) or more."""
SEED = 0


FIGURES = ("fig6", "fig6_3d")
"""Whose learners can be timed: Fig. 6's on the planar arm (the shipped ``timing.json``), or on the spatial arm
(``timing_3d.json``, chapter 11)."""


def time_alone(curve: str, steps: int, seed: int = SEED, figure: str = "fig6") -> dict[str, float]:
    """Train ``curve`` of Fig. 6 (of ``figure``: ``"fig6_3d"`` on the spatial arm) alone for ``steps`` env steps; its
    wall seconds, core-seconds and steps done."""
    from twolink_edu.experiments import EXPERIMENTS

    spec = EXPERIMENTS[figure][curve]
    load = os.getloadavg()[0]
    before, start = os.times(), time.perf_counter()
    agent = spec.learner.train(spec.env, spec.cfg, seed=seed, total_steps=steps)
    wall, after = time.perf_counter() - start, os.times()
    cpu = sum(after[:4]) - sum(before[:4])  # user and system time, of this process and its finished children
    return {
        "curve": curve,
        "steps": int(agent.history["steps"][-1]),
        "wall_s": wall,
        "core_s": cpu,
        "load_before": load,
        "load_after": os.getloadavg()[0],
    }


def measure(
    repeats: int = 3, steps: dict[str, int] | None = None, seed: int = SEED, report=print, figure: str = "fig6"
) -> dict[str, Any]:
    """Time each learner ``repeats`` times, interleaved in rotated orders; the record :func:`seconds_at` reads."""
    from twolink_edu.experiments import EXPERIMENTS
    from twolink_edu.runs import made_here

    steps = dict(STEPS if steps is None else steps)
    timings, cores = [], os.cpu_count() or 1
    for r in range(repeats):
        for curve in CURVES[r % len(CURVES) :] + CURVES[: r % len(CURVES)]:
            if (load := os.getloadavg()[0]) > 0.75 * cores + (1.5 if timings else 0):  # after a timing: its own load
                report(f"warning: the load average is {load:.1f} on {cores} cores: other work is running, so these "
                       "timings are not controlled (the record keeps the load of each)")  # fmt: skip
            timings.append({"repeat": r, **time_alone(curve, steps[curve], seed, figure)})
            t = timings[-1]
            report(f"repeat {r}: {curve:4s} {t['steps']} steps in {t['wall_s']:.1f} s ({t['core_s']:.1f} core-s)")
    return {
        "schema": SCHEMA,
        "figure": figure,
        "how": (
            f"each Fig. 6 learner trained alone on {EXPERIMENTS[figure]['DDPG'].env} (seed {seed}, its Fig. 6 config) "
            "for a fixed number of env steps from "
            f"the start of a run, {repeats} repeat{'s' * (repeats != 1)} interleaved in rotated orders, on a machine "
            "meant to be otherwise idle (the load average before and after each timing is kept); wall seconds by "
            "time.perf_counter, core-seconds by os.times (this process and its worker processes)"
        ),
        "steps": steps,  # asked for; each timing keeps the steps done (a learner stops at the end of an episode)
        "timings": timings,
        "provenance": made_here(),
    }


SHIPPED = {"fig6": "timing.json", "fig6_3d": "timing_3d.json"}
"""The shipped record of each figure's timings, in the package's results."""


def read(path: str | Path | None = None, figure: str = "fig6") -> dict[str, Any]:
    """A timing record (by default the shipped one of ``figure``); a clear error if it is missing or not one."""
    from twolink_edu.files import read_record
    from twolink_edu.runs import RESULTS_DIR

    path = Path(RESULTS_DIR) / SHIPPED[figure] if path is None else Path(path)
    remedy = f"python -m twolink_edu.timing --out {path}" + ("" if figure == "fig6" else f" --figure {figure}")
    return read_record(path, SCHEMA, "timing record", remedy)


def per_step(record: dict[str, Any], curve: str, what: str = "wall_s") -> float:
    """The median over repeats of ``curve``'s seconds (``wall_s``) or core-seconds (``core_s``) per env step (NaN if
    the record did not measure ``what``: :func:`from_runs` has no core-seconds)."""
    mine = [t for t in record["timings"] if t["curve"] == curve]
    if not mine:
        raise ValueError(f"the timing record has no timings of {curve!r}")
    found = [t[what] / t["steps"] for t in mine if t.get(what) is not None]
    return float(np.median(found)) if found else float("nan")


def from_runs(runs: Mapping[str, list[Any]], figure: str = "fig6") -> dict[str, Any]:
    """A timing record (as :func:`measure` makes) from stored runs' own histories, by curve: the wall seconds per env
    step of each stretch where a learner trained alone, on the machine that trained the runs.

    A run trained alone gives its whole run (its history's last ``wall_time`` over its last ``steps``).  A stack of
    seeds gives the stretch after all its other seeds had finished: its last seed then trains alone, and its
    history's ``wall_time`` (a seed's share of the stack's time) is the whole time.  Not controlled: no run records
    what else the machine was doing, nor its core-seconds (``core_s`` is None).
    """
    timings: list[dict[str, Any]] = []
    for curve, stored in runs.items():
        stacks: dict[tuple, list[Any]] = {}
        for r in stored:
            trained = r.meta["provenance"].get("trained_with")
            if trained == "alone":
                timings.append({"curve": curve, "seeds": [r.meta["seed"]], "stretch": "the whole run",
                                "steps": int(r.history["steps"][-1]), "wall_s": float(r.history["wall_time"][-1]),
                                "core_s": None})  # fmt: skip
            elif isinstance(trained, dict):
                stacks.setdefault(tuple(trained["seeds"]), []).append(r)
        for seeds, stack in stacks.items():
            if len(stack) != len(seeds) or len(stack) < 2:
                continue  # a stack not all stored: when its last seed trained alone is not known
            ends = sorted(float(r.history["steps"][-1]) for r in stack)
            last = max(stack, key=lambda r: r.history["steps"][-1])
            steps, wall = np.asarray(last.history["steps"]), np.asarray(last.history["wall_time"])
            i = int(np.searchsorted(steps, ends[-2]))  # the first episode to end once the others had finished
            if steps[-1] > steps[i]:
                timings.append({"curve": curve, "seeds": list(seeds), "stretch": f"seed {last.meta['seed']} alone, "
                                f"after the stack's other seeds finished", "steps": int(steps[-1] - steps[i]),
                                "wall_s": float(wall[-1] - wall[i]), "core_s": None})  # fmt: skip
    first = next(r for stored in runs.values() for r in stored)
    return {
        "schema": SCHEMA,
        "figure": figure,
        "how": (
            "the committed runs' own histories: the wall seconds per env step of each stretch where a learner "
            "trained alone (a run trained alone: its whole run; a stack of seeds: its last seed, after the others "
            "had finished), on the machine that trained them; not controlled (what else ran is not recorded)"
        ),
        "timings": timings,
        "provenance": {k: v for k, v in first.meta["provenance"].items() if k != "trained_with"},
    }


def seconds_at(steps: float, record: dict[str, Any], curve: str, what: str = "wall_s") -> float:
    """Controlled seconds (or core-seconds) ``curve`` alone takes for ``steps`` env steps (NaN stays NaN)."""
    return float(steps) * per_step(record, curve, what)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m twolink_edu.timing", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="the JSON file to write (e.g. timing.json)")
    parser.add_argument("--repeats", type=int, default=3, help="timings of each learner (default 3)")
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every learner's env steps (default 1)")
    parser.add_argument("--figure", choices=FIGURES, default="fig6",
                        help="fig6: the learners on the planar arm (default); fig6_3d: on the spatial arm")  # fmt: skip
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.scale > 0:
        parser.error("--repeats must be at least 1 and --scale positive")
    from twolink_edu.algos.loop import check_writable
    from twolink_edu.files import write_record

    try:
        check_writable(args.out, "timing record", "timing.json")
    except ValueError as err:
        parser.exit(2, f"error: {err}\n")
    record = measure(args.repeats, {c: max(1, round(n * args.scale)) for c, n in STEPS.items()}, figure=args.figure)
    write_record(args.out, record)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
