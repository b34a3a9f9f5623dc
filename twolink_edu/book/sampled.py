"""A3C and DPPO evaluated as they act in training (chapter 10): sampled actions beside the mean action.

An on-policy learner trains with actions drawn from its Gaussian policy; every run's recorded
evaluation scores the policy's mean instead (the deterministic policy, as for DDPG).  The two can
differ a great deal, so the claims about A3C read both.  Sampling is seeded (each run's seed), so
the numbers repeat on one machine; another CPU rounds a little differently and an episode near a
threshold can end the other way, so the scores are kept here, with where they were made, and a test
scores them again (exactly on the same platform, within rounding elsewhere).

``python -m twolink_edu.book.sampled --out FILE`` scores every committed A3C and DPPO run of a finished curve
(``fig6``, ``sound`` and, on the spatial arm, ``fig6_3d``); the shipped record is ``twolink_edu/results/sampled.json``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from twolink_edu.runs import RESULTS_DIR

SCHEMA = "twolink-edu/sampled/1"
FIGURES = ("fig6", "sound", "fig6_3d")
SAMPLED_LEARNERS = ("a3c", "ppo")


def key(run: Any) -> str:
    """``"fig6/A3C seed 0"``: how the record names a run."""
    return f"{run.meta['figure']}/{run.meta['curve']} seed {run.meta['seed']}"


def score(run: Any) -> dict[str, float]:
    """One on-policy run's agent acting as it trained (``a ~ pi(.|s)``, seeded by the run's seed) on its evaluation
    set: success rate and mean return."""
    from twolink_edu.evaluation import evaluate

    episodes = run.meta["evaluation"]["episodes"]
    found = evaluate(run.agent().sampling(int(run.meta["seed"])), run.env, episodes=episodes)
    return {"episodes": episodes, "success_rate": found.success_rate, "mean_return": found.mean_return,
            "finished": run.meta.get("finished")}  # fmt: skip


def on_policy_runs(results_dir: Any = None) -> list[Any]:
    """Every A3C and DPPO run of a finished curve of :data:`FIGURES` in ``results_dir`` (the committed runs)."""
    from twolink_edu import experiments

    results_dir = RESULTS_DIR if results_dir is None else results_dir
    return [
        run
        for figure in FIGURES
        for runs in experiments.complete(figure, results_dir).values()
        for run in runs
        if run.meta["learner"] in SAMPLED_LEARNERS
    ]


def measure(results_dir: Any = None) -> dict[str, Any]:
    """Score every on-policy run with sampled actions; the record :func:`read` reads."""
    from twolink_edu.runs import made_here

    return {
        "schema": SCHEMA,
        "how": "each run's final policy acting as in training (actions sampled from a generator seeded by the run's "
        "seed, clipped to the action bounds) on the run's evaluation set",
        "runs": {key(run): score(run) for run in on_policy_runs(results_dir)},
        "provenance": made_here(),
    }


def of(run: Any, record: dict[str, dict[str, Any]]) -> dict[str, Any] | None:
    """The record's score of ``run``, or None if it holds none of this very run (another one of the same name)."""
    found = record.get(key(run))
    return found if found is not None and found.get("finished") == run.meta.get("finished") else None


def read(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """The scores by run name (:func:`key`), from a record (the shipped one by default); a clear error if damaged."""
    from twolink_edu.files import read_record
    from twolink_edu.runs import RESULTS_DIR

    path = Path(RESULTS_DIR) / "sampled.json" if path is None else Path(path)
    remedy = f"python -m twolink_edu.book.sampled --out {path}"
    return read_record(path, SCHEMA, "record of sampled evaluations", remedy)["runs"]


def main(argv: list[str] | None = None) -> int:
    from twolink_edu.algos.loop import record_out
    from twolink_edu.files import write_record

    out = record_out(argv, "python -m twolink_edu.book.sampled", __doc__, "record", "sampled.json")
    record = measure()
    write_record(out, record)
    print(f"wrote {out} ({len(record['runs'])} runs)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
