"""Chapter 10's figure and table of the "abrupt" criterion: each seed's largest late rise against gradual learning's,
and how often the criterion flags simulated curves whose shape is known.

For every seed of a curve, the share of its whole rise that its largest late 100-episode rise makes
(:func:`~twolink_edu.curves.late_rise`), beside the same statistic of the resamples that learn gradually with the
seed's own noise (:func:`~twolink_edu.stats.gradual_null`).  A seed is abrupt where its mark lies to the right of
almost all of its resamples.  The simulation (``benchmarks/abrupt_null.py``, its committed record
``results/abrupt_null.json``) runs the same criterion on curves that learn gradually and on curves that jump.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from twolink_edu.book.canvas import new_figure
from twolink_edu.curves import NULL_RESAMPLES, gradual_shares, late_rise
from twolink_edu.runs import RESULTS_DIR, StoredRun

SCHEMA = "twolink_edu.abrupt_null/1"
SIMULATION = "abrupt_null.json"
"""The committed record of ``benchmarks/abrupt_null.py``, in the package's results."""


def abrupt_null_figure(runs: list[StoredRun], name: str = "DPPO") -> Figure:
    """Per seed (a row each) and per field (return, success rate): the gradual resamples' shares and the seed's."""
    fig = new_figure((7.0, 1.3 + 1.1 * len(runs)))
    axes = fig.subplots(len(runs), 2, sharex=True, squeeze=False)
    for i, run in enumerate(runs):
        seed = int(run.meta["seed"])
        for j, field in enumerate(("return", "success")):
            ax = axes[i, j]
            null = gradual_shares(run.history, field, seed)  # the verdict's own resamples
            share, end = late_rise(run.history, field)
            ax.hist(100 * null, bins=np.arange(0, 101, 2.5), color="0.7")
            ax.axvline(100 * share, color="C3", lw=2)
            ax.text(0.98, 0.9, f"seed {seed}: {100 * share:.0f}% at {end:.0f}", transform=ax.transAxes,
                    ha="right", va="top", fontsize=7)  # fmt: skip
            ax.set_yticks([])
            if i == 0:
                ax.set_title(f"{name}, {'return' if field == 'return' else 'success rate'}", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("largest late 100-episode rise, % of the whole rise")
    fig.suptitle(f"grey: {NULL_RESAMPLES} gradual resamples of each seed; red: the seed itself", fontsize=9)
    return fig


def read_simulation(path: str | Path | None = None) -> dict[str, Any]:
    """The record of ``benchmarks/abrupt_null.py`` (by default the committed one); a clear error if it is not one."""
    from twolink_edu.files import read_record

    path = Path(RESULTS_DIR) / SIMULATION if path is None else Path(path)
    remedy = f"python benchmarks/abrupt_null.py --out {path}"
    return read_record(path, SCHEMA, "simulation of the abrupt criterion", remedy)


def simulation_table(record: dict[str, Any]) -> str:
    """The simulation as a Markdown table: per scenario, the share of seeds flagged and of 5-seed sets that hold."""
    c = record["config"]
    (lo, hi), sets = c["window"], f"{c['set_size']}-seed sets where the claim holds (at least {c['holds_from']} abrupt)"
    rows = [
        f"| scenario | kind | seeds flagged (p <= {c['alpha']:g}) | abrupt within {lo:g}-{hi:g} | {sets} |",
        "|---|---|---|---|---|",
    ]
    for r in record["rows"]:
        rows.append(f"| {r['scenario']} | {r['kind']} | {100 * r['flagged']:.1f}% | {100 * r['abrupt']:.1f}% "
                    f"| {100 * r['holds']:.1f}% of {r['sets']} |")  # fmt: skip
    return "\n".join(rows)
