"""The curve metrics (twolink_edu.curves): when a curve reaches a level, how abruptly it rises, seeds' steps, the
bootstrap of chapter 08's exercise."""

import numpy as np
import pytest

from twolink_edu.algos.common import History
from twolink_edu.curves import (
    bootstrap_ci,
    episodes_to_return,
    episodes_to_success,
    first_reaching,
    late_rise,
    rise_against_gradual,
    steps_at,
)
from twolink_edu.stats import Times


def history(success):
    h = History(("return", "success"))
    for s in success:
        h.append(**{"return": 60.0 * s, "success": float(s)})
    return h


def test_episodes_to_success():
    assert episodes_to_success(history([0] * 100 + [1] * 200)) == 190  # the 100-episode rate reaches 0.9 at 190
    assert np.isnan(episodes_to_success(history([0, 1] * 150)))  # stuck at 50%
    assert episodes_to_success(history([1] * 20), window=10) == 10  # not before a full window


def returns_history(returns):
    h = History(("return", "success"))
    for r in returns:
        h.append(**{"return": r, "success": float(r > 40)})
    return h


def test_the_return_readings_of_converging_and_of_an_abrupt_change():
    steady = returns_history(np.r_[np.full(100, -200.0), np.linspace(-200, 50, 1000), np.full(900, 50.0)])
    jump = returns_history(np.r_[np.full(100, -200.0), np.full(500, 0.0), np.full(1400, 50.0)])  # +50 at episode 601
    # converging: 90% of the rise from -200 to 50 (to 25): the smoothed steady climb gets there after ~1050 episodes
    assert 1000 < episodes_to_return(steady) < 1100
    assert np.isnan(episodes_to_return(returns_history(np.full(300, 10.0))))  # it never rose
    assert first_reaching(jump, 50.0) == 700  # the 100-episode mean is 50 once the window is past the jump
    share, end = late_rise(jump)
    assert end == pytest.approx(700, abs=1) and share == pytest.approx(50 / 250)  # 50 of the whole rise of 250
    share, _ = late_rise(steady)
    assert share < 0.15  # a noise-free steady climb makes about a tenth of its rise in any 100 episodes


def test_a_jump_in_success_is_abrupt_against_gradual_learning_and_a_noisy_ramp_is_not():
    rng = np.random.default_rng(0)
    jump = history((rng.random(2000) < np.where(np.arange(2000) < 600, 0.05, 0.8)).astype(int))
    rise = rise_against_gradual(jump, "success", seed=0)
    assert rise.p <= 0.05 and 600 <= rise.end <= 720 and rise.share > rise.null_95
    assert rise_against_gradual(jump, "success", seed=0) == rise  # seeded: the same p-value again
    ramp = history((rng.random(2000) < np.linspace(0, 1, 2000)).astype(int))
    assert rise_against_gradual(ramp, "success", seed=0).p > 0.05
    assert np.isnan(rise_against_gradual(history([1] * 300), "success", seed=0).p)  # too short to say


def test_learning_that_starts_late_or_slowly_is_not_abrupt_and_a_jump_still_is():
    """Gradual learning from episode 200, or S-shaped, is not abrupt (an exponential approach from episode 0 with its
    residuals resampled one by one called them abrupt); a jump of half the rise at episode 500 still is."""
    t, rng = np.arange(2000.0), np.random.default_rng(5)
    gradual = {
        "from episode 200": 1 - np.exp(-np.clip(t - 200, 0, None) / 400),
        "S-shaped": 1 / (1 + np.exp(-(t - 600) * 2 * np.log(9) / 660)),  # 10% to 90% over episodes 270-930
    }
    for name, level in gradual.items():
        rises = [rise_against_gradual(returns_history(level + 0.2 * rng.standard_normal(2000)), "return", seed=s)
                 for s in range(5)]  # fmt: skip
        assert sum(r.p <= 0.05 for r in rises) <= 1, (name, rises)
    jump = 0.5 * (1 - np.exp(-t / 300)) + 0.5 * (t >= 500)
    for s in range(3):
        rise = rise_against_gradual(returns_history(jump + 0.2 * rng.standard_normal(2000)), "return", seed=s)
        assert rise.p <= 0.05 and 500 <= rise.end <= 700, rise


def test_steps_at_reads_each_seeds_env_steps_and_censors_the_rest():
    h = History(("return", "success", "steps"))
    for i in range(1, 11):
        h.append(**{"return": 0.0, "success": 0.0, "steps": 100.0 * i})
    assert steps_at([h, h], [3.0, np.nan]) == Times((300.0, 1000.0), (False, True), (1000.0, 1000.0))


def test_bootstrap_ci():
    m, lo, hi = bootstrap_ci(np.array([100.0, 120.0, np.nan, 110.0]))
    assert m == pytest.approx(110.0) and lo <= m <= hi
    assert np.isnan(bootstrap_ci(np.array([np.nan]))[0])
