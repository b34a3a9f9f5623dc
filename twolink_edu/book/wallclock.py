"""How far the wall-clock verdict rests on one CPU (chapter 10): where it turns, and what each measurement gives.

"A3C trains fastest in wall-clock time" is judged on each committed run's env steps to a level at its learner's
cost per env step (:mod:`twolink_edu.timing`).  The steps do not depend on the machine; the costs do, and the
verdict depends only on their ratios: A3C's cost per step over DDPG's, and over DPPO's.  So the verdict is stated
here over every measurement of the costs, with its sensitivity:

* :func:`turns` -- for each learner A3C is compared with, the factors of that cost ratio (1: the ratio in the
  shipped ``timing.json``) between which the comparison holds, is inconclusive, or does not hold;
* :func:`measurements` -- each measurement of the costs (the controlled timing, and the committed Fig. 6 runs' own
  times on the machine that trained them, :func:`~twolink_edu.timing.from_runs`): its CPU, its costs, its factors,
  and the verdict it gives.

``python -m twolink_edu.book.wallclock --out FILE`` writes both as a record (the shipped one:
``twolink_edu/results/wallclock.json``), which chapter 10 prints; a test keeps it equal to what the committed runs and
the shipped timing give.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from twolink_edu.book.verdicts import CLAIMS, READINGS, Context, SmallerInSeconds, Summaries, smaller

SCHEMA = "twolink-edu/wallclock/1"
SHIPPED = "wallclock.json"
CLAIM = next(c for c in CLAIMS if c.text == "A3C trains fastest in wall-clock time.")
"""The claim whose verdict rests on the costs per env step."""


def _name(key: str) -> str:
    return key.split("/")[1]  # "fig6/DDPG" -> "DDPG"


def turns(reading: SmallerInSeconds, s: Summaries, ctx: Context) -> dict[str, list[tuple[float, float, str]]]:
    """For each curve ``reading`` compares A3C with: ``[(from, to, state), ...]``, the factors of the ratio of A3C's
    cost per env step to that curve's (1: the ratio in ``ctx.timing``) between which the comparison has each state,
    from 0 to infinity.

    The rank test reads only the order of the seeds' seconds, so a state can change only where a factor makes an
    A3C seed's seconds equal another curve's seed's: the state is found once between each two such factors.
    """
    first = reading.values(s, ctx, reading.first)
    out = {}
    for key in reading.others:
        other = reading.values(s, ctx, key)
        at = sorted({b / a for a in first.values for b in other.values if a > 0 and np.isfinite(b / a)})
        probes = [at[0] / 2, *(np.sqrt(x * y) for x, y in zip(at, at[1:], strict=False)), 2 * at[-1]]
        segments: list[tuple[float, float, str]] = []
        for low, high, f in zip([0.0, *at], [*at, np.inf], probes, strict=True):
            state = smaller(first.scaled(f), other)
            if segments and segments[-1][2] == state:
                segments[-1] = (segments[-1][0], high, state)
            else:
                segments.append((low, high, state))
        out[key] = segments
    return out


def factors(record: Mapping[str, Any], reference: Mapping[str, Any], reading: SmallerInSeconds) -> dict[str, float]:
    """Per curve compared with A3C: A3C's cost per env step over that curve's in ``record``, as a factor of the same
    ratio in ``reference``."""
    from twolink_edu.timing import per_step

    def ratio(r: Mapping[str, Any], key: str) -> float:
        return per_step(r, _name(reading.first)) / per_step(r, _name(key))

    return {key: ratio(record, key) / ratio(reference, key) for key in reading.others}


def state_at(segments: list[tuple[float, float, str]], factor: float) -> str:
    """The state of a comparison at ``factor`` (on a boundary: the state above it)."""
    return next(state for low, high, state in segments if low <= factor < high)


def measurements(s: Summaries, ctx: Context, records: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Each measurement of the costs (name -> timing record): its CPU, costs per env step (µs), factors against
    ``ctx.timing`` and the verdict of each reading of the claim on it."""
    from twolink_edu.timing import CURVES, per_step

    out = []
    for name, record in records.items():
        made = record["provenance"]
        judged = replace(ctx, timing=record)
        out.append({
            "name": name,
            "how": record["how"],
            "cpu": made["platform"]["cpu"],
            "git_commit": made.get("git_commit"),
            "git_dirty": made.get("git_dirty"),
            "cost_us": {c: 1e6 * per_step(record, c) for c in CURVES},
            "factors": factors(record, ctx.timing, CLAIM.by_success),
            "verdicts": {r: reading.measure(s, judged).state for r, reading in CLAIM.readings.items()},
        })  # fmt: skip
    return out


def sensitivity(s: Summaries, ctx: Context, records: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The record :func:`lines` prints: the claim's turning factors under each reading, and each measurement."""
    from twolink_edu.runs import made_here

    def jsonable(segments):
        return [[low, None if np.isinf(high) else high, state] for low, high, state in segments]

    return {
        "schema": SCHEMA,
        "claim": CLAIM.text,
        "reference": "the shipped controlled timing (timing.json)",
        "turns": {
            r: {k: jsonable(v) for k, v in turns(reading, s, ctx).items()} for r, reading in CLAIM.readings.items()
        },
        "measurements": measurements(s, ctx, records),
        "provenance": made_here(),
    }


def shipped_records(runs: Mapping[str, list[Any]]) -> dict[str, dict[str, Any]]:
    """The measurements judged: the shipped controlled timing, and the committed Fig. 6 runs' own times (``runs``:
    their stored runs by curve)."""
    from twolink_edu import timing

    return {
        "controlled timing (timing.json)": timing.read(),
        "the committed Fig. 6 runs' own times": timing.from_runs(runs),
    }


def _segments_text(segments: list) -> str:
    parts = []
    for low, high, state in segments:
        if not low:
            parts.append(f"{state} below {high:.2f}×")
        elif high is None:
            parts.append(f"{state} above {low:.2f}×")
        else:
            parts.append(f"{state} from {low:.2f}× to {high:.2f}×")
    return ", ".join(parts)


def overall(record: Mapping[str, Any]) -> dict[str, str]:
    """Each reading's verdict over every measurement: their one state, or "depends on the CPU" where they differ."""
    found = {r: {m["verdicts"][r] for m in record["measurements"]} for r in record["turns"]}
    return {r: states.pop() if len(states) == 1 else "depends on the CPU" for r, states in found.items()}


def lines(record: Mapping[str, Any]) -> list[str]:
    """The record in words: the verdict over every measurement, where each reading turns, then each measurement's
    costs, factors and verdicts."""
    cpus = ", ".join(dict.fromkeys(m["cpu"] for m in record["measurements"]))
    verdict = "; ".join(f"{READINGS[r]} {state}" for r, state in overall(record).items())
    out = [f"over the {len(record['measurements'])} measurements of the costs per env step ({cpus}): {verdict}"]
    for r, by in record["turns"].items():
        each = "; ".join(f"against {_name(k)}: {_segments_text(v)}" for k, v in by.items())
        out.append(f"{READINGS[r]}, by the factor of A3C's cost per env step over the other learner's (1 = the ratio "
                   f"in timing.json): {each}")  # fmt: skip
    for m in record["measurements"]:
        costs = ", ".join(f"{c} {v:.0f} µs" for c, v in m["cost_us"].items())
        f = ", ".join(f"{f:.2f}× against {_name(k)}" for k, f in m["factors"].items())
        made = "" if m["git_dirty"] is None else ", from a tree with uncommitted changes" * bool(m["git_dirty"])
        verdict = "; ".join(f"{READINGS[r]} {state}" for r, state in m["verdicts"].items())
        out.append(f"{m['name']} (on {m['cpu']}, commit {str(m['git_commit'])[:7]}{made}): per env step {costs}; "
                   f"factors {f}: {verdict}")  # fmt: skip
    return out


def read(path: str | Path | None = None) -> dict[str, Any]:
    """The sensitivity record (by default the shipped one); a clear error if it is missing or not one."""
    from twolink_edu.files import read_record
    from twolink_edu.runs import RESULTS_DIR

    path = Path(RESULTS_DIR) / SHIPPED if path is None else Path(path)
    remedy = f"python -m twolink_edu.book.wallclock --out {path}"
    return read_record(path, SCHEMA, "wall-clock sensitivity record", remedy)


def main(argv: list[str] | None = None) -> int:
    from twolink_edu import experiments, timing
    from twolink_edu.algos.loop import record_out
    from twolink_edu.book.verdicts import paper_summaries
    from twolink_edu.files import write_record

    out = record_out(
        argv, "python -m twolink_edu.book.wallclock", __doc__, "wall-clock sensitivity record", "wallclock.json"
    )
    try:
        ctx = Context({}, timing.read())
    except ValueError as err:
        raise SystemExit(f"error: {err}") from None
    record = sensitivity(paper_summaries(), ctx, shipped_records(experiments.stored_runs("fig6")))
    write_record(out, record)
    print("\n".join(lines(record)))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
