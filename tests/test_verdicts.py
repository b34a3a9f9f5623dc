"""Chapter 10's measurements: episodes to success, censored times, the claims' verdicts in three states."""

from types import SimpleNamespace

import numpy as np
import pytest

from twolink_edu.algos.common import History
from twolink_edu.book.verdicts import (
    CLAIMS,
    Context,
    CurveSummary,
    Rise,
    bootstrap_ci,
    episodes_to_return,
    episodes_to_success,
    first_reaching,
    late_rise,
    rise_against_gradual,
    steps_at,
    verdicts,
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


def test_steps_at_reads_each_seeds_env_steps_and_censors_the_rest():
    h = History(("return", "success", "steps"))
    for i in range(1, 11):
        h.append(**{"return": 0.0, "success": 0.0, "steps": 100.0 * i})
    assert steps_at([h, h], [3.0, np.nan]) == Times((300.0, 1000.0), (False, True))


def test_bootstrap_ci():
    m, lo, hi = bootstrap_ci(np.array([100.0, 120.0, np.nan, 110.0]))
    assert m == pytest.approx(110.0) and lo <= m <= hi
    assert np.isnan(bootstrap_ci(np.array([np.nan]))[0])


def times(*values):
    return Times.of(values, 2000)


STEADY = (0.3, 1500.0, 0.5, 0.5)  # a seed's largest rise: small, late, and no more than gradual learning gives


def summary(**kw):
    base = dict(
        seeds=5,
        episodes=2000,
        to_90=times(140, 150, 160, 170, 180),
        to_return=times(110, 120, 130, 140, 150),
        steps_to_90=times(14e3, 15e3, 16e3, 17e3, 18e3),
        steps_to_return=times(11e3, 12e3, 13e3, 14e3, 15e3),
        train_success=(1.0,) * 5,
        train_return=(55.0, 56.0, 57.0, 56.0, 56.0),
        eval_successes=(0.97, 0.96, 0.98, 0.97, 0.97),
        eval_returns=(52.0, 51.5, 52.5, 52.2, 51.8),
        eval_steps=66.0,
        wall_time_s=500.0,
        fluctuations=(0.5, 0.6, 0.4, 0.5, 0.55),
        fluctuations_success=(0.01, 0.012, 0.011, 0.009, 0.01),
        rises=(Rise(*STEADY),) * 5,
        rises_success=(Rise(*STEADY),) * 5,
        early_peaks=(60.0, 61.0, 59.0, 60.5, 60.0),
        return_curve=np.linspace(-100, 55, 2000),
    )
    return CurveSummary(**{**base, **kw})


IK = SimpleNamespace(success_rate=1.0, mean_return=52.9, returns=np.zeros(4))
TIMING = {"timings": [{"curve": c, "steps": 1000, "wall_s": 1.0, "core_s": 2.0} for c in ("DDPG", "A3C", "DPPO")]}
CTX = Context({"IK controller": IK}, TIMING)


def by_success(found):
    return {v.claim.text: v.verdict for v in found if v.reading == "success"}


def by_return(found):
    return {v.claim.text: v.verdict for v in found if v.reading == "return"}


def test_verdicts_follow_their_criteria():
    s = {
        "fig6/DDPG": summary(),
        "fig6/A3C": summary(
            eval_successes=(0.5, 0.6, 0.55, 0.5, 0.6),
            steps_to_90=times(5e3, 6e3, 7e3, 8e3, 9e3),
            steps_to_return=times(4e3, 5e3, 6e3, 7e3, 8e3),
            fluctuations=(3.0, 4.0, 5.0, 6.0, 7.0),
            fluctuations_success=(0.1,) * 5,
        ),
        "fig6/DPPO": summary(
            to_90=times(900, 950, 1000, 1100, np.nan), fluctuations=(8.0,) * 5, fluctuations_success=(0.2,) * 5
        ),  # fmt: skip
    }
    result, returns = by_success(verdicts(s, CTX)), by_return(verdicts(s, CTX))
    assert result["DDPG converges after about 150 episodes."] == "holds"
    assert returns['DDPG\'s reward is "stable at about 75".'] == "does not hold"
    assert result['DDPG\'s reward is "stable at about 75".'] == "-"  # a claim about the reward's level only
    assert result["A3C trains fastest in wall-clock time."] == "holds"  # every A3C seed faster than every other
    assert result["A3C converges less well than DDPG."] == "holds"
    assert result["DDPG is the most stable of the three."] == "holds"
    assert result["DDPG beats traditional control."] == "does not hold"
    assert returns["DDPG beats traditional control."] == "does not hold"  # 52.0 [51.5, 52.5], all below 52.9
    better_return = {**s, "fig6/DDPG": summary(eval_returns=(55.0, 55.5, 54.5, 55.2, 54.8))}  # the loophole
    assert by_return(verdicts(better_return, CTX))["DDPG beats traditional control."] == "holds"
    assert by_success(verdicts(better_return, CTX))["DDPG beats traditional control."] == "does not hold"
    claim_7 = "After about 400 episodes, parameter noise converges much faster than action noise."
    assert result[claim_7] == "not measured"
    assert len(result) == len(CLAIMS) and len(verdicts(s, CTX)) == 2 * len(CLAIMS)


def test_returns_below_the_controller_by_their_whole_interval_do_not_beat_it():
    found = verdicts({"fig6/DDPG": summary(eval_returns=(50.0, 50.5, 50.2, 50.1, 49.9))}, CTX)
    assert by_return(found)["DDPG beats traditional control."] == "does not hold"
    two = Context({"IK controller": IK, "other": SimpleNamespace(success_rate=0.5, mean_return=10.0)}, TIMING)
    numbers = next(v.numbers for v in verdicts({"fig6/DDPG": summary()}, two) if v.reading == "success"
                   and v.claim.text == "DDPG beats traditional control.")  # fmt: skip
    assert "IK controller 100%, other 50%" in numbers  # against every controller


def test_converging_is_inconclusive_when_the_seeds_straddle_the_range():
    found = verdicts({"fig6/DDPG": summary(to_90=times(150, 200, 250, 290, 340))}, CTX)
    assert by_success(found)["DDPG converges after about 150 episodes."] == "inconclusive"
    found = verdicts({"fig6/DDPG": summary(to_90=times(400, 500, np.nan, 600, 700))}, CTX)
    (v,) = [v for v in found if v.reading == "success" and v.claim.text.startswith("DDPG converges")]
    assert v.verdict == "does not hold" and ">=2000" in v.numbers  # the seed that never got there is shown


def test_stable_at_75_needs_both_windows_and_says_when_only_the_paper_window_has_it():
    peaks = (74.0, 73.0, 75.0, 76.0, 72.0)
    found = verdicts({"fig6/DDPG": summary(early_peaks=peaks)}, CTX)
    (v,) = [v for v in found if v.reading == "return" and "stable at" in v.claim.text]
    assert v.verdict == "does not hold" and "about 75 only transiently" in v.numbers
    found = verdicts({"fig6/DDPG": summary(early_peaks=peaks, train_return=(75.0, 74.0, 76.0, 75.0, 73.0))}, CTX)
    assert by_return(found)['DDPG\'s reward is "stable at about 75".'] == "holds"


def test_the_dppo_claim_counts_seeds_abrupt_against_gradual_learning():
    def verdict(rises):
        found = verdicts({"fig6/DPPO": summary(rises=rises, rises_success=rises)}, CTX)
        return {v.reading: v.verdict for v in found if v.claim.text.startswith("DPPO changes abruptly")}

    abrupt, steady = Rise(0.45, 700.0, 0.38, 0.01), Rise(*STEADY)
    assert verdict((abrupt,) * 3 + (steady,) * 2) == {"return": "holds", "success": "holds"}
    assert verdict((abrupt,) * 2 + (steady,) * 3)["return"] == "inconclusive"
    assert verdict((abrupt,) + (steady,) * 4)["return"] == "does not hold"
    late = Rise(0.45, 1500.0, 0.38, 0.01)  # abrupt, but not "after about 500"
    assert verdict((late,) * 5)["success"] == "does not hold"
    at_the_noise_floor = Rise(0.34, 700.0, 0.40, 0.3)  # a third of the rise, as gradual learning gives
    assert verdict((at_the_noise_floor,) * 5)["success"] == "does not hold"


def test_the_wall_clock_claim_uses_controlled_costs_per_step_and_is_inconclusive_without_them():
    s = {
        "fig6/DDPG": summary(steps_to_90=times(30e3, 35e3, 40e3, 45e3, 50e3)),
        "fig6/A3C": summary(steps_to_90=times(200e3, 250e3, 300e3, 220e3, 240e3)),
        "fig6/DPPO": summary(steps_to_90=Times.of([np.nan, np.nan, 400e3, np.nan, np.nan], 420e3)),
    }
    timing = {"timings": [{"curve": "DDPG", "steps": 1000, "wall_s": 1.0, "core_s": 1.0},
                          {"curve": "A3C", "steps": 1000, "wall_s": 0.15, "core_s": 0.3},
                          {"curve": "DPPO", "steps": 1000, "wall_s": 0.6, "core_s": 0.7}]}  # fmt: skip
    (v,) = [v for v in verdicts(s, Context({"IK controller": IK}, timing)) if v.reading == "success"
            and v.claim.text.startswith("A3C trains fastest")]  # fmt: skip
    # A3C: 30-45 s; DDPG 30-50 s; DPPO at least 252 s (censored at its whole run): A3C is not surely faster than DDPG
    assert v.verdict == "inconclusive" and "DDPG median 40 [30, 50]" in v.numbers and "core-seconds" in v.numbers
    assert "DPPO median >=252 [240, >=252]" in v.numbers
    (v,) = [v for v in verdicts(s, Context({"IK controller": IK})) if v.claim.text.startswith("A3C trains fastest")
            and v.reading == "success"]  # fmt: skip
    assert (v.numbers, v.verdict) == ("no controlled timing", "inconclusive")


def test_parameter_noise_claim_is_about_speed():
    claim_7 = "After about 400 episodes, parameter noise converges much faster than action noise."

    def verdict(param, action, reading="success"):
        found = verdicts({"fig7/parameter noise": param, "fig7/action noise": action}, CTX)
        return next((v.numbers, v.verdict) for v in found if v.claim.text == claim_7 and v.reading == reading)

    fast, slow = times(100, 110, 90, 105, 95), times(300, 310, 290, 305, 295)
    assert verdict(summary(to_90=fast), summary(to_90=slow))[1] == "holds"
    assert verdict(summary(to_90=slow), summary(to_90=fast))[1] == "does not hold"
    overlapping = times(100, 320, 90, 305, 280)
    assert verdict(summary(to_90=overlapping), summary(to_90=slow))[1] == "inconclusive"
    never = verdict(summary(to_90=times(*[np.nan] * 5)), summary(to_90=slow))
    assert never[1] == "does not hold" and "parameter noise median >=2000" in never[0]
    numbers, state = verdict(summary(to_return=slow), summary(to_return=fast), "return")
    assert state == "does not hold" and "return curve ends below action noise's" in numbers  # the crossing too
