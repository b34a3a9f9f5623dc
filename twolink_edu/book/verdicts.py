"""The paper's claims, measured (chapter 10): summaries of stored runs and a verdict per claim.

Each :class:`Claim` states what the paper says, the numbers that test it, and the criterion that
turns them into a verdict -- written down before looking, so that the verdict is not a matter of
taste.  A verdict has one of four states (:mod:`twolink_edu.stats`): "holds", "does not hold",
"inconclusive" when the interval of the measured quantity straddles the criterion's bound or a
comparison is significant neither way, or "not applicable: no learning" when a reading of speed or
stability (:data:`NEEDS_A_RISE`) is judged on a curve that never rose; "not measured" when the runs
it needs are missing.  Every verdict prints its per-seed values or its interval beside the state.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np

from twolink_edu import config, stats
from twolink_edu.curves import (
    NULL_RESAMPLES,
    RISE,
    RISE_RESAMPLES,
    Rise,
    episodes_to_return,
    episodes_to_success,
    late_fluctuation,
    rise_against_gradual,
    rose,
    steps_at,
)
from twolink_edu.runs import RESULTS_DIR, StoredRun
from twolink_edu.stats import FAILS, HOLDS, INCONCLUSIVE, NO_LEARNING, Times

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
    rose: tuple[bool, ...] = ()  # whether each seed's return rose at all (curves.rose)
    rose_success: tuple[bool, ...] = ()

    def never_rose(self, field: str) -> bool:
        """Whether the curve's ``field`` ("return" or "success") never rose: more than half its seeds did not."""
        rose = self.rose if field == "return" else self.rose_success
        return 2 * (len(rose) - sum(rose)) > len(rose)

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
        m, lo, hi = stats.t_interval(self.eval_successes, bounds=RATE)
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
        rose=tuple(rose(x, "return", s) for x, s in zip(h, seeds, strict=True)),
        rose_success=tuple(rose(x, "success", s) for x, s in zip(h, seeds, strict=True)),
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


def controlled_seconds(s: Mapping[str, CurveSummary], ctx: Context, key: str, steps: str, what: str) -> Times:
    """A curve's seconds (``wall_s``) or core-seconds (``core_s``) to a level at the controlled cost per env step."""
    from twolink_edu.timing import per_step

    return getattr(s[key], steps).scaled(per_step(ctx.timing, _name(key), what))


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


def _rises_text(rises: tuple[Rise, ...]) -> str:
    return ", ".join(f"{100 * r.share:.0f}% at {r.end:.0f} (gradual 95th pct {100 * r.null_95:.0f}%, p={r.p:.3f})"
                     for r in rises)  # fmt: skip


def _name(key: str) -> str:
    return key.split("/")[1]


@dataclass(frozen=True)
class Evidence:
    """What a reading measured: the numbers it prints and the state they give ("holds", "does not hold",
    "inconclusive")."""

    numbers: str
    state: str


@dataclass(frozen=True)
class Context:
    """What the claims read besides the learners' runs.

    ``control``: each traditional controller's :class:`~twolink_edu.evaluation.EvalResult` on the
    evaluation set, by name; ``timing``: a controlled timing record (:mod:`twolink_edu.timing`) or None.
    """

    control: Mapping[str, Any]
    timing: Mapping[str, Any] | None = None


Summaries = Mapping[str, CurveSummary]
SEEDS = config.RUN_SEEDS
"""The seeds of each curve a verdict reads."""
COMPARED = (
    "holds if a one-sided exact rank test over the seeds (Gehan's, which counts a seed that never got there as at "
    "least its budget, every seed first censored at the smallest budget of the seeds compared) finds the claimed "
    f"order at p <= {stats.ALPHA:g}, does not hold if it finds the reverse, inconclusive otherwise"
)
WITHIN = (
    f"holds if the interval from the fastest to the slowest seed ({100 * stats.median_coverage(SEEDS):g}% for the "
    f"median of {SEEDS}) lies within the range, does not hold if it lies outside, inconclusive if it straddles a bound"
)
MEAN_WITHIN = (
    f"holds if the {100 * stats.LEVEL:g}% t-interval of the seed mean lies {{}}, does not hold if it lies {{}}, "
    "inconclusive if it straddles"
)


NEEDS_A_RISE = {
    "to_return": "return",
    "steps_to_return": "return",
    "fluctuations": "return",
    "to_90": "success",
    "steps_to_90": "success",
    "fluctuations_success": "success",
}
"""The quantities of speed and stability, each with the field whose rise it presupposes: how soon a curve makes its
rise, or how little it wavers late, says nothing of a curve that never rose (it is then "not applicable: no
learning", :data:`~twolink_edu.stats.NO_LEARNING`).  A level (a return, an evaluation success) needs no rise."""
NO_RISE = (
    "not applicable: no learning where a curve's {} never rose (more than half its seeds rise, from the first full "
    "100-episode window to the highest 100-episode mean, no more than their own episodes in random order do: "
    f"p > {stats.ALPHA:g} against {RISE_RESAMPLES} shuffles)"
)


def flat(s: Summaries, keys: tuple[str, ...], attr: str) -> list[str]:
    """Those of the curves ``keys`` whose field that ``attr`` presupposes (:data:`NEEDS_A_RISE`) never rose."""
    field_ = NEEDS_A_RISE.get(attr)
    return [k for k in keys if field_ is not None and s[k].never_rose(field_)]


def _flat_text(s: Summaries, keys: list[str], attr: str) -> str:
    """``"; A3C's success never rose (0/5 seeds rose)"`` for each of ``keys`` (nothing if none)."""
    field_ = NEEDS_A_RISE.get(attr, "")
    rises = {k: s[k].rose if field_ == "return" else s[k].rose_success for k in keys}
    return "".join(f"; {_name(k)}'s {field_} never rose ({sum(r)}/{len(r)} seeds rose)" for k, r in rises.items())


class Reading:
    """One way to read a claim, written as data: its fields say what is measured (which curves, which quantity, over
    which window) and the bound or order it is held to.  :meth:`measure` turns the runs' summaries into the
    :class:`Evidence` and :attr:`criterion` says the same rule in words, both from those fields, so the verdict and
    the criterion printed beside it cannot disagree.  One subclass per kind of test."""

    curves: tuple[str, ...] = ()

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        raise NotImplementedError

    @property
    def criterion(self) -> str:
        raise NotImplementedError


@dataclass(frozen=True)
class OfOneCurve(Reading):
    """A reading of one curve's seeds (``curve``: "fig6/DDPG", say)."""

    curve: str

    @property
    def curves(self) -> tuple[str, ...]:
        return (self.curve,)


@dataclass(frozen=True)
class EpisodesNear(OfOneCurve):
    """A curve's seeds reach a level (``attr``: their episodes to it) within ``factor`` of the paper's ``claimed``.

    Shown in chapter 10.
    """

    attr: str
    what: str
    claimed: float
    factor: float = 2.0

    def bounds(self) -> tuple[float, float]:
        return self.claimed / self.factor, self.claimed * self.factor

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        t, never = getattr(s[self.curve], self.attr), flat(s, self.curves, self.attr)
        state = NO_LEARNING if never else within(t, *self.bounds())
        return Evidence(f"episodes to {self.what}: {t.text()}{_flat_text(s, never, self.attr)}", state)

    @property
    def criterion(self) -> str:
        lo, hi = self.bounds()
        return (f"the seeds' episodes to {self.what} lie within a factor {self.factor:g} of {self.claimed:g} "
                f"({lo:g}-{hi:g}): {WITHIN}; {NO_RISE.format(NEEDS_A_RISE[self.attr])}")  # fmt: skip


@dataclass(frozen=True)
class LevelIn(OfOneCurve):
    """A curve's return lies within ``low``-``high`` both where the paper places it (the highest smoothed return
    within :data:`PAPER_WINDOW`, as :func:`summarise` finds it) and at the end (the last 100 episodes)."""

    low: float
    high: float

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        d, (lo, hi) = s[self.curve], PAPER_WINDOW
        if len(d.return_curve) < hi:
            return Evidence(f"the runs are shorter than the paper's window (episodes {lo}-{hi})", INCONCLUSIVE)
        peak = int(np.argmax(d.return_curve[lo - 1 : hi])) + lo
        early, late = (mean_within(v, self.low, self.high) for v in (d.early_peaks, d.train_return))
        transient = "; so about 75 only transiently" if early != FAILS and late == FAILS else ""
        return Evidence(
            f"highest smoothed return in episodes {lo}-{hi}: {per_seed(d.early_peaks)}, the seed-mean curve's "
            f"{d.return_curve[peak - 1]:.1f} at episode {peak}; last 100 episodes: {per_seed(d.train_return)}"
            f"{transient}",
            stats.all_of([early, late]),
        )

    @property
    def criterion(self) -> str:
        lo, hi = PAPER_WINDOW
        return (f"both where the paper places it (the highest smoothed return within episodes {lo}-{hi}) and at the "
                f"end (the last 100 episodes) the return is within {self.low:g}-{self.high:g}: "
                + MEAN_WITHIN.format("inside", "outside") + " (for both)")  # fmt: skip


@dataclass(frozen=True)
class Smaller(Reading):
    """``first``'s seeds have smaller values of ``attr`` than each of ``others``' seeds (one-sided rank tests).

    ``words`` completes "<first>'s ... than <other>'s" in the criterion; ``label`` heads the numbers
    (per seed, ``scale``-d, in ``unit``).
    """

    first: str
    others: tuple[str, ...]
    attr: str
    words: str
    label: str
    unit: str = ""
    scale: float = 1.0
    digits: int = 1
    sep: ClassVar[str] = ", "  # between the curves' numbers

    @property
    def curves(self) -> tuple[str, ...]:
        return (self.first, *self.others)

    def values(self, s: Summaries, ctx: Context, key: str) -> Times | tuple:
        """A curve's value per seed (a :class:`~twolink_edu.stats.Times` where some seeds never got there)."""
        return getattr(s[key], self.attr)

    def show(self, s: Summaries, ctx: Context, key: str) -> str:
        v = self.values(s, ctx, key)
        return v.text() if isinstance(v, Times) else per_seed(v, self.unit, self.scale, self.digits)

    def more(self, s: Summaries, ctx: Context) -> tuple[str, list[str]]:
        """Numbers and states a subclass adds (nothing here)."""
        return "", []

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        """One rank test of ``first`` against each of ``others``; a pair with a curve that never rose (where the
        quantity is one of speed or stability, :data:`NEEDS_A_RISE`) is not applicable, and :func:`stats.all_of`
        combines the pairs."""
        first, never = self.values(s, ctx, self.first), flat(s, self.curves, self.attr)
        states = [
            NO_LEARNING if {self.first, k} & set(never) else smaller(first, self.values(s, ctx, k)) for k in self.others
        ]
        extra, also = self.more(s, ctx)
        shown = self.sep.join(f"{_name(k)} {self.show(s, ctx, k)}" for k in self.curves)
        return Evidence(f"{self.label}: {shown}{extra}{_flat_text(s, never, self.attr)}", stats.all_of(states + also))

    @property
    def criterion(self) -> str:
        than = " and than ".join(f"{_name(k)}'s" for k in self.others)
        rule = f"{_name(self.first)}'s {self.words} than {than}: {COMPARED}" + (", for both" * (len(self.others) > 1))
        return rule + (f"; {NO_RISE.format(NEEDS_A_RISE[self.attr])}" if self.attr in NEEDS_A_RISE else "")


@dataclass(frozen=True)
class SmallerInSeconds(Smaller):
    """:class:`Smaller` of the controlled wall-clock seconds to a level: each run's env steps to it (``attr``) at its
    learner's cost per env step, timed alone on an idle machine (:mod:`twolink_edu.timing`)."""

    sep: ClassVar[str] = "; "

    def values(self, s: Summaries, ctx: Context, key: str) -> Times:
        return controlled_seconds(s, ctx, key, self.attr, "wall_s")

    def show(self, s: Summaries, ctx: Context, key: str) -> str:
        from twolink_edu.timing import per_step

        wall = f"{self.values(s, ctx, key).text()} s"
        if np.isnan(per_step(ctx.timing, _name(key), "core_s")):
            return wall  # a record of the runs' own times: no core-seconds
        core = controlled_seconds(s, ctx, key, self.attr, "core_s")
        return f"{wall}, core-seconds median {Times.show(*core.median())}"

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        return Evidence("no controlled timing", INCONCLUSIVE) if ctx.timing is None else super().measure(s, ctx)


@dataclass(frozen=True)
class SmallerAlsoSampled(Smaller):
    """:class:`Smaller` of the evaluation success, and again with ``first`` acting as trained (sampled actions)."""

    def more(self, s: Summaries, ctx: Context) -> tuple[str, list[str]]:
        sampled = tuple(x for x, _ in s[self.first].sampled)
        if not sampled:
            return "", []
        shown = f"; {_name(self.first)} acting as trained {per_seed(sampled, self.unit, self.scale, self.digits)}"
        return shown, [smaller(sampled, self.values(s, ctx, k)) for k in self.others]


@dataclass(frozen=True)
class SmallerAndCrossing(Smaller):
    """:class:`Smaller`, with the episode from which ``first``'s return curve stays above the other's shown too."""

    def more(self, s: Summaries, ctx: Context) -> tuple[str, list[str]]:
        return f"; {_crossing_text(crossing(s, self.first, self.others[0]))}", []


@dataclass(frozen=True)
class AbruptRise(OfOneCurve):
    """A curve changes abruptly: in at least ``holds_from`` seeds its largest 100-episode rise after episode
    ``RISE["after"]`` ends within ``window`` and is larger than gradual learning gives (``p`` or less); it does not
    hold in at most ``fails_to`` seeds (noise alone flags 1 in 5 often enough), inconclusive in between."""

    field: str  # "return" or "success"
    window: tuple[float, float] = (250, 1000)
    p: float = stats.ALPHA
    holds_from: int = 3
    fails_to: int = 1

    def abrupt(self, rise: Rise) -> bool:
        """Whether one seed's rise is abrupt: it ends within ``window`` and gradual learning gives it ``p`` or less."""
        lo, hi = self.window
        return bool(lo <= rise.end <= hi and rise.p <= self.p)

    def state(self, abrupt: int) -> str:
        """The verdict when ``abrupt`` of the seeds are."""
        return HOLDS if abrupt >= self.holds_from else FAILS if abrupt <= self.fails_to else INCONCLUSIVE

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        rises = getattr(s[self.curve], "rises" if self.field == "return" else "rises_success")
        lo, hi = self.window
        k = sum(self.abrupt(r) for r in rises)
        state = self.state(k)
        what = "return" if self.field == "return" else "success rate"
        return Evidence(f"largest late 100-episode rise of the {what} (share of its whole rise, where it ends, "
                        f"against gradual learning): {_rises_text(rises)}; abrupt within {lo:g}-{hi:g}: "
                        f"{k}/{len(rises)}", state)  # fmt: skip

    @property
    def criterion(self) -> str:
        lo, hi = self.window
        return (f"the smoothed {'return' if self.field == 'return' else 'success rate'}'s largest 100-episode rise "
                f"after episode {RISE['after']} ends within {lo:g}-{hi:g} and is larger than gradual learning gives "
                f"(p <= {self.p:g} against {NULL_RESAMPLES} resamples: the steepest gradual curve that fits the seed "
                "about as well as the best one -- an exponential approach or a logistic from any onset that, "
                f"noise-free, makes at most {100 * stats.GRADUAL_MOST:g}% of its rise in any such 100 episodes -- plus "
                f"the seed's own residuals in blocks of {stats.BLOCK} episodes from anywhere in the run, scaled to "
                "the spread where they land): holds in at least "
                f"{self.holds_from} of {SEEDS} seeds, does not hold in at most {self.fails_to}, "
                "inconclusive in between")  # fmt: skip


@dataclass(frozen=True)
class AboveEach(OfOneCurve):
    """A curve's final policies do at least as well on the evaluation set as each traditional controller: the 95%
    t-interval of its seeds' mean ``field`` ("return" or "success") lies above the controller's."""

    field: str
    words: str

    def measure(self, s: Summaries, ctx: Context) -> Evidence:
        d, rate = s[self.curve], self.field != "return"
        mine = d.eval_successes if rate else d.eval_returns
        theirs = {k: c.success_rate if rate else c.mean_return for k, c in ctx.control.items()}
        state = stats.all_of(mean_within(mine, v, rate=rate) for v in theirs.values())
        scale, unit = (100, "%") if rate else (1, "")
        shown = ", ".join(f"{k} {scale * v:.{0 if rate else 1}f}{unit}" for k, v in theirs.items())
        return Evidence(f"evaluation {self.field} {_name(self.curve)} {per_seed(mine, unit, scale, 0 if rate else 2)}; "
                        f"{shown}", state)  # fmt: skip

    @property
    def criterion(self) -> str:
        return (f"{_name(self.curve)}'s final policies {self.words} each traditional controller (the IK controller "
                "and the task-space controller of chapter 02): "
                + MEAN_WITHIN.format("at or above" if self.field == "success" else "above", "below"))  # fmt: skip


@dataclass(frozen=True)
class Claim:
    """A statement of the paper, read two ways.

    ``by_return`` is the paper's own reading: the smoothed training return its figures plot.
    ``by_success`` is the task's: reaching and holding the target (90% success over 100 episodes,
    or success on the evaluation set).  The book's verdict is the task's reading, because the
    return can be raised by the reward's loophole; None where a claim has no such reading.
    """

    text: str
    by_return: Reading | None
    by_success: Reading | None

    @property
    def readings(self) -> dict[str, Reading | None]:
        return {"return": self.by_return, "success": self.by_success}

    @property
    def needs(self) -> tuple[str, ...]:
        """The curves its readings compare, as "fig6/DDPG"."""
        return tuple(dict.fromkeys(k for r in self.readings.values() if r for k in r.curves))


READINGS = {"return": "the paper's reading (return)", "success": "the task's reading (success)"}

PAPER_FIGURES = ("fig6", "fig7")
"""The paper's own experiments: the curves every claim is first judged on."""
DDPG, FIG6 = "fig6/DDPG", ("fig6/DDPG", "fig6/A3C", "fig6/DPPO")
PARAM, ACTION = "fig7/parameter noise", "fig7/action noise"
RATE_SHOWN = {"unit": "%", "scale": 100, "digits": 0}

CLAIMS: tuple[Claim, ...] = (
    Claim(
        "DDPG converges after about 150 episodes.",
        EpisodesNear(DDPG, "to_return", "90% of its rise in return", claimed=150),
        EpisodesNear(DDPG, "to_90", "90% success", claimed=150),
    ),
    Claim(
        'DDPG\'s reward is "stable at about 75".',
        LevelIn(DDPG, low=65, high=85),
        None,  # a claim about the reward's level only
    ),
    Claim(
        "A3C trains fastest in wall-clock time.",
        SmallerInSeconds(
            "fig6/A3C",
            (DDPG, "fig6/DPPO"),
            "steps_to_return",
            "seeds reach 90% of their rise in return in fewer controlled wall-clock seconds",
            "controlled wall seconds to 90% of the rise in return",
        ),
        SmallerInSeconds(
            "fig6/A3C",
            (DDPG, "fig6/DPPO"),
            "steps_to_90",
            "seeds reach 90% success in fewer controlled wall-clock seconds (a seed that never gets "
            "there counts as at least its whole run)",
            "controlled wall seconds to 90% success",
        ),
    ),
    Claim(
        "A3C converges less well than DDPG.",
        Smaller(
            "fig6/A3C", (DDPG,), "train_return", "final 100-episode training return is lower", "final training return"
        ),
        SmallerAlsoSampled(
            "fig6/A3C",
            (DDPG,),
            "eval_successes",
            "final policies succeed less often on the evaluation set, with the mean action and acting "
            "as trained (sampled actions),",
            "evaluation success",
            **RATE_SHOWN,
        ),
    ),
    Claim(
        "DPPO changes abruptly after about 500 episodes.",
        AbruptRise("fig6/DPPO", "return"),
        AbruptRise("fig6/DPPO", "success"),
    ),
    Claim(
        "DDPG is the most stable of the three.",
        Smaller(
            DDPG,
            ("fig6/A3C", "fig6/DPPO"),
            "fluctuations",
            "smoothed return fluctuates less over the last 1000 episodes (std of the 100-episode mean)",
            "std of the smoothed return over the last 1000 episodes",
            digits=2,
        ),
        Smaller(
            DDPG,
            ("fig6/A3C", "fig6/DPPO"),
            "fluctuations_success",
            "smoothed success rate fluctuates less over the last 1000 episodes",
            "std of the smoothed success rate over the last 1000 episodes",
            unit="%",
            scale=100,
        ),
    ),
    Claim(
        "After about 400 episodes, parameter noise converges much faster than action noise.",
        SmallerAndCrossing(
            PARAM,
            (ACTION,),
            "to_return",
            "seeds make 90% of their rise in return in fewer episodes",
            "episodes to 90% of the rise in return",
        ),
        Smaller(PARAM, (ACTION,), "to_90", "seeds reach 90% success in fewer episodes", "episodes to 90% success"),
    ),
    Claim(
        "DDPG beats traditional control.",
        AboveEach(DDPG, "return", "earn more on the evaluation set than"),
        AboveEach(DDPG, "success", "succeed at least as often as"),
    ),
)
"""The paper's claims, each reading as data: what the verdicts (and chapter 10, and the README) are judged by."""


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


def control_results(env: Any, episodes: int = 100, gains: Mapping[str, float] | None = None) -> dict[str, Any]:
    """The traditional controllers of chapter 02 on ``env``'s evaluation set, by the names the verdicts print.

    Each keeps the nominal model (links of 100, no delay) whatever arm ``env`` is, in the arm's space: on the spatial
    arm, their 3-D forms (chapter 11).  ``gains``: a controller's gain by name (a tuned one, :mod:`twolink_edu.tuning`);
    the others keep their defaults."""
    from twolink_edu.envs import make_env
    from twolink_edu.evaluation import evaluate
    from twolink_edu.task import ReachTask
    from twolink_edu.tuning import CONTROLLERS, controller

    task = ReachTask(dims=make_env(env).unwrapped.task.dims)  # the nominal model, not the arm's own links
    gains = gains or {}
    return {name: evaluate(controller(name, task, gains.get(name)), env, episodes=episodes) for name in CONTROLLERS}


def paper_summaries(results_dir: Any = None, arm: str = "") -> dict[str, CurveSummary]:
    """The summaries of Figs. 6 and 7's curves in ``results_dir`` (the committed runs), the on-policy ones sampled.

    ``arm="_3d"``: the same curves trained on the spatial arm (``fig6_3d``, ``fig7_3d``, chapter 11), under the same
    keys ("fig6/DDPG", ...), so that every claim is judged on them by the same code; only finished curves (every seed
    at the paper's budget) are read, and a claim whose curves are not finished is "not measured".
    """
    from twolink_edu import experiments

    results_dir = RESULTS_DIR if results_dir is None else results_dir
    read = experiments.complete if arm else experiments.stored_runs
    runs = {
        f"{figure}/{curve}": stored
        for figure in PAPER_FIGURES
        for curve, stored in read(figure + arm, results_dir).items()
    }
    summaries = {key: summarise(stored) for key, stored in runs.items()}
    with_sampled(summaries, runs)
    return summaries
