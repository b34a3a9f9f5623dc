"""The paper's claims, measured (chapter 10): summaries of stored runs and a verdict per claim.

Each :class:`Claim` states what the paper says, the numbers that test it, and the criterion that
turns them into a verdict -- written down before looking, so that the verdict is not a matter of
taste.  A verdict has one of three states (:mod:`twolink_edu.stats`): "holds", "does not hold", or
"inconclusive" when the interval of the measured quantity straddles the criterion's bound or a
comparison is significant neither way; "not measured" when the runs it needs are missing.  Every
verdict prints its per-seed values or its interval beside the state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, NamedTuple

import numpy as np

from twolink_edu import stats
from twolink_edu.algos.common import History
from twolink_edu.runs import RESULTS_DIR, StoredRun
from twolink_edu.stats import FAILS, HOLDS, INCONCLUSIVE, Times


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


RISE = {"after": 250, "span": 100, "window": 100}
"""Where :func:`late_rise` looks: 100-episode rises of the 100-episode mean, once past episode 250."""


def late_rise(history: History, field: str = "return") -> tuple[float, float]:
    """How abruptly a curve changes once past its first learning: its largest rise over 100 episodes after
    episode 250, of the 100-episode mean (:data:`RISE`).

    Returns ``(share, episode)``: that rise as a share of the curve's whole rise (from its first full
    window to its highest point), and the episode at which the 100 episodes end.  A noise-free steady
    climb over 1000 episodes makes about a tenth of its rise in any 100; noise alone adds a good deal
    (:func:`rise_against_gradual`), a jump makes most of it.
    """
    if len(history) <= RISE["after"] + RISE["span"]:
        return float("nan"), float("nan")
    share, end = stats.largest_rise(history.moving_mean(field, RISE["window"]), **RISE)
    return float(share), float(end)


class Rise(NamedTuple):
    """One seed's :func:`late_rise` beside the same statistic of gradual curves like it."""

    share: float
    end: float
    null_95: float  # the 95th percentile of the share over the gradual resamples
    p: float  # the share of resamples (counting the observed curve) at least as abrupt


NULL_RESAMPLES = 200
ABRUPT_P = 0.05


def gradual_shares(history: History, field: str, seed: int, resamples: int = NULL_RESAMPLES) -> np.ndarray:
    """The :func:`late_rise` shares of ``resamples`` gradual curves like the seed's (NaNs dropped), from a generator
    seeded by the run's ``seed`` and the field, so they repeat (:func:`~twolink_edu.stats.gradual_null`)."""
    rng = np.random.default_rng([20260, seed, field == "success"])
    null = stats.gradual_null(history[field], field == "success", rng, resamples, **RISE)
    return null[np.isfinite(null)]


def rise_against_gradual(history: History, field: str, seed: int, resamples: int = NULL_RESAMPLES) -> Rise:
    """A seed's largest late rise and its p-value against :func:`~twolink_edu.stats.gradual_null`: the same
    statistic on ``resamples`` curves with the seed's own noise around the best gradual learning curve through it.

    Success episodes are resampled as Bernoulli draws at the trend's level, returns as the trend plus the
    seed's residuals; the generator is seeded by ``seed`` (the run's), so the p-value repeats.
    """
    share, end = late_rise(history, field)
    if not np.isfinite(share):
        return Rise(share, end, float("nan"), float("nan"))
    null = gradual_shares(history, field, seed, resamples)
    p = (1 + int(np.sum(null >= share))) / (1 + len(null))
    return Rise(share, end, float(np.percentile(null, 95)) if len(null) else float("nan"), p)


def steps_at(histories: list[History], episodes) -> Times:
    """Each seed's env steps up to the given episode of it, censored at its whole run's steps where it never got
    there: what :mod:`twolink_edu.timing` turns into controlled seconds."""
    reached = [h["steps"][int(e) - 1] if np.isfinite(e) else np.nan for h, e in zip(histories, episodes, strict=True)]
    return Times.of(reached, [h["steps"][-1] for h in histories])


def bootstrap_ci(values: np.ndarray, n_boot: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Mean of ``values`` (NaNs dropped) and a percentile-bootstrap 95% interval of the mean (chapter 08's exercise).

    Over 5 seeds this interval is too narrow (it never sees more spread than the five show): the
    verdicts use :func:`~twolink_edu.stats.t_interval` instead.
    """
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    means = np.random.default_rng(seed).choice(values, size=(n_boot, len(values))).mean(axis=1)
    return float(values.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


RATE = (0.0, 1.0)
"""The values a success rate can take: its intervals are cut to them."""
PAPER_WINDOW = (100, 200)
"""Where the paper places DDPG's "about 75" ("when converging", after about 150 episodes)."""


@dataclass
class CurveSummary:
    """What the stored runs of one curve say: per-seed values (tuples, in seed order) and their summaries."""

    seeds: int
    episodes: int
    to_90: Times  # episodes to 90% success, censored at the budget
    to_return: Times  # episodes_to_return, censored at the budget
    steps_to_90: Times  # env steps at those episodes, censored at each seed's whole run
    steps_to_return: Times
    train_success: tuple[float, ...]  # the last 100 training episodes' success rate, per seed
    train_return: tuple[float, ...]
    eval_successes: tuple[float, ...]  # the deterministic policy on the evaluation set, per seed
    eval_returns: tuple[float, ...]
    eval_steps: float  # mean steps to success on the evaluation set, over seeds
    wall_time_s: float  # per run, as recorded
    fluctuations: tuple[float, ...]  # late_fluctuation of the return, per seed
    fluctuations_success: tuple[float, ...]
    rises: tuple[Rise, ...] = ()  # rise_against_gradual of the return, per seed
    rises_success: tuple[Rise, ...] = ()
    early_peaks: tuple[float, ...] = ()  # highest 100-episode mean return within PAPER_WINDOW, per seed
    return_curve: np.ndarray = field(default_factory=lambda: np.zeros(0))  # seed mean of the 100-episode mean
    sampled: tuple[tuple[float, float], ...] = ()  # on-policy learners: (success, return) acting as trained

    @property
    def final_train_success(self) -> float:
        return float(np.mean(self.train_success))

    @property
    def final_train_return(self) -> float:
        return float(np.mean(self.train_return))

    @property
    def eval_success(self) -> float:
        return float(np.mean(self.eval_successes))

    @property
    def eval_return(self) -> float:
        return float(np.mean(self.eval_returns))

    @property
    def reached_90(self) -> int:
        return self.to_90.reached

    def row(self, name: str) -> str:
        m, lo, hi = stats.t_interval(self.eval_successes)
        (first, fc), (last, lc) = self.to_90.interval()
        sampled = f" ({100 * np.mean([s for s, _ in self.sampled]):.0f}%)" if self.sampled else ""
        return (
            f"| {name} | {self.seeds} | {Times.show(*self.to_90.median())} [{Times.show(first, fc)}, "
            f"{Times.show(last, lc)}] ({self.reached_90}/{self.seeds}) | {100 * self.final_train_success:.0f}% "
            f"| {self.final_train_return:.1f} | {100 * m:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]{sampled} "
            f"| {self.eval_return:.1f} | {self.wall_time_s:.0f} |"
        )


TABLE_HEADER = (
    "| curve | seeds | episodes to 90% success: median [fastest, slowest seed] (reached) | final success (train) "
    "| final return (train) | success (eval) [95% t-interval] (sampled actions) | return (eval) "
    "| wall time per run, s (as recorded) |\n|---|---|---|---|---|---|---|---|"
)


def summarise(runs: list[StoredRun]) -> CurveSummary:
    """Summarise the stored runs of one curve (``sampled`` is filled by :func:`with_sampled`)."""
    h = [r.history for r in runs]
    n = min(len(x) for x in h)
    to90 = np.array([episodes_to_success(x) for x in h])
    to_return = np.array([episodes_to_return(x) for x in h])
    ev = [r.meta["evaluation"] for r in runs]
    steps = [e["mean_steps_to_success"] for e in ev if e["mean_steps_to_success"] is not None]
    seeds = [int(r.meta["seed"]) for r in runs]
    lo, hi = PAPER_WINDOW
    return CurveSummary(
        seeds=len(runs),
        episodes=n,
        to_90=Times.of(to90, [len(x) for x in h]),
        to_return=Times.of(to_return, [len(x) for x in h]),
        steps_to_90=steps_at(h, to90),
        steps_to_return=steps_at(h, to_return),
        train_success=tuple(float(x["success"][-100:].mean()) for x in h),
        train_return=tuple(float(x["return"][-100:].mean()) for x in h),
        eval_successes=tuple(float(e["success_rate"]) for e in ev),
        eval_returns=tuple(float(e["mean_return"]) for e in ev),
        eval_steps=float(np.mean(steps)) if steps else float("nan"),
        wall_time_s=float(np.mean([r.wall_time_s for r in runs])),
        fluctuations=tuple(late_fluctuation(x) for x in h),
        fluctuations_success=tuple(late_fluctuation(x, field="success") for x in h),
        rises=tuple(rise_against_gradual(x, "return", s) for x, s in zip(h, seeds, strict=True)),
        rises_success=tuple(rise_against_gradual(x, "success", s) for x, s in zip(h, seeds, strict=True)),
        early_peaks=tuple(float(x.moving_mean("return", 100)[lo - 1 : hi].max()) for x in h if len(x) >= hi),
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
class Evidence:
    """What a reading measured: the numbers it prints and the state they give ("holds", "does not hold",
    "inconclusive")."""

    numbers: str
    state: str


@dataclass(frozen=True)
class Reading:
    """One way to read a claim: the measurement, ``(summaries, context) -> Evidence``, and the criterion."""

    measure: Callable[[Mapping[str, CurveSummary], Context], Evidence]
    criterion: str


@dataclass(frozen=True)
class Context:
    """What the claims read besides the learners' runs.

    ``control``: each traditional controller's :class:`~twolink_edu.evaluation.EvalResult` on the
    evaluation set, by name; ``timing``: a controlled timing record (:mod:`twolink_edu.timing`) or None.
    """

    control: Mapping[str, Any]
    timing: Mapping[str, Any] | None = None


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

PAPER_FIGURES = ("fig6", "fig7")
"""The paper's own experiments: the curves every claim is first judged on."""
FIG6 = ("fig6/DDPG", "fig6/A3C", "fig6/DPPO")
PARAM, ACTION = "fig7/parameter noise", "fig7/action noise"


def _name(key: str) -> str:
    return key.split("/")[1]


def per_seed(values, unit: str = "", scale: float = 1.0, digits: int = 1) -> str:
    """``"57.8 [52.0, 63.6] (seeds 55.0, 60.1, ...)"``: the mean, its 95% t-interval and every seed's value
    (an interval of percentages is cut to 0-100: a rate cannot leave them)."""
    m, lo, hi = (scale * v for v in stats.t_interval(values, bounds=RATE if unit == "%" else None))
    each = ", ".join(f"{scale * v:.{digits}f}" for v in values)
    return f"{m:.{digits}f}{unit} [{lo:.{digits}f}, {hi:.{digits}f}] (seeds {each})"


def within(times: Times, low: float, high: float) -> str:
    """Whether the seeds' times lie within ``[low, high]``: the interval from the fastest to the slowest seed
    (a 93.75% interval of the median for 5 seeds; a seed that never got there is at least the budget)."""
    (lo, _), (hi, hi_censored) = times.interval()
    return stats.state_in(lo, np.inf if hi_censored else hi, low, high)


def mean_within(values, low: float = -np.inf, high: float = np.inf, rate: bool = False) -> str:
    """Whether the 95% t-interval of the seeds' mean lies within ``[low, high]``; for a ``rate`` (a success rate)
    the interval is cut to the rates that can be, 0-1."""
    _, lo, hi = stats.t_interval(values, bounds=RATE if rate else None)
    return stats.state_in(lo, hi, low, high)


def smaller(a: Times | tuple, b: Times | tuple) -> str:
    """The state of "``a``'s seeds have smaller values than ``b``'s" (:func:`~twolink_edu.stats.compare`)."""
    return stats.compare(a if isinstance(a, Times) else np.asarray(a), b if isinstance(b, Times) else np.asarray(b))[0]


def scaled(times: Times, factor: float) -> Times:
    return Times(tuple(v * factor for v in times.values), times.censored)


def controlled_seconds(s: Mapping[str, CurveSummary], ctx: Context, key: str, steps: str, what: str) -> Times:
    """A curve's seconds (``wall_s``) or core-seconds (``core_s``) to a level at the controlled cost per env step."""
    from twolink_edu.timing import per_step

    return scaled(getattr(s[key], steps), per_step(ctx.timing, _name(key), what))


def _fastest(steps: str, level: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        if ctx.timing is None:
            return Evidence("no controlled timing", INCONCLUSIVE)
        wall = {k: controlled_seconds(s, ctx, k, steps, "wall_s") for k in FIG6}
        core = {k: controlled_seconds(s, ctx, k, steps, "core_s") for k in FIG6}
        numbers = "; ".join(
            f"{_name(k)} {wall[k].text()} s, core-seconds median {Times.show(*core[k].median())}" for k in FIG6
        )
        state = stats.all_of(smaller(wall["fig6/A3C"], wall[k]) for k in ("fig6/DDPG", "fig6/DPPO"))
        return Evidence(f"controlled wall seconds to {level}: {numbers}", state)

    return measure


def _abrupt(rises: tuple[Rise, ...], lo: float = 250, hi: float = 1000) -> tuple[int, str]:
    """Seeds whose largest late rise ends within ``lo``-``hi`` and is above gradual learning's (p <= 0.05), and
    the state: holds with at least 3 of 5 such seeds, does not hold with at most 1 (the 1 in 5 noise alone
    flags often enough), inconclusive with 2."""
    k = sum(1 for r in rises if lo <= r.end <= hi and r.p <= ABRUPT_P)
    return k, HOLDS if k >= 3 else FAILS if k <= 1 else INCONCLUSIVE


def _rises_text(rises: tuple[Rise, ...]) -> str:
    return ", ".join(f"{100 * r.share:.0f}% at {r.end:.0f} (gradual 95th pct {100 * r.null_95:.0f}%, p={r.p:.3f})"
                     for r in rises)  # fmt: skip


def _abruptly(field: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        rises = getattr(s["fig6/DPPO"], "rises" if field == "return" else "rises_success")
        k, state = _abrupt(rises)
        what = "return" if field == "return" else "success rate"
        return Evidence(f"largest late 100-episode rise of the {what} (share of its whole rise, where it ends, "
                        f"against gradual learning): {_rises_text(rises)}; abrupt within 250-1000: {k}/{len(rises)}",
                        state)  # fmt: skip

    return measure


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


def _stable(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
    d = s["fig6/DDPG"]
    lo, hi = PAPER_WINDOW
    if len(d.return_curve) < hi:
        return Evidence(f"the runs are shorter than the paper's window (episodes {lo}-{hi})", INCONCLUSIVE)
    peak = int(np.argmax(d.return_curve[lo - 1 : hi])) + lo
    early, late = mean_within(d.early_peaks, 65, 85), mean_within(d.train_return, 65, 85)
    transient = "; so about 75 only transiently" if early != FAILS and late == FAILS else ""
    return Evidence(
        f"highest smoothed return in episodes {lo}-{hi}: {per_seed(d.early_peaks)}, the seed-mean curve's "
        f"{d.return_curve[peak - 1]:.1f} at episode {peak}; last 100 episodes: {per_seed(d.train_return)}{transient}",
        stats.all_of([early, late]),
    )


def _beats(field: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        d = s["fig6/DDPG"]
        if field == "return":
            mine, theirs, scale, unit = d.eval_returns, {k: c.mean_return for k, c in ctx.control.items()}, 1, ""
        else:
            mine, theirs, scale, unit = d.eval_successes, {k: c.success_rate for k, c in ctx.control.items()}, 100, "%"
        state = stats.all_of(mean_within(mine, v, rate=field != "return") for v in theirs.values())
        shown = ", ".join(f"{k} {scale * v:.{1 if scale == 1 else 0}f}{unit}" for k, v in theirs.items())
        digits = 2 if scale == 1 else 0
        return Evidence(f"evaluation {field} DDPG {per_seed(mine, unit, scale, digits)}; {shown}", state)

    return measure


def _less_well(field: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        a3c, ddpg = s["fig6/A3C"], s["fig6/DDPG"]
        if field == "return":
            return Evidence(
                f"final training return A3C {per_seed(a3c.train_return)}, DDPG {per_seed(ddpg.train_return)}",
                smaller(a3c.train_return, ddpg.train_return),
            )
        states = [smaller(a3c.eval_successes, ddpg.eval_successes)]
        numbers = f"evaluation success A3C {per_seed(a3c.eval_successes, '%', 100, 0)}"
        if a3c.sampled:
            states.append(smaller(tuple(x for x, _ in a3c.sampled), ddpg.eval_successes))
            numbers += f", acting as trained {per_seed(tuple(x for x, _ in a3c.sampled), '%', 100, 0)}"
        return Evidence(f"{numbers}; DDPG {per_seed(ddpg.eval_successes, '%', 100, 0)}", stats.all_of(states))

    return measure


def _most_stable(attr: str, scale: float, unit: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        values = {k: getattr(s[k], attr) for k in FIG6}
        state = stats.all_of(smaller(values["fig6/DDPG"], values[k]) for k in ("fig6/A3C", "fig6/DPPO"))
        digits = 2 if scale == 1 else 1
        return Evidence(", ".join(f"{_name(k)} {per_seed(v, unit, scale, digits)}" for k, v in values.items()), state)

    return measure


COMPARED = (
    "holds if a one-sided exact rank test over the seeds (Gehan's, which counts a seed that never got there as at "
    "least the budget) finds the claimed order at p <= 0.05, does not hold if it finds the reverse, inconclusive "
    "otherwise"
)
WITHIN = (
    "holds if the interval from the fastest to the slowest seed (93.75% for the median of 5) lies within the range, "
    "does not hold if it lies outside, inconclusive if it straddles a bound"
)
MEAN_WITHIN = (
    "holds if the 95% t-interval of the seed mean lies {}, does not hold if it lies {}, inconclusive if it straddles"
)


def _converges(attr: str, what: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        t = getattr(s["fig6/DDPG"], attr)
        return Evidence(f"episodes to {what}: {t.text()}", within(t, 75, 300))

    return measure


def _param_faster(attr: str, what: str) -> Callable[[Mapping[str, CurveSummary], Context], Evidence]:
    def measure(s: Mapping[str, CurveSummary], ctx: Context) -> Evidence:
        extra = f"; {_crossing_text(crossing(s, PARAM, ACTION))}" if attr == "to_return" else ""
        return Evidence(
            f"episodes to {what}: parameter noise {getattr(s[PARAM], attr).text()}, action noise "
            f"{getattr(s[ACTION], attr).text()}{extra}",
            smaller(getattr(s[PARAM], attr), getattr(s[ACTION], attr)),
        )

    return measure


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "DDPG converges after about 150 episodes.",
        ("fig6/DDPG",),
        Reading(
            _converges("to_return", "90% of its rise in return"),
            "the seeds' episodes until the smoothed return has made 90% of its rise lie within a factor 2 of 150 "
            f"(75-300): {WITHIN}",
        ),
        Reading(
            _converges("to_90", "90% success"),
            f"the seeds' episodes to 90% success lie within a factor 2 of 150 (75-300): {WITHIN}",
        ),
    ),
    Claim(
        'DDPG\'s reward is "stable at about 75".',
        ("fig6/DDPG",),
        Reading(
            _stable,
            "both where the paper places it (the highest smoothed return within episodes 100-200) and at the end "
            "(the last 100 episodes) the return is within 65-85: "
            + MEAN_WITHIN.format("inside", "outside")
            + " (for both)",
        ),
        None,  # a claim about the reward's level only
    ),
    Claim(
        "A3C trains fastest in wall-clock time.",
        FIG6,
        Reading(
            _fastest("steps_to_return", "90% of the rise in return"),
            "A3C's seeds reach 90% of their rise in return in fewer controlled wall-clock seconds than DDPG's and "
            "than DPPO's (each run's env steps there at its learner's cost per step, timed alone on an idle "
            f"machine): {COMPARED}, for both",
        ),
        Reading(
            _fastest("steps_to_90", "90% success"),
            "A3C's seeds reach 90% success in fewer controlled wall-clock seconds than DDPG's and than DPPO's "
            f"(a seed that never gets there counts as at least its whole run): {COMPARED}, for both",
        ),
    ),
    Claim(
        "A3C converges less well than DDPG.",
        ("fig6/DDPG", "fig6/A3C"),
        Reading(_less_well("return"), f"A3C's final 100-episode training return is below DDPG's: {COMPARED}"),
        Reading(
            _less_well("success"),
            "A3C's final policies succeed less often on the evaluation set than DDPG's, with the mean action and "
            f"acting as trained (sampled actions): {COMPARED}, for both",
        ),
    ),
    Claim(
        "DPPO changes abruptly after about 500 episodes.",
        ("fig6/DPPO",),
        Reading(
            _abruptly("return"),
            "the smoothed return's largest 100-episode rise after episode 250 ends within 250-1000 and is larger "
            "than gradual learning gives (p <= 0.05 against 200 resamples of the seed's own noise around the best "
            "exponential approach to a plateau): holds in at least 3 of 5 seeds, does not hold in at most 1, "
            "inconclusive in 2",
        ),
        Reading(
            _abruptly("success"),
            "the same of the success rate (its episodes resampled as Bernoulli draws around the gradual curve): "
            "holds in at least 3 of 5 seeds, does not hold in at most 1, inconclusive in 2",
        ),
    ),
    Claim(
        "DDPG is the most stable of the three.",
        FIG6,
        Reading(
            _most_stable("fluctuations", 1, ""),
            "DDPG's smoothed return fluctuates less over the last 1000 episodes (std of the 100-episode mean) than "
            f"A3C's and than DPPO's: {COMPARED}, for both",
        ),
        Reading(
            _most_stable("fluctuations_success", 100, "%"),
            f"DDPG's smoothed success rate fluctuates less over the last 1000 episodes than A3C's and DPPO's: "
            f"{COMPARED}, for both",
        ),
    ),
    Claim(
        "After about 400 episodes, parameter noise converges much faster than action noise.",
        (ACTION, PARAM),
        Reading(
            _param_faster("to_return", "90% of the rise in return"),
            "parameter noise's seeds make 90% of their rise in return in fewer episodes than action noise's "
            f"(a speed; where its return curve passes action noise's is shown too): {COMPARED}",
        ),
        Reading(
            _param_faster("to_90", "90% success"),
            f"parameter noise's seeds reach 90% success in fewer episodes than action noise's: {COMPARED}",
        ),
    ),
    Claim(
        "DDPG beats traditional control.",
        ("fig6/DDPG",),
        Reading(
            _beats("return"),
            "DDPG's final policies earn more on the evaluation set than each traditional controller (the IK "
            "controller and the task-space controller of chapter 02): " + MEAN_WITHIN.format("above", "below"),
        ),
        Reading(
            _beats("success"),
            "DDPG's final policies succeed at least as often as each traditional controller: "
            + MEAN_WITHIN.format("at or above", "below"),
        ),
    ),
)


@dataclass(frozen=True)
class Verdict:
    """A claim read one way: the numbers measured and the verdict (a state, "not measured", or "-")."""

    claim: Claim
    reading: str  # "return" or "success"
    numbers: str
    verdict: str

    @property
    def criterion(self) -> str:
        reading = self.claim.readings[self.reading]
        return reading.criterion if reading else "(no such reading)"


def verdicts(summaries: Mapping[str, CurveSummary], ctx: Context) -> list[Verdict]:
    """Every claim under both readings, from summaries keyed "fig6/DDPG" etc. and the :class:`Context`.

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
                found = reading.measure(summaries, ctx)
                out.append(Verdict(claim, name, found.numbers, found.state))
    return out


def with_sampled(summaries: Mapping[str, CurveSummary], runs: Mapping[str, list[StoredRun]]) -> None:
    """Fill ``sampled`` of the on-policy curves (A3C, DPPO) among ``summaries`` from the shipped record of their
    runs' evaluations with sampled actions (:mod:`twolink_edu.book.sampled`); runs it does not hold stay unsampled."""
    from twolink_edu.book import sampled

    record = sampled.read()
    for name, stored in runs.items():
        found = [sampled.of(r, record) for r in stored]
        if name in summaries and stored and all(found):
            summaries[name].sampled = tuple((f["success_rate"], f["mean_return"]) for f in found)


def control_results(env: Any, episodes: int = 100) -> dict[str, Any]:
    """The traditional controllers of chapter 02 on ``env``'s evaluation set, by the names the verdicts print."""
    from twolink_edu.control import IKController, TaskSpaceController
    from twolink_edu.evaluation import evaluate

    return {
        "IK controller": evaluate(IKController(), env, episodes=episodes),
        "task-space controller": evaluate(TaskSpaceController(), env, episodes=episodes),
    }


def paper_summaries(results_dir: Any = None) -> dict[str, CurveSummary]:
    """The summaries of Figs. 6 and 7's curves in ``results_dir`` (the committed runs), the on-policy ones sampled."""
    from twolink_edu import experiments

    results_dir = RESULTS_DIR if results_dir is None else results_dir
    runs = {
        f"{figure}/{curve}": stored
        for figure in PAPER_FIGURES
        for curve, stored in experiments.stored_runs(figure, results_dir).items()
    }
    summaries = {key: summarise(stored) for key, stored in runs.items()}
    with_sampled(summaries, runs)
    return summaries


if __name__ == "__main__":  # the README's results section (twolink_edu.book.report, which reads this module)
    from twolink_edu.book.report import results_markdown

    print(results_markdown())
