"""Statistics over a handful of seeds: the t-interval, censored times, the rank test, the gradual-learning null."""

import math

import numpy as np
import pytest

from twolink_edu import stats
from twolink_edu.stats import FAILS, HOLDS, INCONCLUSIVE, NO_LEARNING, Times

T_975 = {1: 12.7062047, 2: 4.3026527, 4: 2.7764451, 9: 2.2621572, 30: 2.0422725}
"""Student's t 97.5% quantiles from published tables."""


@pytest.mark.parametrize("df", sorted(T_975))
def test_t_quantiles_match_the_tables(df):
    assert stats.t_quantile(0.975, df) == pytest.approx(T_975[df], abs=1e-6)
    assert stats.t_cdf(T_975[df], df) == pytest.approx(0.975, abs=1e-8)
    assert stats.t_cdf(-T_975[df], df) == pytest.approx(0.025, abs=1e-8)


def test_the_t_distribution_matches_scipy_where_it_is_installed():
    scipy_stats = pytest.importorskip("scipy.stats")
    for df in range(1, 12):
        for t in (-3.0, -0.4, 0.0, 1.1, 5.0):
            assert stats.t_cdf(t, df) == pytest.approx(scipy_stats.t.cdf(t, df), abs=1e-12)


def test_the_t_interval_of_five_values():
    values = [188.0, 292.0, 200.0, 250.0, np.nan, 260.0]  # NaN dropped: five values
    m, lo, hi = stats.t_interval(values)
    half = T_975[4] * np.std([188, 292, 200, 250, 260], ddof=1) / math.sqrt(5)
    assert m == pytest.approx(238.0) and (lo, hi) == pytest.approx((238.0 - half, 238.0 + half))
    assert np.isnan(stats.t_interval([1.0])[1]) and np.isnan(stats.t_interval([])[0])
    mean, lo, hi = stats.t_band(np.array([[1.0, 2.0], [3.0, 2.0]]))
    assert mean.tolist() == [2.0, 2.0] and lo[1] == hi[1] == 2.0 and lo[0] < 2.0 < hi[0]


def test_the_t_interval_covers_the_mean_as_often_as_it_says_and_the_bootstrap_does_not():
    from twolink_edu.curves import bootstrap_ci

    rng = np.random.default_rng(0)
    samples = rng.normal(size=(400, 5))
    t_cover = np.mean([lo <= 0 <= hi for _, lo, hi in map(stats.t_interval, samples)])
    boot_cover = np.mean([lo <= 0 <= hi for _, lo, hi in (bootstrap_ci(s, n_boot=400) for s in samples)])
    assert 0.92 <= t_cover <= 0.98  # 95% by construction
    assert boot_cover < 0.9  # the percentile bootstrap of 5 values is too narrow (about 0.83)


def test_censored_times_keep_the_seeds_that_never_got_there():
    t = Times.of([100.0, np.nan, 300.0, 200.0, np.nan], 2000)
    assert t.values == (100.0, 2000.0, 300.0, 200.0, 2000.0) and t.reached == 3
    assert t.median() == (300.0, False)
    assert t.interval() == ((100.0, False), (2000.0, True))
    assert t.text() == "median 300 [100, >=2000] (3/5 reached; seeds 100, >=2000, 300, 200, >=2000)"
    assert Times.of([np.nan] * 3 + [5.0, 6.0], 2000).median() == (2000.0, True)  # most never: at least the budget


def test_the_median_is_kaplan_meiers_where_the_seeds_budgets_differ():
    # four seeds never got there, each within its own budget: S(t) stays at 4/5, so the median is beyond them all
    t = Times.of([np.nan, np.nan, np.nan, np.nan, 174.0], [241, 264, 247, 249, 300])
    assert t.median() == (264.0, True)  # not the middle seed's ">=247": one of the five could still be below it
    # observed 10, censored at 20, observed 30, 40, 50: S = 4/5 after 10, 4/5 * 2/3 after 30, * 1/2 after 40
    assert Times.of([10.0, np.nan, 30.0, 40.0, 50.0], [100, 20, 100, 100, 100]).median() == (40.0, False)
    assert Times.of([1.0, 2.0, 3.0, 4.0], 10).median() == (2.0, False)  # an even count: S = 1/2 at the lower middle
    assert Times.of([np.nan] * 3 + [5.0, 6.0], [30, 20, 10, 99, 99]).median() == (30.0, True)
    assert Times.of([5.0, np.nan], [9, 9]).scaled(2.0) == Times((10.0, 18.0), (False, True), (18.0, 18.0))


def test_the_rank_test_compares_only_what_every_seed_could_have_shown():
    """Censoring at different budgets breaks the exchangeability the exact test rests on; every seed is first
    censored at the smallest budget of all, so what happens beyond it (seen only where budgets were longer) no
    longer moves the test."""
    a = Times.of([200.0, 7, 15, 9, 62], [200, 200, 200, 50, 100])  # 62 is seen only because its budget was 100
    b = Times.of([np.nan, 153, np.nan, np.nan, 97], [50, 400, 50, 100, 400])
    state, p, _ = stats.compare(a, b)
    assert state == INCONCLUSIVE and p == pytest.approx(stats.compare(*stats.common_censoring(a, b))[1])
    for late in (51.0, 99.0, 390.0):  # any time beyond 50 of the seeds with longer budgets: the same p
        b_late = Times.of([np.nan, late, np.nan, np.nan, 97], [50, 400, 50, 100, 400])
        assert stats.compare(a, b_late)[1] == pytest.approx(p)
    c = stats.common_censoring(a, b)
    assert c[0].values == (50.0, 7.0, 15.0, 9.0, 50.0) and c[0].censored == (True, False, False, False, True)
    assert set(c[1].limits) == {50.0}


def test_the_rank_test_is_exact_and_knows_censoring():
    assert stats.rank_test([1, 2, 3, 4, 5], [6, 7, 8, 9, 10]) == pytest.approx(1 / 252)  # the smallest 5-vs-5 p
    assert stats.rank_test([6, 7, 8, 9, 10], [1, 2, 3, 4, 5]) == 1.0
    assert stats.rank_test([1, 2], [1, 2]) > 0.5
    # b's seeds never got there within 2000: certainly slower than every a that did
    assert stats.rank_test([100, 200, 300, 400, 500], [2000] * 5, None, [True] * 5) == pytest.approx(1 / 252)
    # a censored value below an observed one says nothing about their order
    assert stats.rank_test([50], [100], [True], None) == 1.0
    state, p, q = stats.compare(np.array([1.0, 2, 3, 4, 5]), np.array([6.0, 7, 8, 9, 10]))
    assert (state, p, q) == (HOLDS, pytest.approx(1 / 252), 1.0)
    assert stats.compare(np.array([6.0, 7, 8, 9, 10]), np.array([1.0, 2, 3, 4, 5]))[0] == FAILS
    assert stats.compare(np.array([1.0, 6, 3, 9, 5]), np.array([2.0, 7, 4, 8, 10]))[0] == INCONCLUSIVE
    with pytest.raises(ValueError, match="finite"):
        stats.rank_test([np.nan], [1.0])


def test_the_rank_test_is_calibrated_under_the_null():
    rng = np.random.default_rng(1)
    p = [stats.rank_test(*rng.normal(size=(2, 5))) for _ in range(300)]
    assert np.mean(np.array(p) <= 0.05) <= 0.09  # at most 5% by construction (ties aside), on 300 draws


def test_the_three_states():
    assert stats.state_in(80, 120, 75, 300) == HOLDS
    assert stats.state_in(310, 400, 75, 300) == FAILS and stats.state_in(10, 50, 75, 300) == FAILS
    assert stats.state_in(200, 400, 75, 300) == INCONCLUSIVE
    assert stats.state_in(np.nan, np.nan, 75, 300) == INCONCLUSIVE  # too few seeds
    assert stats.state_in(500, np.inf, 75, 300) == FAILS  # a censored slowest seed: at least 500
    assert stats.all_of([HOLDS, HOLDS]) == HOLDS and stats.all_of([HOLDS, INCONCLUSIVE]) == INCONCLUSIVE
    assert stats.all_of([INCONCLUSIVE, FAILS]) == FAILS
    # a part judged on a curve that never rose: the whole cannot hold, but a failing part still decides it
    assert stats.all_of([HOLDS, NO_LEARNING]) == NO_LEARNING
    assert stats.all_of([NO_LEARNING, INCONCLUSIVE]) == NO_LEARNING
    assert stats.all_of([NO_LEARNING, FAILS]) == FAILS and NO_LEARNING in stats.STATES


def test_a_curve_rose_when_it_rises_more_than_its_own_episodes_in_random_order():
    rng = np.random.default_rng(4)
    assert stats.rise_against_shuffles(np.zeros(2000), rng) == (0.0, 1.0)  # every episode a failure: no rise at all
    ramp = (rng.random(2000) < np.linspace(0.0, 0.3, 2000)).astype(float)  # a slow climb to 30% success
    assert stats.rise_against_shuffles(ramp, rng)[1] <= stats.ALPHA
    noise = [stats.rise_against_shuffles(rng.normal(size=2000), rng, resamples=100)[1] for _ in range(60)]
    assert np.mean(np.array(noise) <= stats.ALPHA) <= 0.15  # a flat noisy curve rises rarely: 5% by construction
    rare = (rng.random(2000) < 0.01).astype(float)  # a success now and then, no trend
    assert stats.rise_against_shuffles(rare, rng)[1] > stats.ALPHA


def test_moving_means_are_historys_own():
    from twolink_edu.algos.common import History

    y = np.random.default_rng(2).normal(size=(3, 50))
    h = History(("return",))
    for x in y[1]:
        h.append(**{"return": x})
    np.testing.assert_array_equal(stats.moving_means(y, 10)[1], h.moving_mean("return", 10))
    assert stats.moving_means(np.arange(4.0), 2).tolist() == [0.0, 0.5, 1.5, 2.5]


RISE = dict(after=250, span=100, window=100)


def test_the_gradual_trend_fits_a_ramp_a_plateau_and_a_late_s_curve_and_not_a_jump():
    t = np.arange(2000.0)
    plateau = 50 - 60 * np.exp(-t / 300)
    np.testing.assert_allclose(stats.gradual_trend(plateau, **RISE), plateau, atol=1.5)
    ramp = 0.02 * t
    np.testing.assert_allclose(stats.gradual_trend(ramp, **RISE), ramp, atol=0.5)
    late = 50 / (1 + np.exp(-(t - 600) / 150))  # learning that starts slowly: 10% to 90% over 660 episodes
    np.testing.assert_allclose(stats.gradual_trend(late, **RISE), late, atol=1.0)
    delayed = 50 * (1 - np.exp(-np.clip(t - 200, 0, None) / 400))  # learning that starts at episode 200
    np.testing.assert_allclose(stats.gradual_trend(delayed, **RISE), delayed, atol=1.0)
    jump = np.where(t < 700, 0.0, 50.0)
    assert np.max(np.abs(stats.gradual_trend(jump, **RISE) - jump)) > 15  # no gradual curve can follow it
    assert np.all(stats.gradual_trend(-ramp, **RISE) == np.mean(-ramp))  # a falling curve: a flat line


def test_the_gradual_family_is_the_curves_that_noise_free_rise_no_more_than_its_bound():
    curves, shares = stats.gradual_shapes(2000, **RISE)
    assert shares.max() <= stats.GRADUAL_MOST and len(curves) > 1000
    t = np.arange(2000.0)

    def share(y):
        return float(stats.largest_rise(stats.moving_means(y, 100), **RISE)[0])

    # the numbers GRADUAL_MOST's docstring gives
    assert round(100 * share(t)) == 5 and round(100 * share(1 - np.exp(-t / 300))) == 17
    assert round(100 * share(1 / (1 + np.exp(-(t - 600) * 2 * np.log(9) / 660)))) == 17
    assert round(100 * share(0.7 * (1 - np.exp(-t / 300)) + 0.3 * (t >= 500))) == 38


def test_block_resampling_keeps_runs_of_the_series_together():
    z = np.arange(1000.0)
    out = stats.block_resample(z, np.random.default_rng(0), 3, block=100)
    assert out.shape == (3, 1000)
    steps = np.diff(out, axis=1) % 1000
    assert np.mean(steps == 1) > 0.95  # consecutive within a block, a break only where blocks meet


def test_the_gradual_null_of_a_noisy_ramp_sits_near_the_noise_floor_and_a_jump_beats_it():
    rng = np.random.default_rng(3)
    level = np.clip(np.arange(2000) / 2000, 0, 1)
    ramp = (rng.random(2000) < level).astype(float)  # Bernoulli episodes on a steady ramp
    null = stats.gradual_null(ramp, rng, 200, **RISE)
    share, _ = stats.largest_rise(stats.moving_means(ramp, 100), **RISE)
    assert 0.15 < np.median(null) < 0.6  # noise makes far more than a noise-free ramp's tenth
    assert np.mean(null >= share) > 0.05  # the ramp itself is not abrupt against it
    jump = (rng.random(2000) < np.where(np.arange(2000) < 700, 0.05, 0.9)).astype(float)
    share, end = stats.largest_rise(stats.moving_means(jump, 100), **RISE)
    null = stats.gradual_null(jump, rng, 200, **RISE)
    assert share > np.percentile(null, 99) and 700 <= end <= 801


def test_a_rates_band_stays_within_0_and_1():
    mean, lo, hi = stats.t_band(np.array([[0.0, 0.9], [0.1, 1.0], [0.0, 1.0]]), bounds=(0.0, 1.0))
    assert lo[0] == 0.0 and hi[1] == 1.0 and lo[1] < mean[1] < 1.0
    _, lo_free, _ = stats.t_band(np.array([[0.0, 0.9], [0.1, 1.0], [0.0, 1.0]]))
    assert lo_free[0] < 0.0  # unbounded, the same band leaves the rates that can be
