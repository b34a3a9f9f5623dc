"""Chapter 10's measurements: episodes to success, bands, and the claim verdicts."""

from types import SimpleNamespace

import numpy as np
import pytest

from twolink_edu.algos.common import History
from twolink_edu.book.verdicts import (
    CLAIMS,
    CurveSummary,
    bootstrap_ci,
    episodes_to_return,
    episodes_to_success,
    first_reaching,
    late_rise,
    verdicts,
)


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
    assert share < 0.15  # a steady climb makes about a tenth of its rise in any 100 episodes


def test_the_dppo_claim_needs_both_the_timing_and_the_jump():
    ik = SimpleNamespace(success_rate=1.0, mean_return=52.9)

    def verdict(**kw):
        found = verdicts({"fig6/DPPO": summary(**kw)}, ik)
        return {v.reading: v.verdict for v in found if v.claim.text.startswith("DPPO changes abruptly")}

    around_500 = dict(return_50=(500.0, 520.0, 480.0, 900.0, 1500.0))
    jumps = ((0.5, 600.0),) * 3 + ((0.1, 1500.0),) * 2
    assert verdict(**around_500, rises=jumps, rises_success=jumps) == {"return": "holds", "success": "holds"}
    creeping = ((0.1, 600.0),) * 5
    assert verdict(**around_500, rises=creeping, rises_success=jumps)["return"] == "does not hold"
    late = ((0.5, 1500.0),) * 5
    assert verdict(**around_500, rises=jumps, rises_success=late)["success"] == "does not hold"


def test_bootstrap_ci():
    m, lo, hi = bootstrap_ci(np.array([100.0, 120.0, np.nan, 110.0]))
    assert m == pytest.approx(110.0) and lo <= m <= hi
    assert np.isnan(bootstrap_ci(np.array([np.nan]))[0])


def summary(**kw):
    base = dict(
        seeds=5,
        episodes=2000,
        to_90=(150.0, 120.0, 180.0),
        reached_90=5,
        final_train_success=1.0,
        final_train_return=56.0,
        eval_success=0.97,
        eval_return=52.0,
        eval_steps=66.0,
        wall_time_s=500.0,
        fluctuation=0.5,
        to_return=(120.0, 100.0, 140.0),
        reached_return=5,
        fluctuation_success=0.01,
        seconds_to_90=100.0,
        seconds_to_return=80.0,
        return_curve=np.linspace(-100, 55, 2000),
    )
    return CurveSummary(**{**base, **kw})


def by_success(found):
    return {v.claim.text: v.verdict for v in found if v.reading == "success"}


def by_return(found):
    return {v.claim.text: v.verdict for v in found if v.reading == "return"}


def test_verdicts_follow_their_criteria():
    s = {
        "fig6/DDPG": summary(),
        "fig6/A3C": summary(wall_time_s=200.0, eval_success=0.5, seconds_to_90=50.0, seconds_to_return=40.0),
        "fig6/DPPO": summary(to_90=(900.0, 800.0, 1000.0)),
    }
    ik = SimpleNamespace(success_rate=1.0, mean_return=52.9)
    result = by_success(verdicts(s, ik))
    assert result["DDPG converges after about 150 episodes."] == "holds"
    assert by_return(verdicts(s, ik))['DDPG\'s reward is "stable at about 75".'] == "does not hold"
    assert result['DDPG\'s reward is "stable at about 75".'] == "-"  # a claim about the reward's level only
    assert result["A3C trains fastest in wall-clock time."] == "holds"
    assert result["DDPG beats traditional control."] == "does not hold"
    better_return = {**s, "fig6/DDPG": summary(eval_return=55.0)}  # more return, less success: the loophole
    assert by_return(verdicts(better_return, ik))["DDPG beats traditional control."] == "holds"
    assert by_success(verdicts(better_return, ik))["DDPG beats traditional control."] == "does not hold"
    claim_7 = "After about 400 episodes, parameter noise converges much faster than action noise."
    assert result[claim_7] == "not measured"
    assert len(result) == len(CLAIMS) and len(verdicts(s, ik)) == 2 * len(CLAIMS)


def test_parameter_noise_claim():
    ik = SimpleNamespace(success_rate=1.0, mean_return=52.9)
    claim_7 = "After about 400 episodes, parameter noise converges much faster than action noise."

    def verdict(param, action):
        found = verdicts({"fig7/parameter noise": param, "fig7/action noise": action}, ik)
        return next((v.numbers, v.verdict) for v in found if v.claim.text == claim_7 and v.reading == "success")

    faster = verdict(summary(to_90=(100.0, 90.0, 110.0)), summary(to_90=(300.0, 250.0, 350.0)))
    assert faster[1] == "holds"
    overlapping = verdict(summary(to_90=(200.0, 150.0, 260.0)), summary(to_90=(300.0, 250.0, 350.0)))
    assert overlapping[1] == "does not hold"
    fewer_seeds = verdict(summary(to_90=(100.0, 90.0, 110.0), reached_90=2), summary(to_90=(300.0, 250.0, 350.0)))
    assert fewer_seeds[1] == "does not hold"  # fast in the seeds that got there, but most never did
    never = verdict(summary(to_90=(np.nan,) * 3, reached_90=0), summary())
    assert never == (
        "episodes to 90% success: parameter noise never (0/5 seeds), action noise 150 (5/5 seeds)",
        "does not hold",
    )
