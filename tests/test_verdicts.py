"""Chapter 10's measurements: episodes to success, censored times, the claims' verdicts in four states."""

from types import SimpleNamespace

import numpy as np

from twolink_edu.book.verdicts import CLAIMS, Context, CurveSummary, verdicts
from twolink_edu.curves import Rise
from twolink_edu.stats import Times


def times(*values):
    return Times.of(values, 2000)


def steps(*values):
    return Times.of(values, 1e6)  # env steps, within a whole run's


STEADY = (0.3, 1500.0, 0.5, 0.5)  # a seed's largest rise: small, late, and no more than gradual learning gives


def summary(**kw):
    base = dict(
        seeds=5,
        episodes=2000,
        to_90=times(140, 150, 160, 170, 180),
        to_return=times(110, 120, 130, 140, 150),
        steps_to_90=steps(14e3, 15e3, 16e3, 17e3, 18e3),
        steps_to_return=steps(11e3, 12e3, 13e3, 14e3, 15e3),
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
            steps_to_90=steps(5e3, 6e3, 7e3, 8e3, 9e3),
            steps_to_return=steps(4e3, 5e3, 6e3, 7e3, 8e3),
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
        "fig6/DDPG": summary(steps_to_90=steps(30e3, 35e3, 40e3, 45e3, 50e3)),
        "fig6/A3C": summary(steps_to_90=steps(200e3, 250e3, 300e3, 220e3, 240e3)),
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


def test_speed_and_stability_on_a_curve_that_never_rose_are_not_applicable():
    """A flat curve is "stable" and reaches 90% of its (noise) rise at once: a reading of speed or stability that
    rests on it is "not applicable: no learning"; readings of a level still judge it, and a failing pair of curves
    that both rose still decides a comparison."""
    flat = dict(rose=(False, False, False, True, True), rose_success=(False,) * 5)  # most seeds never rose
    s = {
        "fig6/DDPG": summary(rose=(True,) * 5, rose_success=(True,) * 5),
        "fig6/A3C": summary(
            **flat, eval_successes=(0.0,) * 5, steps_to_90=steps(5e3, 6e3, 7e3, 8e3, 9e3), fluctuations=(0.1,) * 5
        ),
        "fig6/DPPO": summary(rose=(True,) * 5, rose_success=(True,) * 3 + (False,) * 2, fluctuations=(8.0,) * 5),
    }
    found = verdicts(s, CTX)
    returns, result = by_return(found), by_success(found)
    assert result["A3C trains fastest in wall-clock time."] == "not applicable: no learning"
    assert returns["A3C trains fastest in wall-clock time."] == "not applicable: no learning"
    assert returns["DDPG is the most stable of the three."] == "not applicable: no learning"  # DPPO's pair holds
    assert result["A3C converges less well than DDPG."] == "holds"  # a level: judged, flat or not
    (v,) = [v for v in found if v.claim.text.startswith("A3C trains") and v.reading == "success"]
    assert "A3C's success never rose (0/5 seeds rose)" in v.numbers and "not applicable: no learning" in v.criterion
    assert "p > 0.05 against 200 shuffles" in v.criterion
    s["fig6/DPPO"] = summary(rose=(True,) * 5, fluctuations=(0.1,) * 5)  # more stable than DDPG, and it learned
    assert by_return(verdicts(s, CTX))["DDPG is the most stable of the three."] == "does not hold"
    s["fig6/DDPG"] = summary(rose=(True,) * 5, rose_success=(False,) * 5)
    assert by_success(verdicts(s, CTX))["DDPG converges after about 150 episodes."] == "not applicable: no learning"
    assert by_return(verdicts(s, CTX))["DDPG converges after about 150 episodes."] == "holds"


def test_a_readings_bounds_are_written_once_and_move_its_verdict_and_its_criterion_together():
    """A reading is data: the same fields decide the verdict and write the criterion printed beside it."""
    from dataclasses import replace

    from twolink_edu.book.verdicts import AbruptRise, EpisodesNear, Reading

    s = {"fig6/DDPG": summary(), "fig6/DPPO": summary(rises=(Rise(0.6, 500.0, 0.3, 0.01),) * 2 + (Rise(*STEADY),) * 3)}
    near = CLAIMS[0].by_success
    assert isinstance(near, EpisodesNear) and near.measure(s, CTX).state == "holds" and "(75-300)" in near.criterion
    moved = replace(near, claimed=40)  # the seeds' 140-180 episodes are not within a factor 2 of 40
    assert moved.measure(s, CTX).state == "does not hold" and "of 40 (20-80)" in moved.criterion
    abrupt = CLAIMS[4].by_return
    assert isinstance(abrupt, AbruptRise) and abrupt.measure(s, CTX).state == "inconclusive"  # 2 abrupt seeds of 5
    laxer = replace(abrupt, holds_from=2)
    assert laxer.measure(s, CTX).state == "holds" and "at least 2 of 5 seeds" in laxer.criterion
    for claim in CLAIMS:  # every reading is one of the kinds, and names the curves its claim needs
        for reading in filter(None, claim.readings.values()):
            assert isinstance(reading, Reading) and set(reading.curves) <= set(claim.needs) and reading.criterion


def test_the_criteria_are_worded_from_the_values_the_verdicts_use():
    """A criterion's printed words come from the constants its verdict is judged with: change one and both move
    (in a process of its own, so that no other test sees the changed constants)."""
    import subprocess
    import sys

    from twolink_edu import stats
    from twolink_edu.book import verdicts

    assert stats.median_coverage(5) == 0.9375 and stats.median_coverage(3) == 0.75
    assert "p <= 0.05" in verdicts.COMPARED and "93.75% for the median of 5" in verdicts.WITHIN
    script = (
        "from twolink_edu import config, stats\n"
        "stats.ALPHA, stats.LEVEL, config.RUN_SEEDS = 0.01, 0.9, 3\n"
        "from twolink_edu.book import verdicts as v\n"
        "assert 'p <= 0.01' in v.COMPARED and 'the 90% t-interval' in v.MEAN_WITHIN, v.COMPARED\n"
        "assert '75% for the median of 3' in v.WITHIN and v.AbruptRise('x', 'return').p == 0.01, v.WITHIN\n"
        "assert 'of 3 seeds' in v.AbruptRise('x', 'return').criterion\n"
        "assert 'p > 0.01 against 200 shuffles' in v.NO_RISE, v.NO_RISE\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
