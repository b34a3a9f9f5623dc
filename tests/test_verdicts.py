"""Chapter 10's measurements: episodes to success, bands, and the claim verdicts."""

from types import SimpleNamespace

import numpy as np
import pytest

from twolink_edu.algos.common import History
from twolink_edu.book.verdicts import CLAIMS, CurveSummary, bootstrap_ci, episodes_to_success, verdicts


def history(success):
    h = History(("return", "success"))
    for s in success:
        h.append(**{"return": 60.0 * s, "success": float(s)})
    return h


def test_episodes_to_success():
    assert episodes_to_success(history([0] * 100 + [1] * 200)) == 190  # the 100-episode rate reaches 0.9 at 190
    assert np.isnan(episodes_to_success(history([0, 1] * 150)))  # stuck at 50%
    assert episodes_to_success(history([1] * 20), window=10) == 10  # not before a full window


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
    )
    return CurveSummary(**{**base, **kw})


def test_verdicts_follow_their_criteria():
    s = {
        "fig6/DDPG": summary(),
        "fig6/A3C": summary(wall_time_s=200.0, eval_success=0.5),
        "fig6/DPPO": summary(to_90=(900.0, 800.0, 1000.0)),
    }
    ik = SimpleNamespace(success_rate=1.0, mean_return=52.9)
    result = {claim.text: verdict for claim, _, verdict in verdicts(s, ik)}
    assert result["DDPG converges after about 150 episodes."] == "holds"
    assert result['DDPG\'s reward is "stable at about 75".'] == "does not hold"
    assert result["A3C trains fastest in wall-clock time."] == "holds"
    assert result["DDPG beats traditional control."] == "does not hold"
    better_return = {**s, "fig6/DDPG": summary(eval_return=55.0)}  # more return, less success: the loophole
    assert (
        dict((c.text, v) for c, _, v in verdicts(better_return, ik))["DDPG beats traditional control."]
        == "does not hold"
    )
    claim_7 = "After about 400 episodes, parameter noise converges much faster than action noise."
    assert result[claim_7] == "not measured"
    assert len(result) == len(CLAIMS)


def test_parameter_noise_claim():
    ik = SimpleNamespace(success_rate=1.0, mean_return=52.9)
    claim_7 = "After about 400 episodes, parameter noise converges much faster than action noise."

    def verdict(param, action):
        out = {c.text: (n, v) for c, n, v in verdicts({"fig7/parameter noise": param, "fig7/action noise": action}, ik)}
        return out[claim_7]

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
