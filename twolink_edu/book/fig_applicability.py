""" "Stronger applicability" (chapter 10): traditional control and DDPG on arms that differ from the nominal model.

The IK controller computes its joint targets from the nominal model (links of 100, a kinematic
arm).  On an arm whose true links are ``100 + e`` and ``100 - e`` it aims at the wrong angles; the
task-space controller closes its loop on the measured tip, so the same wrong model only bends its
path; a learned policy has no model to be wrong about, only the arm it was trained on.  Four
policies on each arm:

* the IK controller and the task-space controller, both with the nominal model;
* DDPG trained on the nominal arm (the committed Fig. 6 runs), deployed as it is;
* DDPG trained on the true arm (the ``mismatch`` experiment), where those runs exist.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from twolink_edu import stats
from twolink_edu.book.canvas import new_figure
from twolink_edu.control import IKController, TaskSpaceController
from twolink_edu.envs import REACH_ID, env_spec
from twolink_edu.evaluation import EvalResult, evaluate
from twolink_edu.runs import StoredRun


def arm(error: float):
    """The kinematic arm with links ``100 + error`` and ``100 - error`` (the same reach, 200)."""
    return env_spec(REACH_ID, {"task": {"l1": 100.0 + error, "l2": 100.0 - error}})


@dataclass
class Sweep:
    """Success rate and return of each policy on each arm of a sweep of link errors."""

    errors: np.ndarray
    ik: list[EvalResult]
    ddpg_nominal: list[list[EvalResult]]  # per error, per seed
    task_space: list[EvalResult]

    @property
    def control(self) -> dict[str, list[EvalResult]]:
        """Each traditional controller's results per error, by the name the verdicts print."""
        return {"IK controller": self.ik, "task-space controller": self.task_space}


def model_error_sweep(errors=(-20, -10, -5, 0, 5, 10, 20), seeds: int = 5, episodes: int = 100) -> Sweep:
    """The controllers (nominal model) and the committed nominal-trained DDPG seeds on arms of each link error."""
    from twolink_edu.book.trained import committed

    agents = [run.agent() for run in committed("fig6", "DDPG")[:seeds]]
    errors = np.asarray(errors, dtype=float)
    ik = [evaluate(IKController(), arm(e), episodes=episodes) for e in errors]
    ddpg = [[evaluate(a.act, arm(e), episodes=episodes) for a in agents] for e in errors]
    task_space = [evaluate(TaskSpaceController(), arm(e), episodes=episodes) for e in errors]
    return Sweep(errors, ik, ddpg, task_space)


def applicability_figure(sweep: Sweep, retrained: dict[float, list[float]] | None = None) -> Figure:
    """Success against link error: IK (nominal model), DDPG trained on the nominal arm, DDPG trained on the true one.

    ``retrained``: link error -> the evaluation success rates of DDPG seeds trained on that arm.
    """
    fig = new_figure((6.5, 4.4))
    ax = fig.add_subplot()
    ik = [100 * r.success_rate for r in sweep.ik]
    ax.plot(sweep.errors, ik, "o:", lw=0.8, color="k", label="IK controller, nominal model")
    ax.plot(sweep.errors, [100 * r.success_rate for r in sweep.task_space], "^:", lw=0.8, color="0.45",
            label="task-space controller, nominal model")  # fmt: skip
    per_seed = np.array([[100 * r.success_rate for r in rs] for rs in sweep.ddpg_nominal])
    ax.plot(
        sweep.errors,
        per_seed.mean(axis=1),
        "s:",
        lw=0.8,
        color="C0",
        label=f"DDPG trained on the nominal arm ({per_seed.shape[1]} seeds)",
    )
    ax.fill_between(sweep.errors, per_seed.min(axis=1), per_seed.max(axis=1), color="C0", alpha=0.15, lw=0)
    for k, (error, rates) in enumerate(sorted((retrained or {}).items())):
        mean = 100 * np.mean(rates)
        spread = [[mean - 100 * min(rates)], [100 * max(rates) - mean]]
        label = f"DDPG trained on the true arm ({len(rates)} seeds)" if k == 0 else None
        ax.errorbar(error, mean, yerr=spread, fmt="D", color="C3", capsize=3, label=label)
    ax.set_xlabel("link error e: true links 100 + e and 100 - e (length units)")
    ax.set_ylabel("success on the evaluation set, %")
    ax.set_ylim(-2, 102)
    fig.legend(loc="outside lower center", ncols=2, fontsize=8)  # in the panel it hid the IK line's drop
    ax.set_title("Arms that differ from the model: band = range over the seeds;\n"
                 "markers: the arms measured, dotted lines only join them", fontsize=10)  # fmt: skip
    return fig


def applicability(sweep: Sweep, error: float = 10.0) -> dict[str, tuple[str, str]]:
    """Controller -> ``(numbers, state)`` of "stronger applicability" at link errors of ``±error``.

    Criterion: on both arms, DDPG trained on the nominal arm succeeds more often than the controller
    with the nominal model: the 95% t-interval of the seeds' mean success above the controller's rate
    on both (holds), below it on one (does not hold), otherwise inconclusive.
    """
    out = {}
    for name, results in sweep.control.items():
        parts, states = [], []
        for e in (-error, error):
            k = int(np.flatnonzero(sweep.errors == e)[0])
            rates = [r.success_rate for r in sweep.ddpg_nominal[k]]
            m, lo, hi = stats.t_interval(rates, bounds=(0.0, 1.0))  # a rate's interval, cut to the rates that can be
            parts.append(
                f"links {100 + e:.0f}/{100 - e:.0f}: DDPG {100 * m:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}], "
                f"{name} {100 * results[k].success_rate:.0f}%"
            )
            states.append(stats.state_in(lo, hi, results[k].success_rate + 1e-9))
        out[name] = ("; ".join(parts), stats.all_of(states))
    return out


def retrained_success(mismatch: Mapping[str, list[StoredRun]]) -> dict[float, list[float]]:
    """Link error -> evaluation success of each seed of the ``mismatch`` runs trained on that kinematic arm.

    ``mismatch``: curve -> stored runs, as :func:`~twolink_edu.experiments.complete` gives them (the
    curves on the physical arm and on the delayed one are left out: they have no link error).
    """
    out: dict[float, list[float]] = {}
    for runs in mismatch.values():
        task = runs[0].env_record["kwargs"].get("task")
        if task and "l1" in task and runs[0].env_record["id"] == REACH_ID:
            out[task["l1"] - 100.0] = [r.meta["evaluation"]["success_rate"] for r in runs]
    return out
