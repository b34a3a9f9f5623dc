"""The controllers tuned to an arm (chapter 10, §10.5): a gain sweep on a tuning set apart from the evaluation set."""

from types import SimpleNamespace

import pytest

from twolink_edu import experiments, tuning
from twolink_edu.book.robustness import ArmResult, arms_text, tuning_table
from twolink_edu.book.verdicts import control_results
from twolink_edu.config import EVAL_EPISODES, EVAL_SEED, TUNING_SEED
from twolink_edu.envs import env_spec
from twolink_edu.task import ReachTask

LATE = env_spec(*experiments.MISMATCHED_ARMS["commands 3 steps late"])


def test_the_sweep_chooses_by_the_tuning_set_alone(monkeypatch):
    """A fake evaluation that favours gain 1 on the evaluation set's episodes and gain 0.2 elsewhere: the sweep must
    pick 0.2, and never start an episode from an evaluation seed."""
    seen = []

    def fake_evaluate(policy, env, episodes, seed):
        seen.extend(range(seed, seed + episodes))
        on_eval = seed < EVAL_SEED + EVAL_EPISODES and EVAL_SEED < seed + episodes
        good = policy.gain == (1.0 if on_eval else 0.2)
        return SimpleNamespace(success_rate=float(good), mean_return=50.0 * good)

    monkeypatch.setattr(tuning, "evaluate", fake_evaluate)
    found = tuning.tune("IK controller", LATE, ReachTask(), episodes=7)
    assert found.gain == 0.2 and set(found.sweep) == set(tuning.GAINS["IK controller"])
    assert seen and min(seen) == TUNING_SEED and not set(seen) & set(range(EVAL_SEED, EVAL_SEED + EVAL_EPISODES))


def test_ties_go_to_the_higher_return_then_the_first_gain(monkeypatch):
    returns = {0.1: 40.0, 0.2: 52.0, 0.3: 52.0, 0.5: 10.0, 1.0: 60.0}
    success = {0.1: 1.0, 0.2: 1.0, 0.3: 1.0, 0.5: 1.0, 1.0: 0.9}
    monkeypatch.setattr(tuning, "evaluate", lambda policy, env, episodes, seed: SimpleNamespace(
        success_rate=success[policy.gain], mean_return=returns[policy.gain]))  # fmt: skip
    assert tuning.tune("task-space controller", LATE, ReachTask(), episodes=3).gain == 0.2


def test_a_tuning_set_that_shares_an_episode_with_the_evaluation_set_is_refused():
    with pytest.raises(ValueError, match="share episodes with the evaluation set"):
        tuning.tune("IK controller", LATE, ReachTask(), episodes=5, seed=EVAL_SEED + EVAL_EPISODES - 2)
    with pytest.raises(ValueError, match="share episodes with the evaluation set"):
        tuning.tune("IK controller", LATE, ReachTask(), episodes=5, seed=EVAL_SEED - 3)


def test_on_the_delayed_arm_the_tuned_ik_controller_succeeds_where_the_untuned_one_failed():
    found = tuning.tune("IK controller", LATE, ReachTask(), gains=(0.2, 0.3, 1.0), episodes=4)
    assert found.gain in (0.2, 0.3) and found.sweep[1.0].success_rate == 0.0  # the default overshoots on the tuning set
    gains = ({}, {"IK controller": found.gain})
    untuned, tuned = (control_results(LATE, episodes=6, gains=g)["IK controller"] for g in gains)
    assert untuned.success_rate == 0.0 and tuned.success_rate == 1.0  # on the evaluation set


def result(success, ret):
    return SimpleNamespace(success_rate=success, mean_return=ret)


def test_the_tuning_table_shows_every_gain_and_the_chosen_one():
    sweep = {0.3: result(1.0, 52.3), 1.0: result(0.0, -0.2)}
    arm = ArmResult("commands 3 steps late", (0.0, 0.0), 0.7, {"IK controller": result(1.0, 52.1)},
                    {"IK controller": tuning.Tuned("IK controller", sweep, 0.3)})  # fmt: skip
    header, _, row = tuning_table([arm]).splitlines()
    assert header.startswith("| arm | controller | default gain | tuning set: gain 0.3 | gain 1 | chosen gain |")
    assert row == "| commands 3 steps late | IK controller | 1 | **100% / 52.3** | 0% / -0.2 | 0.3 | 100% / 52.1 |"
    assert "IK controller (gain 0.3, tuned) 100% (return 52.1): does not hold" in arms_text([arm])[0]
    assert tuning_table([ArmResult("links 90-110", (1.0,), 50.0, {"IK controller": result(0.0, 0.0)})]) == ""
