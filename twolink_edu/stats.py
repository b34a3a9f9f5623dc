"""Statistics for a handful of seeds (chapters 08 and 10): intervals, censored times, a rank test, a verdict's state.

Five seeds are few.  A percentile bootstrap of their mean is too narrow (it resamples five values
and so never sees more spread than they show); the t-interval is the textbook answer for a mean
of few roughly normal values.  A time to reach a level is *censored*: a seed that never gets there
within the budget took at least the budget, and dropping it flatters the rest.  So:

* :func:`t_interval` -- a mean and its 95% t-interval (Student's t with ``n - 1`` degrees of freedom);
* :class:`Times` -- per-seed times with censoring and each seed's budget, their Kaplan-Meier median and the
  interval between the smallest and largest seed (for 5 seeds a 93.75% interval of the median: the widest
  distribution-free one 5 values give);
* :func:`rank_test` -- Gehan's generalisation of the Wilcoxon-Mann-Whitney test to censored values,
  exact over all relabelings of the seeds, every seed first censored at the smallest budget of all
  (:func:`common_censoring`): is one curve's value smaller than another's?
* :func:`rise_against_shuffles` -- whether a curve rose at all: its rise against its own episodes in random order;
* :func:`state_in`, :func:`state_of_test` -- the states of a verdict: "holds", "does not hold" or
  "inconclusive" (the interval straddles the criterion's bound, or the test is significant neither way);
  a reading of speed or stability on a curve that never rose is "not applicable: no learning".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations

import numpy as np

HOLDS, FAILS, INCONCLUSIVE = "holds", "does not hold", "inconclusive"
NO_LEARNING = "not applicable: no learning"
"""The state of a reading of speed or stability judged on a curve that never rose (:func:`rise_against_shuffles`):
how soon or how steadily a flat curve gets somewhere says nothing about learning."""
STATES = (HOLDS, FAILS, INCONCLUSIVE, NO_LEARNING)
ALPHA = 0.05
"""One-sided level of :func:`rank_test` in :func:`state_of_test`."""
LEVEL = 0.95
"""The two-sided level of every t-interval a verdict reads (:func:`t_interval`)."""


def median_coverage(n: int) -> float:
    """How often the interval from the smallest to the largest of ``n`` values holds their distribution's median:
    ``1 - 2 / 2**n`` (93.75% for 5), whatever the distribution."""
    return 1.0 - 2.0 * 0.5**n


def t_cdf(t: float, df: int) -> float:
    """Student's t distribution function with a whole number ``df`` of degrees of freedom (closed form).

    With ``theta = atan(t / sqrt(df))``, P(|T| <= t) is a finite sum in ``cos(theta)`` (Abramowitz and Stegun
    26.7.3-4): odd ``df`` adds the terms to ``theta``, even ``df`` sums them times ``sin(theta)``.
    """
    if df < 1 or int(df) != df:
        raise ValueError(f"degrees of freedom must be a whole number >= 1, got {df!r}")
    theta = math.atan(abs(t) / math.sqrt(df))
    c2, s = math.cos(theta) ** 2, math.sin(theta)
    if df % 2:  # odd: (2/pi) (theta + sin cos (1 + 2/3 cos^2 + 2*4/(3*5) cos^4 + ...))
        term, total = 1.0, 1.0 if df > 1 else 0.0
        for k in range(1, (df - 3) // 2 + 1):
            term *= c2 * (2 * k) / (2 * k + 1)
            total += term
        within = 2 / math.pi * (theta + s * math.cos(theta) * total)
    else:  # even: sin (1 + 1/2 cos^2 + 1*3/(2*4) cos^4 + ...)
        term, total = 1.0, 1.0
        for k in range(1, (df - 2) // 2 + 1):
            term *= c2 * (2 * k - 1) / (2 * k)
            total += term
        within = s * total
    return 0.5 + math.copysign(within / 2, t)


def t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile of Student's t with ``df`` degrees of freedom (bisection on :func:`t_cdf`)."""
    if not 0 < p < 1:
        raise ValueError(f"p must be in (0, 1), got {p!r}")
    lo, hi = -1e6, 1e6
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if t_cdf(mid, df) < p else (lo, mid)
    return (lo + hi) / 2


def t_interval(values, level: float = LEVEL, bounds: tuple[float, float] | None = None) -> tuple[float, float, float]:
    """Mean of ``values`` (NaNs dropped) and its ``level`` t-interval; the interval is NaN with fewer than 2.

    ``bounds``: the values a quantity can take (``(0, 1)`` for a rate): the interval is cut to them.
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return (float("nan"),) * 3
    m = float(v.mean())
    if len(v) < 2:
        return m, float("nan"), float("nan")
    half = t_quantile(0.5 + level / 2, len(v) - 1) * float(v.std(ddof=1)) / math.sqrt(len(v))
    lo, hi = bounds if bounds is not None else (-math.inf, math.inf)
    return m, max(m - half, lo), min(m + half, hi)


def t_band(
    curves: np.ndarray, level: float = LEVEL, bounds: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`t_interval` at every point of ``curves`` (seeds x points): the mean curve and its band (cut to
    ``bounds``, as :func:`t_interval` cuts an interval: a success rate's band stays within 0-1)."""
    curves = np.asarray(curves, dtype=float)
    n = curves.shape[0]
    mean = curves.mean(axis=0)
    if n < 2:
        return mean, mean.copy(), mean.copy()
    half = t_quantile(0.5 + level / 2, n - 1) * curves.std(axis=0, ddof=1) / math.sqrt(n)
    lo, hi = bounds if bounds is not None else (-math.inf, math.inf)
    return mean, np.maximum(mean - half, lo), np.minimum(mean + half, hi)


@dataclass(frozen=True)
class Times:
    """Per-seed times to a level, censored: ``values[i]`` is seed ``i``'s time, or its budget if ``censored[i]``.

    ``budgets[i]``: how long seed ``i`` could have been watched (None: a censored seed's own value, an observed
    seed's unknown, so at least any other's); seeds of one curve, and two curves, may have different budgets.
    """

    values: tuple[float, ...]
    censored: tuple[bool, ...]
    budgets: tuple[float, ...] | None = None

    @classmethod
    def of(cls, times, budgets) -> Times:
        """From times with NaN where a seed never got there, and each seed's budget (the same for all, or one each)."""
        times = np.asarray(times, dtype=float)
        budgets = np.broadcast_to(np.asarray(budgets, dtype=float), times.shape)
        never = ~np.isfinite(times)
        if np.any(times[~never] > budgets[~never]):
            raise ValueError("a seed's time is beyond its budget: give each seed the budget it was run for")
        return cls(tuple(np.where(never, budgets, times).tolist()), tuple(never.tolist()), tuple(budgets.tolist()))

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def reached(self) -> int:
        return self.n - sum(self.censored)

    @property
    def limits(self) -> tuple[float, ...]:
        """Each seed's budget: as given, else a censored seed's value and ``inf`` for an observed one."""
        if self.budgets is not None:
            return self.budgets
        return tuple(v if c else math.inf for v, c in zip(self.values, self.censored, strict=True))

    def scaled(self, factor: float) -> Times:
        """The same times in another unit (steps to seconds, say): values and budgets times ``factor``."""
        return Times(tuple(v * factor for v in self.values), self.censored, tuple(b * factor for b in self.limits))

    def _ordered(self) -> list[tuple[float, bool]]:
        return sorted(zip(self.values, self.censored, strict=True), key=lambda x: (x[0], x[1]))

    def median(self) -> tuple[float, bool]:
        """The Kaplan-Meier median and whether it is only a lower bound (``>=``).

        The Kaplan-Meier estimate ``S(t)`` of the share of seeds not there yet by ``t`` drops at each observed time
        by the share of the seeds still watched (a seed censored at ``t`` is watched until ``t``, so at a tie the
        observed seeds count first); the median is the first time with ``S(t) <= 1/2``.  Where ``S`` never gets
        there, the median is at least the largest value (censored): ``>=`` it.  With one budget for every seed this
        is the middle seed's time (an even count: the lower middle).
        """
        survive, at_risk = 1.0, self.n
        ordered = self._ordered()
        for value, censored in ordered:
            if not censored:
                survive *= 1 - 1 / at_risk  # Kaplan-Meier: S(t) = prod over observed t_i <= t of (1 - 1 / at risk)
                if survive <= 0.5 + 1e-12:
                    return value, False
            at_risk -= 1
        return ordered[-1][0], True

    def interval(self) -> tuple[tuple[float, bool], tuple[float, bool]]:
        """The smallest and the largest seed's time, each with its censoring: for 5 seeds a 93.75% interval."""
        ordered = self._ordered()
        return ordered[0], ordered[-1]

    @staticmethod
    def show(value: float, censored: bool) -> str:
        return f">={value:.0f}" if censored else f"{value:.0f}"

    def text(self) -> str:
        """``"241 [172, 338] (5/5 reached; seeds 172, 198, ...)"``: median, interval, count, per seed."""
        (lo, lo_c), (hi, hi_c) = self.interval()
        seeds = ", ".join(self.show(v, c) for v, c in zip(self.values, self.censored, strict=True))
        return f"median {self.show(*self.median())} [{self.show(lo, lo_c)}, {self.show(hi, hi_c)}] " \
               f"({self.reached}/{self.n} reached; seeds {seeds})"  # fmt: skip


def common_censoring(*groups: Times) -> list[Times]:
    """Every seed of ``groups`` censored at the smallest budget among them, ``c``: a time beyond ``c`` becomes
    "at least ``c``".  Then every seed was watched for the same ``c``, as a rank test over relabelings of the seeds
    assumes: a seed with a longer budget can no longer score against one that could not have been seen as late."""
    c = min(b for g in groups for b in g.limits)
    return [
        Times(
            tuple(min(v, c) for v in g.values),
            tuple(bool(cen or v > c) for v, cen in zip(g.values, g.censored, strict=True)),
            tuple(min(b, c) for b in g.limits),
        )
        for g in groups
    ]


def _pair_scores(values: np.ndarray, censored: np.ndarray) -> np.ndarray:
    """Gehan's scores: ``u[i, j]`` = +1 if value ``i`` is certainly below ``j``, -1 if certainly above, else 0.

    A censored value is "at least" its number, so ``i < j`` is certain when ``i`` is observed and below ``j``.
    """
    x, c = values[:, None], censored[:, None]
    below = ~c & (x < values[None, :])
    above = ~censored[None, :] & (values[None, :] < x)
    return below.astype(int) - above.astype(int)


def rank_test(a, b, a_censored=None, b_censored=None, a_budgets=None, b_budgets=None) -> float:
    """One-sided exact p-value of "``a``'s values are smaller than ``b``'s" (Gehan's test; Mann-Whitney if none
    is censored).  Every seed is first censored at the smallest budget of all (:func:`common_censoring`; budgets
    not given: a censored seed's value, an observed seed's unlimited).  The statistic sums the pair scores of every
    ``a`` against every ``b``; the p-value is the share of all relabelings of the pooled seeds into groups of the
    same sizes that score at least as high.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ac = np.zeros(len(a), bool) if a_censored is None else np.asarray(a_censored, bool)
    bc = np.zeros(len(b), bool) if b_censored is None else np.asarray(b_censored, bool)
    if len(a) == 0 or len(b) == 0 or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("a rank test needs finite values in both groups (a censored one at its budget)")
    ta, tb = (
        Times(tuple(v.tolist()), tuple(c.tolist()), None if lim is None else tuple(np.asarray(lim, float).tolist()))
        for v, c, lim in ((a, ac, a_budgets), (b, bc, b_budgets))
    )
    ta, tb = common_censoring(ta, tb)
    u = _pair_scores(np.array(ta.values + tb.values), np.array(ta.censored + tb.censored))
    n, k = len(a) + len(b), len(a)

    def score(group: tuple[int, ...]) -> int:
        rest = [j for j in range(n) if j not in group]
        return int(u[np.ix_(group, rest)].sum())

    observed = score(tuple(range(k)))
    scores = [score(g) for g in combinations(range(n), k)]
    return sum(s >= observed for s in scores) / len(scores)


def state_of_test(p_claimed: float, p_reverse: float, alpha: float = ALPHA) -> str:
    """A comparison's state: holds if the claimed direction is significant, does not hold if the reverse is."""
    return HOLDS if p_claimed <= alpha else FAILS if p_reverse <= alpha else INCONCLUSIVE


def compare(a: Times | np.ndarray, b: Times | np.ndarray) -> tuple[str, float, float]:
    """``(state, p, p_reverse)`` of "``a`` is smaller than ``b``", for per-seed values or censored :class:`Times`."""
    ta = a if isinstance(a, Times) else Times.of(a, np.inf)
    tb = b if isinstance(b, Times) else Times.of(b, np.inf)
    p = rank_test(ta.values, tb.values, ta.censored, tb.censored, ta.limits, tb.limits)
    q = rank_test(tb.values, ta.values, tb.censored, ta.censored, tb.limits, ta.limits)
    return state_of_test(p, q), p, q


def state_in(lo: float, hi: float, low: float = -np.inf, high: float = np.inf) -> str:
    """Whether an interval ``[lo, hi]`` lies inside the criterion's range ``[low, high]`` (holds), outside it
    (does not hold), or straddles one of its bounds (inconclusive).  A NaN bound (too few seeds): inconclusive."""
    if np.isnan(lo) or np.isnan(hi):
        return INCONCLUSIVE
    if low <= lo and hi <= high:
        return HOLDS
    if hi < low or lo > high:
        return FAILS
    return INCONCLUSIVE


def all_of(states) -> str:
    """The state of "every part holds": does not hold if any part fails (whatever the others say), else not
    applicable if any part was judged on a curve that never rose (the whole cannot be shown), holds if all hold,
    else inconclusive."""
    states = list(states)
    if FAILS in states:
        return FAILS
    if NO_LEARNING in states:
        return NO_LEARNING
    return HOLDS if all(s == HOLDS for s in states) else INCONCLUSIVE


def moving_means(y: np.ndarray, window: int) -> np.ndarray:
    """The mean of the last ``window`` points at each point, along the last axis (fewer at the start)."""
    y = np.asarray(y, dtype=float)
    c = np.cumsum(np.concatenate([np.zeros(y.shape[:-1] + (1,)), y], axis=-1), axis=-1)
    out = np.empty_like(y)
    w = min(window, y.shape[-1])
    out[..., :w] = c[..., 1 : w + 1] / np.arange(1, w + 1)
    out[..., w:] = (c[..., w + 1 :] - c[..., 1 : c.shape[-1] - w]) / w
    return out


def whole_rise(m: np.ndarray, window: int) -> np.ndarray:
    """Along the last axis of moving means ``m``: the rise from the first full window to the highest point."""
    return m[..., window - 1 :].max(axis=-1) - m[..., window - 1]


def rise_against_shuffles(
    y: np.ndarray, rng: np.random.Generator, resamples: int = 200, window: int = 100
) -> tuple[float, float]:
    """Whether a curve (one value per episode) rose at all: ``(rise, p)``, its :func:`whole_rise` of the
    ``window``-episode mean and the share of ``resamples`` random orders of its own episodes (counting the curve
    itself) that rise at least as much.

    Shuffling keeps the episodes' noise and removes any trend, so a curve whose ``p`` is above :data:`ALPHA` rose
    no more than its noise alone makes it seem to; a curve that never moves (every episode a failure) has ``p = 1``.
    """
    y = np.asarray(y, dtype=float)
    window = min(window, len(y))
    observed = float(whole_rise(moving_means(y, window), window))
    shuffled = rng.permuted(np.broadcast_to(y, (resamples, len(y))), axis=1)
    null = whole_rise(moving_means(shuffled, window), window)
    return observed, (1 + int(np.sum(null >= observed))) / (1 + resamples)


def largest_rise(m: np.ndarray, after: int, span: int, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Along the last axis of moving means ``m``: the largest rise over ``span`` points after point ``after``, as a
    share of the whole rise (first full window to the highest point), and the (1-based) point where it ends."""
    rises = m[..., after + span :] - m[..., after : m.shape[-1] - span]
    k = np.argmax(rises, axis=-1)
    biggest = np.take_along_axis(rises, k[..., None], axis=-1)[..., 0]
    whole = m[..., window - 1 :].max(axis=-1) - m[..., window - 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(whole > 0, biggest / whole, np.nan)
    return share, (after + span + k + 1).astype(float)


GRADUAL_MOST = 0.25
"""How abrupt a gradual learning curve may be: noise-free, its largest late rise (:func:`largest_rise`) is at most
this share of its whole rise.  A steady climb over 2000 episodes makes 5%, an exponential approach from episode 0
with a time constant of 300 episodes 17%, a logistic from 10% to 90% over 660 episodes 17%; a jump of 30% of the
rise at episode 500 on such a climb makes 38%."""
BLOCK = 100
"""Episodes per block when :func:`gradual_null` resamples residuals: the noise keeps its serial correlation over
that many episodes, the span of the moving mean that :func:`largest_rise` reads."""


SLACK = 5.99
"""How much worse than the best a gradual curve may fit and still be the null's: this many times the residuals' mean
square, the 95% point of chi-square with 2 degrees of freedom (onset and time scale)."""


@lru_cache(maxsize=4)
def gradual_shapes(
    n: int, after: int, span: int, window: int, most: float = GRADUAL_MOST
) -> tuple[np.ndarray, np.ndarray]:
    """Every gradual learning curve of ``n`` episodes, from 0 to 1 (one per row, read-only), and its noise-free
    :func:`largest_rise` share (``after``, ``span``, ``window``): the family that :func:`gradual_trend` fits.

    Two shapes from an onset ``t0`` (any multiple of 25 episodes) with a time scale ``s`` (a log grid from 10 to 100
    times the length): an exponential approach to a plateau ``1 - exp(-max(t - t0, 0) / s)`` -- a straight line as
    ``s`` grows -- and a logistic ``1 / (1 + exp(-(t - t0) / s))``, the S-shaped curve of learning that starts slowly.
    Only those that make at most ``most`` of their rise in :func:`largest_rise` noise-free are gradual; the rest
    are jumps.
    """
    t = np.arange(n, dtype=float)
    t0, s = (a.ravel()[:, None] for a in np.meshgrid(np.arange(0, n, 25.0), np.geomspace(10, 100 * n, 60)))
    curves = np.concatenate([1 - np.exp(-np.clip(t - t0, 0, None) / s), 1 / (1 + np.exp(-(t - t0) / s))])
    with np.errstate(invalid="ignore"):
        share = largest_rise(moving_means(curves, window), after, span, window)[0]
    kept = (share <= most) & (np.ptp(curves, axis=1) > 1e-9)
    curves, share = curves[kept], share[kept]
    curves.setflags(write=False)
    share.setflags(write=False)
    return curves, share


@lru_cache(maxsize=4)
def _centred_shapes(n: int, after: int, span: int, window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`gradual_shapes` less their means, their sums of squares, and their noise-free shares."""
    g, share = gradual_shapes(n, after, span, window)
    gc = g - g.mean(axis=1, keepdims=True)
    gc.setflags(write=False)
    return gc, np.einsum("ij,ij->i", gc, gc), share


def gradual_trend(y: np.ndarray, slack: float = 0.0, **rise: int) -> np.ndarray:
    """A gradual learning curve through ``y``: ``a + b g(t)`` with ``b >= 0`` and ``g`` one of :func:`gradual_shapes`
    (``rise``: ``after``, ``span`` and ``window`` of :func:`largest_rise`), ``a`` and ``b`` by least squares.

    With ``slack`` 0 the best-fitting one; else, of those whose squared error is within ``slack`` times the best
    one's mean square of the best, the steepest (the largest noise-free share).  A falling curve gets a flat line.
    """
    y = np.asarray(y, dtype=float)
    gc, gg, share = _centred_shapes(len(y), rise["after"], rise["span"], rise["window"])
    yc = y - y.mean()
    b = gc @ yc / gg
    gain = np.where(b > 0, b * b * gg, 0.0)  # how much each shape lowers the squared error below a flat line's
    if not gain.max() > 0:
        return np.full_like(y, y.mean())
    best = float(yc @ yc - gain.max())
    near = np.flatnonzero(gain >= gain.max() - slack * best / len(y))
    k = near[np.argmax(share[near])] if slack > 0 else int(np.argmax(gain))
    return y.mean() + b[k] * gc[k]


def block_resample(z: np.ndarray, rng: np.random.Generator, size: int, block: int = BLOCK) -> np.ndarray:
    """``size`` series as long as ``z``, each of blocks of ``block`` consecutive values of ``z`` from random starts
    (wrapping round its end): a circular block bootstrap, which keeps the correlation within a block."""
    n = len(z)
    starts = rng.integers(0, n, size=(size, -(-n // block), 1))
    return z[((starts + np.arange(block)) % n).reshape(size, -1)[:, :n]]


def local_spread(r: np.ndarray, window: int) -> np.ndarray:
    """The root-mean-square of ``r`` over the ``window`` values centred on each (fewer at the ends)."""
    c = np.cumsum(np.concatenate([[0.0], np.asarray(r, dtype=float) ** 2]))
    i = np.arange(len(r))
    lo, hi = np.clip(i - window // 2, 0, len(r)), np.clip(i + window - window // 2, 0, len(r))
    return np.sqrt((c[hi] - c[lo]) / (hi - lo))


def gradual_null(y: np.ndarray, rng: np.random.Generator, resamples: int = 200, **rise: int) -> np.ndarray:
    """:func:`largest_rise` shares of ``resamples`` curves like ``y`` (one value per episode) but learning gradually.

    Each resample is the steepest gradual curve that fits ``y`` about as well as the best one (:func:`gradual_trend`
    with :data:`SLACK`) plus noise like ``y``'s: its residuals, each divided by their spread near it
    (:func:`local_spread` over ``2 * BLOCK`` episodes, at least half their root-mean-square over the run), resampled
    in blocks of :data:`BLOCK` episodes from anywhere in the run (:func:`block_resample`) and multiplied by the
    spread where they land.  So the noise keeps its serial correlation and its size at each stage of learning (a
    0/1 success varies most halfway).  ``rise``: ``after``, ``span`` and ``window`` of :func:`largest_rise`.
    """
    y = np.asarray(y, dtype=float)
    trend = gradual_trend(y, SLACK, **rise)
    r = y - trend
    spread = np.maximum(local_spread(r, 2 * BLOCK), 0.5 * np.sqrt(np.mean(r**2)))
    curves = trend + spread * block_resample(r / spread, rng, resamples)
    return largest_rise(moving_means(curves, rise["window"]), rise["after"], rise["span"], rise["window"])[0]
