"""Metrics of learning curves (chapters 08-10): when a curve reaches a level, how it fluctuates, how abruptly it rises,
whether it rose at all.

Each takes one run's :class:`~twolink_edu.algos.common.History` (its per-episode records) and gives
one number per seed; the verdicts (:mod:`twolink_edu.book.verdicts`) compare those numbers across
seeds.  :func:`bootstrap_ci` is chapter 08's graded exercise, kept to show why the verdicts use
:func:`~twolink_edu.stats.t_interval` instead.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from twolink_edu import stats
from twolink_edu.algos.common import History
from twolink_edu.stats import Times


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


def _generator(seed: int, field: str) -> np.random.Generator:
    """The generator of a run's gradual resamples, seeded by its ``seed`` and the field, so that they repeat."""
    return np.random.default_rng([20260, seed, field == "success"])


def gradual_shares(history: History, field: str, seed: int, resamples: int = NULL_RESAMPLES) -> np.ndarray:
    """The :func:`late_rise` shares of ``resamples`` gradual curves like the seed's (NaNs dropped), from a generator
    seeded by the run's ``seed`` and the field, so they repeat (:func:`~twolink_edu.stats.gradual_null`)."""
    null = stats.gradual_null(history[field], _generator(seed, field), resamples, **RISE)
    return null[np.isfinite(null)]


def rise_of(y: np.ndarray, rng: np.random.Generator, resamples: int = NULL_RESAMPLES) -> Rise:
    """The largest late rise of the episodes ``y`` and its p-value against ``resamples`` gradual curves like them
    (:func:`~twolink_edu.stats.gradual_null`): the share of resamples, counting ``y`` itself, at least as abrupt."""
    nan = float("nan")
    if len(y) <= RISE["after"] + RISE["span"]:
        return Rise(nan, nan, nan, nan)
    share, end = (float(x) for x in stats.largest_rise(stats.moving_means(y, RISE["window"]), **RISE))
    if not np.isfinite(share):
        return Rise(share, end, nan, nan)
    null = stats.gradual_null(y, rng, resamples, **RISE)
    null = null[np.isfinite(null)]
    p = (1 + int(np.sum(null >= share))) / (1 + len(null))
    return Rise(share, end, float(np.percentile(null, 95)) if len(null) else float("nan"), p)


def rise_against_gradual(history: History, field: str, seed: int, resamples: int = NULL_RESAMPLES) -> Rise:
    """A seed's largest late rise and its p-value against :func:`~twolink_edu.stats.gradual_null`: the same
    statistic on ``resamples`` curves with the seed's own noise around the best gradual learning curve through it
    (:func:`rise_of`).

    The gradual curves start at any episode, as an exponential approach or an S-shaped logistic, and noise-free
    make at most :data:`~twolink_edu.stats.GRADUAL_MOST` of their rise in any late 100 episodes; the noise is the
    seed's residuals in blocks, so it keeps its serial correlation.  The generator is seeded by ``seed`` (the run's),
    so the p-value repeats.
    """
    return rise_of(history[field], _generator(seed, field), resamples)


RISE_RESAMPLES = 200


def rose(history: History, field: str, seed: int, resamples: int = RISE_RESAMPLES) -> bool:
    """Whether a seed's ``field`` ("return" or "success") rose at all: its rise, from the first full 100-episode
    window to the highest 100-episode mean, beats the same rise of ``resamples`` random orders of its own episodes at
    p <= :data:`~twolink_edu.stats.ALPHA` (:func:`~twolink_edu.stats.rise_against_shuffles`; the generator seeded by
    the run's ``seed`` and the field, so it repeats)."""
    rng = np.random.default_rng([20261, seed, field == "success"])
    return stats.rise_against_shuffles(history[field], rng, resamples)[1] <= stats.ALPHA


def steps_at(histories: list[History], episodes) -> Times:
    """Each seed's env steps up to the given episode of it, censored at its whole run's steps where it never got
    there: what :mod:`twolink_edu.timing` turns into controlled seconds (each seed's budget its whole run's steps)."""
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
