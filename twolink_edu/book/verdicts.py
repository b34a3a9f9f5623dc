"""The paper's claims, measured (chapter 10): summaries of stored runs and a verdict per claim.

Each :class:`Claim` states what the paper says, the number that tests it, and the criterion
that turns the number into a verdict -- written down before looking, so that the verdict is
not a matter of taste.  Verdicts are "holds", "does not hold" or "not measured" (when the runs
it needs are missing).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from twolink_edu.algos.common import History
from twolink_edu.experiments import StoredRun


def first_reaching(history: History, level: float, field: str = "return", window: int = 100) -> float:
    """The first episode at which the ``window``-episode mean of ``field`` reaches ``level`` (NaN if never).

    Not before a full window (or, in a run shorter than that, before its last episode).
    """
    m = history.moving_mean(field, window)
    hits = np.flatnonzero((m >= level) & (np.arange(1, len(m) + 1) >= min(window, len(m))))
    return float(hits[0] + 1) if len(hits) else float("nan")


def episodes_to_success(history: History, level: float = 0.9, window: int = 100) -> float:
    """The first episode at which the ``window``-episode success rate reaches ``level`` (NaN if never)."""
    return first_reaching(history, level, "success", window)


def late_fluctuation(history: History, window: int = 100, last: int = 1000, field: str = "return") -> float:
    """Standard deviation of the ``window``-episode mean of ``field`` (the return) over the last ``last`` episodes."""
    return float(np.std(history.moving_mean(field, window)[-last:]))


def episodes_to_return(history: History, share: float = 0.9, window: int = 100) -> float:
    """The paper's reading of "converges": the first episode at which the ``window``-episode mean return has made
    ``share`` of its whole rise, from the mean of the first 10 episodes to the mean of the last 100 (NaN if never,
    or if it never rose).  Not before a full window."""
    start, end = float(np.mean(history["return"][:10])), float(np.mean(history["return"][-100:]))
    if len(history) < window or not end > start:
        return float("nan")
    return first_reaching(history, start + share * (end - start), "return", window)


def late_rise(
    history: History, field: str = "return", after: int = 250, window: int = 100, span: int = 100
) -> tuple[float, float]:
    """How abruptly a curve changes once past its first learning: its largest rise over ``span`` episodes after
    episode ``after``, of the ``window``-episode mean.

    Returns ``(share, episode)``: that rise as a share of the curve's whole rise (from its first full
    window to its highest point), and the episode at which the ``span`` ends.  A curve that climbs
    steadily over 1000 episodes makes about a tenth of its rise in any 100; a jump makes most of it.
    """
    m = history.moving_mean(field, window)
    if len(m) <= after + span:
        return float("nan"), float("nan")
    rises = m[after + span :] - m[after : len(m) - span]
    k = int(np.argmax(rises))
    whole = float(m[window - 1 :].max() - m[window - 1])
    return (float(rises[k] / whole) if whole > 0 else float("nan")), float(after + span + k + 1)


def wall_time_at(histories: list[History], episodes: np.ndarray) -> float:
    """The seeds' mean wall-clock seconds at the given episode of each (NaN where a seed never got there)."""
    times = [h["wall_time"][int(e) - 1] if np.isfinite(e) else np.nan for h, e in zip(histories, episodes, strict=True)]
    return float(np.mean(times)) if np.all(np.isfinite(times)) else float("nan")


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
    to_return: tuple[float, float, float] = (float("nan"),) * 3  # episodes_to_return: mean, band
    reached_return: int = 0
    fluctuation_success: float = float("nan")  # as ``fluctuation``, of the success rate
    rises: tuple[tuple[float, float], ...] = ()  # late_rise of the return, per seed: (share, episode)
    rises_success: tuple[tuple[float, float], ...] = ()  # ... of the success rate
    return_50: tuple[float, ...] = ()  # first episode at which the smoothed return reaches 50, per seed
    seconds_to_90: float = float("nan")  # seeds' mean wall time when they reached 90% success (NaN: not all did)
    seconds_to_return: float = float("nan")  # ... when they reached episodes_to_return
    return_curve: np.ndarray = field(default_factory=lambda: np.zeros(0))  # seed mean of the 100-episode mean

    def row(self, name: str) -> str:
        m, lo, hi = self.to_90
        to90 = "never" if not np.isfinite(m) else f"{m:.0f}" if self.reached_90 < 2 else f"{m:.0f} [{lo:.0f}, {hi:.0f}]"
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
    n = min(len(x) for x in h)
    to90 = np.array([episodes_to_success(x) for x in h])
    to_return = np.array([episodes_to_return(x) for x in h])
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
        wall_time_s=float(np.mean([r.wall_time_s for r in runs])),
        fluctuation=float(np.mean([late_fluctuation(x) for x in h])),
        to_return=bootstrap_ci(to_return),
        reached_return=int(np.isfinite(to_return).sum()),
        fluctuation_success=float(np.mean([late_fluctuation(x, field="success") for x in h])),
        rises=tuple(late_rise(x) for x in h),
        rises_success=tuple(late_rise(x, "success") for x in h),
        return_50=tuple(first_reaching(x, 50.0) for x in h),
        seconds_to_90=wall_time_at(h, to90),
        seconds_to_return=wall_time_at(h, to_return),
        return_curve=np.mean([x.moving_mean("return", 100)[:n] for x in h], axis=0),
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
class Reading:
    """One way to read a claim: the measurement, ``(summaries, IK result) -> (numbers, holds)``, and the criterion."""

    measure: Callable[[Mapping[str, CurveSummary], Any], tuple[str, bool]]
    criterion: str


@dataclass(frozen=True)
class Claim:
    """A statement of the paper, read two ways, each with its measurement and criterion.

    ``by_return`` is the paper's own reading: the smoothed training return its figures plot.
    ``by_success`` is the task's: reaching and holding the target (90% success over 100 episodes,
    or success on the evaluation set).  The book's verdict is the task's reading, because the
    return can be raised by the reward's loophole; None where a claim has no such reading.
    """

    text: str
    needs: tuple[str, ...]  # the curves it compares, as "fig6/DDPG"
    by_return: Reading | None
    by_success: Reading | None

    @property
    def readings(self) -> dict[str, Reading | None]:
        return {"return": self.by_return, "success": self.by_success}


READINGS = {"return": "the paper's reading (return)", "success": "the task's reading (success)"}


def _to90(s: CurveSummary) -> float:
    return s.to_90[0]


def _episodes_text(band: tuple[float, float, float], reached: int, seeds: int) -> str:
    """Episodes to a level as read: the mean over the seeds that got there, and how many did."""
    return f"{band[0]:.0f} ({reached}/{seeds} seeds)" if np.isfinite(band[0]) else f"never (0/{seeds} seeds)"


def _to90_text(s: CurveSummary) -> str:
    return _episodes_text(s.to_90, s.reached_90, s.seeds)


def _to_return_text(s: CurveSummary) -> str:
    return _episodes_text(s.to_return, s.reached_return, s.seeds)


def _seconds(value: float) -> str:
    return f"{value:.0f} s" if np.isfinite(value) else "not reached by every seed"


def _abrupt(rises: tuple[tuple[float, float], ...], lo: float = 250, hi: float = 1000, share: float = 1 / 3) -> int:
    """Seeds whose largest late 100-episode rise ends within ``lo``-``hi`` and makes at least ``share`` of the rise."""
    return sum(1 for r, e in rises if lo <= e <= hi and r >= share)


def _rises_text(rises: tuple[tuple[float, float], ...]) -> str:
    return ", ".join(f"{100 * r:.0f}% at {e:.0f}" for r, e in rises)


def crossing(s: Mapping[str, CurveSummary], above: str, below: str) -> float:
    """The episode from which ``above``'s seed-mean return curve stays above ``below``'s (NaN if it ends below)."""
    a, b = s[above].return_curve, s[below].return_curve
    n = min(len(a), len(b))
    not_above = np.flatnonzero(a[:n] <= b[:n])
    if len(not_above) and not_above[-1] == n - 1:
        return float("nan")
    return float(not_above[-1] + 2) if len(not_above) else 1.0


def _crossing_text(episode: float) -> str:
    if np.isnan(episode):
        return "parameter noise's return curve ends below action noise's"
    return f"parameter noise's return curve above action noise's for good from episode {episode:.0f}"


PAPER_FIGURES = ("fig6", "fig7")
"""The paper's own experiments: the curves every claim is first judged on."""
FIG6 = ("fig6/DDPG", "fig6/A3C", "fig6/DPPO")
PARAM, ACTION = "fig7/parameter noise", "fig7/action noise"


def _each(s: Mapping[str, CurveSummary], text: Callable[[CurveSummary], str], keys=FIG6) -> str:
    return ", ".join(f"{k.split('/')[1]} {text(s[k])}" for k in keys)


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "DDPG converges after about 150 episodes.",
        ("fig6/DDPG",),
        Reading(
            lambda s, ik: (
                f"episodes to 90% of its rise in return: {_to_return_text(s['fig6/DDPG'])}",
                75 <= s["fig6/DDPG"].to_return[0] <= 300,
            ),
            "the seed mean of episodes until the smoothed return has made 90% of its rise lies within a factor 2 "
            "of 150 (75-300)",
        ),
        Reading(
            lambda s, ik: (
                f"episodes to 90% success: {_to90_text(s['fig6/DDPG'])}",
                75 <= _to90(s["fig6/DDPG"]) <= 300,
            ),
            "the seed mean of episodes to 90% success lies within a factor 2 of 150 (75-300)",
        ),
    ),
    Claim(
        'DDPG\'s reward is "stable at about 75".',
        ("fig6/DDPG",),
        Reading(
            lambda s, ik: (
                f"final training return {s['fig6/DDPG'].final_train_return:.1f}",
                s["fig6/DDPG"].final_train_return >= 65,
            ),
            "the final 100-episode training return is at least 65",
        ),
        None,  # a claim about the reward's level only
    ),
    Claim(
        "A3C trains fastest in wall-clock time.",
        FIG6,
        Reading(
            lambda s, ik: (
                "seconds to 90% of the rise in return: " + _each(s, lambda c: _seconds(c.seconds_to_return)),
                s["fig6/A3C"].seconds_to_return
                < min(s["fig6/DDPG"].seconds_to_return, s["fig6/DPPO"].seconds_to_return),
            ),
            "A3C's seeds reach 90% of their rise in return in the fewest wall-clock seconds of the three",
        ),
        Reading(
            lambda s, ik: (
                "seconds to 90% success: " + _each(s, lambda c: _seconds(c.seconds_to_90)),
                np.isfinite(s["fig6/A3C"].seconds_to_90)
                and s["fig6/A3C"].seconds_to_90
                < np.nanmin([s["fig6/DDPG"].seconds_to_90, s["fig6/DPPO"].seconds_to_90]),
            ),
            "A3C's seeds all reach 90% success, in the fewest wall-clock seconds of the three "
            "(a learner whose seeds do not all get there is not faster)",
        ),
    ),
    Claim(
        "A3C converges less well than DDPG.",
        ("fig6/DDPG", "fig6/A3C"),
        Reading(
            lambda s, ik: (
                f"final training return A3C {s['fig6/A3C'].final_train_return:.1f} "
                f"vs DDPG {s['fig6/DDPG'].final_train_return:.1f}",
                s["fig6/A3C"].final_train_return < s["fig6/DDPG"].final_train_return,
            ),
            "A3C's final 100-episode training return is below DDPG's",
        ),
        Reading(
            lambda s, ik: (
                f"evaluation success A3C {100 * s['fig6/A3C'].eval_success:.0f}% "
                f"vs DDPG {100 * s['fig6/DDPG'].eval_success:.0f}%",
                s["fig6/A3C"].eval_success < s["fig6/DDPG"].eval_success,
            ),
            "A3C's final policies succeed less often on the evaluation set than DDPG's",
        ),
    ),
    Claim(
        "DPPO changes abruptly after about 500 episodes.",
        ("fig6/DPPO",),
        Reading(
            lambda s, ik: (
                "episodes where the smoothed return first reaches 50: "
                + ", ".join("never" if not np.isfinite(e) else f"{e:.0f}" for e in s["fig6/DPPO"].return_50)
                + "; largest late 100-episode rise (share of the whole rise, where it ends): "
                + _rises_text(s["fig6/DPPO"].rises),
                sum(250 <= e <= 1000 for e in s["fig6/DPPO"].return_50) >= 3 and _abrupt(s["fig6/DPPO"].rises) >= 3,
            ),
            "in at least 3 of 5 seeds the smoothed return first reaches 50 within episodes 250-1000, and its "
            "largest 100-episode rise after episode 250 ends within 250-1000 and makes at least a third of its rise",
        ),
        Reading(
            lambda s, ik: (
                "largest late 100-episode rise of the success rate (share of its whole rise, where it ends): "
                + _rises_text(s["fig6/DPPO"].rises_success),
                _abrupt(s["fig6/DPPO"].rises_success) >= 3,
            ),
            "in at least 3 of 5 seeds the success rate's largest 100-episode rise after episode 250 ends within "
            "250-1000 and makes at least a third of its whole rise",
        ),
    ),
    Claim(
        "DDPG is the most stable of the three.",
        FIG6,
        Reading(
            lambda s, ik: (
                "std of the smoothed return over the last 1000 episodes: " + _each(s, lambda c: f"{c.fluctuation:.2f}"),
                s["fig6/DDPG"].fluctuation <= min(s["fig6/A3C"].fluctuation, s["fig6/DPPO"].fluctuation),
            ),
            "DDPG's smoothed return fluctuates least over the last 1000 episodes (std of the 100-episode mean)",
        ),
        Reading(
            lambda s, ik: (
                "std of the smoothed success rate over the last 1000 episodes: "
                + _each(s, lambda c: f"{100 * c.fluctuation_success:.1f}%"),
                s["fig6/DDPG"].fluctuation_success
                <= min(s["fig6/A3C"].fluctuation_success, s["fig6/DPPO"].fluctuation_success),
            ),
            "DDPG's smoothed success rate fluctuates least over the last 1000 episodes",
        ),
    ),
    Claim(
        "After about 400 episodes, parameter noise converges much faster than action noise.",
        (ACTION, PARAM),
        Reading(
            lambda s, ik: (
                f"{_crossing_text(crossing(s, PARAM, ACTION))}; final training return parameter noise "
                f"{s[PARAM].final_train_return:.1f}, action noise {s[ACTION].final_train_return:.1f}",
                200 <= crossing(s, PARAM, ACTION) <= 800,
            ),
            "parameter noise's seed-mean return curve rises above action noise's for good within a factor 2 of "
            "episode 400 (200-800): what the paper's Fig. 7 shows",
        ),
        Reading(
            lambda s, ik: (
                f"episodes to 90% success: parameter noise {_to90_text(s[PARAM])}, "
                f"action noise {_to90_text(s[ACTION])}",
                s[PARAM].to_90[2] < s[ACTION].to_90[1] and s[PARAM].reached_90 >= s[ACTION].reached_90,
            ),
            "parameter noise reaches 90% success in fewer episodes, with non-overlapping 95% bands, "
            "and in at least as many seeds",
        ),
    ),
    Claim(
        "DDPG beats traditional control.",
        ("fig6/DDPG",),
        Reading(
            lambda s, ik: (
                f"evaluation return DDPG {s['fig6/DDPG'].eval_return:.2f}, IK controller {ik.mean_return:.2f}",
                s["fig6/DDPG"].eval_return > ik.mean_return,
            ),
            "DDPG's final policies earn more than the IK controller on the evaluation set",
        ),
        Reading(
            lambda s, ik: (
                f"evaluation success DDPG {100 * s['fig6/DDPG'].eval_success:.0f}%, "
                f"IK controller {100 * ik.success_rate:.0f}%",
                s["fig6/DDPG"].eval_success >= ik.success_rate,
            ),
            "DDPG's final policies succeed at least as often as the IK controller on the evaluation set",
        ),
    ),
)


@dataclass(frozen=True)
class Verdict:
    """A claim read one way: the numbers measured and the verdict ("holds", "does not hold", "not measured", "-")."""

    claim: Claim
    reading: str  # "return" or "success"
    numbers: str
    verdict: str

    @property
    def criterion(self) -> str:
        reading = self.claim.readings[self.reading]
        return reading.criterion if reading else "(no such reading)"


def verdicts(summaries: Mapping[str, CurveSummary], ik: Any) -> list[Verdict]:
    """Every claim under both readings, from summaries keyed "fig6/DDPG" etc.

    ``ik`` is the IK controller's :class:`~twolink_edu.evaluation.EvalResult` on the evaluation set.
    A reading a claim does not have gives "-"; a claim whose runs are missing, "not measured".
    """
    out = []
    for claim in CLAIMS:
        for name, reading in claim.readings.items():
            if reading is None:
                out.append(Verdict(claim, name, "-", "-"))
            elif not all(k in summaries for k in claim.needs):
                out.append(Verdict(claim, name, "-", "not measured"))
            else:
                numbers, holds = reading.measure(summaries, ik)
                out.append(Verdict(claim, name, numbers, "holds" if holds else "does not hold"))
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
        for figure in PAPER_FIGURES
        for curve, runs in experiments.stored_runs(figure, results_dir).items()
    }
    ik = evaluate(IKController(), experiments.ENV_ID, episodes=eval_episodes)
    lines = [TABLE_HEADER, *(s.row(name) for name, s in summaries.items())]
    lines.append(
        f"| IK controller (chapter 02) | — | — | — | — | {100 * ik.success_rate:.0f}% | {ik.mean_return:.1f} | — |"
    )
    lines += [
        "",
        "The paper's claims, each read two ways with the criteria in `twolink_edu/book/verdicts.py` (chapter 10): "
        "by the smoothed return the paper's figures plot, and by success, the verdict the book holds to:",
        "",
    ]
    from twolink_edu.book.robustness import robustness

    finished = {f: experiments.complete(f, results_dir) for f in ("ablation", "sound", "mismatch")}
    robust = robustness(summaries, ik, results_dir, finished=finished)
    unfinished = [f"{f} {c!r}" for f, done in finished.items() for c in experiments.EXPERIMENTS[f] if c not in done]
    for claim in CLAIMS:
        by = {v.reading: v for v in robust.paper if v.claim is claim}
        parts = [
            f"{READINGS[name].split(' (')[0].removeprefix('the ')} **{v.verdict}**"
            + (f" ({v.numbers})" if v.numbers != "-" else "")
            + ("" if (turn := robust.turned_by(claim, name)) is None else f", but {turn[1]} with {turn[0]} (below)")
            for name, v in by.items()
        ]
        lines.append(f"- {claim.text} -> " + "; ".join(parts))
    lines += [
        "",
        "Each claim judged again with one set-up changed (chapter 10, §10.5), from the finished curves of the "
        "`ablation`, `sound` and `mismatch` experiments (five seeds × 2000 episodes each):",
        "",
        robust.markdown(),
        "",
        *(f"- {line}" for line in robust.numbers()),
        *(f"- **{line}**" for line in robust.changes()),
        *([f"- not finished yet, so not judged: {', '.join(unfinished)}"] if unfinished else []),
    ]
    return "\n".join(lines).rstrip()


if __name__ == "__main__":  # run as a script this file is a second module: print from the package's own
    from twolink_edu.book import verdicts as package

    print(package.results_markdown())
