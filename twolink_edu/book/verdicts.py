"""The paper's claims, measured (chapter 10): summaries of stored runs and a verdict per claim.

Each :class:`Claim` states what the paper says, the number that tests it, and the criterion
that turns the number into a verdict -- written down before looking, so that the verdict is
not a matter of taste.  Verdicts are "holds", "does not hold" or "not measured" (when the runs
it needs are missing).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from twolink_edu.algos.common import History
from twolink_edu.experiments import StoredRun


def episodes_to_success(history: History, level: float = 0.9, window: int = 100) -> float:
    """The first episode at which the ``window``-episode success rate reaches ``level`` (NaN if never)."""
    rate = history.moving_mean("success", window)
    hits = np.flatnonzero((rate >= level) & (np.arange(1, len(rate) + 1) >= min(window, len(rate))))
    return float(hits[0] + 1) if len(hits) else float("nan")


def late_fluctuation(history: History, window: int = 100, last: int = 1000) -> float:
    """Standard deviation of the ``window``-episode mean return over the last ``last`` episodes."""
    return float(np.std(history.moving_mean("return", window)[-last:]))


def bootstrap_ci(values: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Mean of ``values`` (NaNs dropped) and a bootstrap 95% interval of the mean."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    means = np.random.default_rng(seed).choice(values, size=(n_boot, len(values))).mean(axis=1)
    return float(values.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


@dataclass
class CurveSummary:
    """What the stored runs of one curve say, over their seeds."""

    seeds: int
    episodes: int
    to_90: tuple[float, float, float]  # episodes to 90% success: mean, band
    reached_90: int  # seeds that reached it
    final_train_success: float  # mean over seeds of the last 100 episodes' success rate
    final_train_return: float
    eval_success: float  # the deterministic policy on the evaluation set, mean over seeds
    eval_return: float
    eval_steps: float
    wall_time_s: float  # per run
    fluctuation: float  # late_fluctuation, mean over seeds

    def row(self, name: str) -> str:
        m, lo, hi = self.to_90
        to90 = f"{m:.0f} [{lo:.0f}, {hi:.0f}]" if np.isfinite(m) else "never"
        return (
            f"| {name} | {self.seeds} | {to90} ({self.reached_90}/{self.seeds}) "
            f"| {100 * self.final_train_success:.0f}% "
            f"| {self.final_train_return:.1f} | {100 * self.eval_success:.0f}% | {self.eval_return:.1f} "
            f"| {self.wall_time_s:.0f} |"
        )


TABLE_HEADER = (
    "| curve | seeds | episodes to 90% success [95% band] | final success (train) | final return (train) "
    "| success (eval) | return (eval) | wall time per run, s |\n|---|---|---|---|---|---|---|---|"
)


def summarise(runs: list[StoredRun]) -> CurveSummary:
    """Summarise the stored runs of one curve."""
    h = [r.history for r in runs]
    to90 = np.array([episodes_to_success(x) for x in h])
    ev = [r.meta["evaluation"] for r in runs]
    steps = [e["mean_steps_to_success"] for e in ev if e["mean_steps_to_success"] is not None]
    return CurveSummary(
        seeds=len(runs),
        episodes=min(len(x) for x in h),
        to_90=bootstrap_ci(to90),
        reached_90=int(np.isfinite(to90).sum()),
        final_train_success=float(np.mean([x["success"][-100:].mean() for x in h])),
        final_train_return=float(np.mean([x["return"][-100:].mean() for x in h])),
        eval_success=float(np.mean([e["success_rate"] for e in ev])),
        eval_return=float(np.mean([e["mean_return"] for e in ev])),
        eval_steps=float(np.mean(steps)) if steps else float("nan"),
        wall_time_s=float(np.mean([r.meta["wall_time_s"] for r in runs])),
        fluctuation=float(np.mean([late_fluctuation(x) for x in h])),
    )


def rescore(
    runs: Mapping[str, Mapping[str, list[StoredRun]]], seeds: int | None = None
) -> dict[str, tuple[SimpleNamespace, Any]]:
    """Each run's recorded evaluation beside a new one, of its agent rebuilt from the stored weights.

    ``runs``: figure -> curve -> stored runs; ``seeds``: only the first ones of each curve.  Keys
    like ``"fig6/DDPG seed 0"``; values ``(recorded, measured now)``, both with ``success_rate``
    and ``mean_return``.
    """
    from twolink_edu.evaluation import evaluate

    out = {}
    for figure, curves in runs.items():
        for curve, stored in curves.items():
            for run in stored[:seeds]:
                kept = run.meta["evaluation"]
                again = evaluate(run.agent().act, run.env, episodes=kept["episodes"])
                out[f"{figure}/{curve} seed {run.meta['seed']}"] = (SimpleNamespace(**kept), again)
    return out


@dataclass(frozen=True)
class Claim:
    """A statement of the paper, the measurement that tests it, and the criterion."""

    text: str
    needs: tuple[str, ...]  # the curves it compares, as "fig6/DDPG"
    measure: Callable[[Mapping[str, CurveSummary], Any], tuple[str, bool]]  # (summaries, IK result) -> (numbers, holds)
    criterion: str


def _to90(s: CurveSummary) -> float:
    return s.to_90[0]


def _to90_text(s: CurveSummary) -> str:
    """Episodes to 90% success as read: the mean over the seeds that got there, and how many did."""
    m = _to90(s)
    return f"{m:.0f} ({s.reached_90}/{s.seeds} seeds)" if np.isfinite(m) else f"never (0/{s.seeds} seeds)"


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "DDPG converges after about 150 episodes.",
        ("fig6/DDPG",),
        lambda s, ik: (f"90% success after {_to90_text(s['fig6/DDPG'])} episodes", 75 <= _to90(s["fig6/DDPG"]) <= 300),
        "the seed mean of episodes to 90% success lies within a factor 2 of 150 (75-300)",
    ),
    Claim(
        'DDPG\'s reward is "stable at about 75".',
        ("fig6/DDPG",),
        lambda s, ik: (
            f"final training return {s['fig6/DDPG'].final_train_return:.1f}",
            s["fig6/DDPG"].final_train_return >= 65,
        ),
        "the final 100-episode training return is at least 65",
    ),
    Claim(
        "A3C trains fastest in wall-clock time.",
        ("fig6/DDPG", "fig6/A3C", "fig6/DPPO"),
        lambda s, ik: (
            ", ".join(f"{k.split('/')[1]} {s[k].wall_time_s:.0f} s" for k in ("fig6/DDPG", "fig6/A3C", "fig6/DPPO")),
            s["fig6/A3C"].wall_time_s < min(s["fig6/DDPG"].wall_time_s, s["fig6/DPPO"].wall_time_s),
        ),
        "A3C's wall time for 2000 episodes is the smallest of the three",
    ),
    Claim(
        "A3C converges less well than DDPG.",
        ("fig6/DDPG", "fig6/A3C"),
        lambda s, ik: (
            f"evaluation success A3C {100 * s['fig6/A3C'].eval_success:.0f}% "
            f"vs DDPG {100 * s['fig6/DDPG'].eval_success:.0f}%",
            s["fig6/A3C"].eval_success < s["fig6/DDPG"].eval_success,
        ),
        "A3C's final policies succeed less often on the evaluation set than DDPG's",
    ),
    Claim(
        "DPPO changes abruptly after about 500 episodes.",
        ("fig6/DPPO",),
        lambda s, ik: (
            f"90% success after {_to90_text(s['fig6/DPPO'])} episodes",
            250 <= _to90(s["fig6/DPPO"]) <= 1000,
        ),
        "DPPO's episodes to 90% success lie within a factor 2 of 500 (250-1000)",
    ),
    Claim(
        "DDPG is the most stable of the three.",
        ("fig6/DDPG", "fig6/A3C", "fig6/DPPO"),
        lambda s, ik: (
            ", ".join(f"{k.split('/')[1]} {s[k].fluctuation:.2f}" for k in ("fig6/DDPG", "fig6/A3C", "fig6/DPPO")),
            s["fig6/DDPG"].fluctuation <= min(s["fig6/A3C"].fluctuation, s["fig6/DPPO"].fluctuation),
        ),
        "DDPG's smoothed return fluctuates least over the last 1000 episodes (std of the 100-episode mean)",
    ),
    Claim(
        "After about 400 episodes, parameter noise converges much faster than action noise.",
        ("fig7/action noise", "fig7/parameter noise"),
        lambda s, ik: (
            f"episodes to 90% success: parameter noise {_to90_text(s['fig7/parameter noise'])}, "
            f"action noise {_to90_text(s['fig7/action noise'])}",
            s["fig7/parameter noise"].to_90[2] < s["fig7/action noise"].to_90[1]
            and s["fig7/parameter noise"].reached_90 >= s["fig7/action noise"].reached_90,
        ),
        "parameter noise reaches 90% success in fewer episodes, with non-overlapping 95% bands, "
        "and in at least as many seeds",
    ),
    Claim(
        "DDPG beats traditional control.",
        ("fig6/DDPG",),
        lambda s, ik: (
            f"evaluation success / return: DDPG {100 * s['fig6/DDPG'].eval_success:.0f}% / "
            f"{s['fig6/DDPG'].eval_return:.2f}, "
            f"IK controller {100 * ik.success_rate:.0f}% / {ik.mean_return:.2f}",
            s["fig6/DDPG"].eval_success >= ik.success_rate and s["fig6/DDPG"].eval_return > ik.mean_return,
        ),
        "DDPG succeeds at least as often as the IK controller on the evaluation set and earns more "
        "(a higher return alone can come from the reward's loophole)",
    ),
)


def verdicts(summaries: Mapping[str, CurveSummary], ik: Any) -> list[tuple[Claim, str, str]]:
    """``(claim, numbers, verdict)`` for every claim, from summaries keyed "fig6/DDPG" etc.

    ``ik`` is the IK controller's :class:`~twolink_edu.evaluation.EvalResult` on the evaluation set.
    """
    out = []
    for claim in CLAIMS:
        if not all(k in summaries for k in claim.needs):
            out.append((claim, "-", "not measured"))
            continue
        numbers, holds = claim.measure(summaries, ik)
        out.append((claim, numbers, "holds" if holds else "does not hold"))
    return out


def results_markdown(results_dir: Any = None, eval_episodes: int = 100) -> str:
    """The README's results: the table of every curve and the verdict of every claim, from stored runs.

    ``results_dir`` defaults to the committed runs; ``python -m twolink_edu.book.verdicts`` prints it.
    """
    from twolink_edu import experiments
    from twolink_edu.control import IKController
    from twolink_edu.evaluation import evaluate

    results_dir = experiments.RESULTS_DIR if results_dir is None else results_dir
    summaries = {
        f"{figure}/{curve}": summarise(runs)
        for figure in experiments.SHIPPED
        for curve, runs in experiments.stored_runs(figure, results_dir).items()
    }
    ik = evaluate(IKController(), experiments.ENV_ID, episodes=eval_episodes)
    lines = [TABLE_HEADER, *(s.row(name) for name, s in summaries.items())]
    lines.append(
        f"| IK controller (chapter 02) | — | — | — | — | {100 * ik.success_rate:.0f}% | {ik.mean_return:.1f} | — |"
    )
    lines += ["", "The paper's claims, each with the criterion in `twolink_edu/book/verdicts.py` (chapter 10):", ""]
    lines += [f"- {claim.text} -> **{verdict}** ({numbers})" for claim, numbers, verdict in verdicts(summaries, ik)]
    return "\n".join(lines)


if __name__ == "__main__":
    print(results_markdown())
