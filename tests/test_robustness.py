"""Chapter 10's robustness of the verdicts: ablations, the sound reward and model mismatch, from finished curves."""

from types import SimpleNamespace

import numpy as np
import pytest
from test_verdicts import CTX, summary, times

from twolink_edu import experiments
from twolink_edu.algos import ddpg
from twolink_edu.book.robustness import (
    APPLICABILITY_CLAIM,
    ArmResult,
    Robustness,
    applicability,
    readings_agree,
    robustness,
    sound_summaries,
    with_parameter_noise,
)
from twolink_edu.book.verdicts import CLAIMS, PARAM, Context, control_results, verdicts
from twolink_edu.envs import REACH_ID, REACH_SOUND_ID
from twolink_edu.experiments import Curve
from twolink_edu.runs import DamagedRun
from twolink_edu.stats import STATES

FAST, SLOW, SLOWER = times(100, 110, 90, 105, 95), times(300, 310, 290, 305, 295), times(900, 910, 890, 905, 895)
CLAIM_7 = "After about 400 episodes, parameter noise converges much faster than action noise."


def test_an_ablation_replaces_fig7s_parameter_noise_in_its_claims_only():
    paper = {"fig7/action noise": summary(to_90=SLOW), PARAM: summary(to_90=SLOWER)}
    found = with_parameter_noise(paper, CTX, summary(to_90=FAST))
    assert {v.claim.text for v in found} == {CLAIM_7}
    assert {v.reading: v.verdict for v in found}["success"] == "holds"  # the ablation is faster: the verdict turns
    assert {v.reading: v.verdict for v in verdicts(paper, CTX) if v.claim.text == CLAIM_7}["success"] == "does not hold"
    turned = Robustness(verdicts(paper, CTX), {"Baselines settings": found}, [], []).changes()
    assert any(line.startswith("Baselines settings (parameter noise) turns the task's reading") for line in turned)


def control(ik, task_space):
    return {"IK controller": SimpleNamespace(success_rate=ik, mean_return=0.0),
            "task-space controller": SimpleNamespace(success_rate=task_space, mean_return=50.0)}  # fmt: skip


def test_applicability_is_judged_against_each_controller_on_every_arm():
    better = ArmResult("links 90-110", (0.9, 1.0, 0.95), 50.0, control(0.0, 1.0))
    worse = ArmResult("physics", (0.8, 0.7, 0.75), 40.0, control(1.0, 1.0))
    assert applicability([better]) == {"IK controller": "holds", "task-space controller": "does not hold"}
    assert set(applicability([better, worse]).values()) == {"does not hold"}
    assert applicability([]) == {}
    assert set(applicability([better], expected=2).values()) == {"not measured"}  # one of two arms finished
    tie = ArmResult("links 110-90", (1.0, 1.0), 52.0, control(1.0, 0.5))
    assert applicability([tie])["IK controller"] == "does not hold"  # "more often": a tie is not stronger
    close = ArmResult("links 110-90", (0.6, 1.0, 0.8), 52.0, control(0.7, 0.7))  # 80% [30, 100] against 70%
    assert applicability([close])["IK controller"] == "inconclusive"
    from twolink_edu.book.robustness import arms_text

    (line,) = arms_text([better])
    assert line.startswith("links 90-110: DDPG 95% [")
    assert "IK controller 0% (return 0.0): holds; task-space controller 100% (return 50.0): does not hold" in line


def test_the_table_has_a_row_per_claim_and_marks_what_is_not_run():
    paper = {"fig6/DDPG": summary()}
    table = Robustness(verdicts(paper, CTX), {}, [], []).markdown().splitlines()
    assert len(table) == 2 + len(CLAIMS) + 1  # and "stronger applicability", which only the mismatch tests
    row = next(line for line in table if line.startswith(f"| {CLAIM_7}"))
    assert row.endswith("| not measured | not measured | not measured | not measured | - |")
    row = next(line for line in table if line.startswith("| DDPG beats traditional control."))
    assert row.endswith("| - | not measured | - |")
    assert table[-1] == f"| {APPLICABILITY_CLAIM} | - | - | - | - | not measured |"
    arm = ArmResult("links 90-110", (0.9, 1.0), 50.0, control(0.0, 0.0))
    assert (
        Robustness(verdicts(paper, CTX), {}, [], [arm], 1)
        .markdown()
        .endswith("| against the IK controller: holds; against the task-space controller: holds |")
    )


def test_changes_name_each_turned_verdict_and_nothing_unmeasured():
    paper = verdicts({"fig6/DDPG": summary(to_90=times(150, 120, 180, 160, 170))}, CTX)
    slow = verdicts({"fig6/DDPG": summary(to_90=SLOWER)}, CTX)  # the sound reward, say: 900 episodes
    turned = Robustness(paper, {}, slow, []).changes()
    assert turned == [
        "the sound reward turns the task's reading (success) of 'DDPG converges after about 150 episodes.' "
        "from holds to does not hold"
    ]
    claim = "DDPG converges after about 150 episodes."
    assert Robustness(paper, {}, slow, []).turned() == {(claim, "success"): [("the sound reward", "does not hold")]}
    table = Robustness(paper, {}, slow, []).markdown().splitlines()
    row = next(line for line in table if line.startswith(f"| {claim}"))
    assert row.startswith(f"| {claim} | holds | holds (turned by the sound reward) | - | holds / does not hold |"), row
    assert Robustness(paper, {}, paper, []).changes() == []  # the same verdicts: nothing turns
    assert "turned" not in Robustness(paper, {}, paper, []).markdown()
    assert Robustness(paper, {}, verdicts({}, CTX), []).changes() == []  # "not measured" turns nothing
    vague = verdicts({"fig6/DDPG": summary(to_90=times(150, 200, 250, 290, 340))}, CTX)  # inconclusive
    assert Robustness(paper, {}, vague, []).changes() == []  # a verdict that becomes inconclusive is not turned


def test_two_changes_that_turn_one_verdict_are_named_together():
    flat = np.linspace(-100, 55, 2000)
    paper = verdicts({"fig7/action noise": summary(return_curve=flat, to_return=SLOW),
                      PARAM: summary(to_return=FAST)}, CTX)  # fmt: skip
    below = summary(return_curve=flat - 1, to_return=SLOWER)  # slower, and its return curve ends below
    turning = with_parameter_noise({"fig7/action noise": summary(return_curve=flat, to_return=SLOW)}, CTX, below)
    robust = Robustness(paper, {"Fig6-sized networks": turning}, turning, [])
    assert robust.turned()[(CLAIM_7, "return")] == [
        ("Fig6-sized networks", "does not hold"),
        ("the sound reward", "does not hold"),
    ]
    claim = next(c for c in CLAIMS if c.text == CLAIM_7)
    assert robust.turned_by(claim, "return") == ("Fig6-sized networks and the sound reward", "does not hold")
    assert robust.turned_by(claim, "success") is None
    row = next(line for line in robust.markdown().splitlines() if line.startswith(f"| {CLAIM_7}"))
    assert row.startswith(f"| {CLAIM_7} | holds (turned by Fig6-sized networks and the sound reward) |"), row
    assert len(robust.changes()) == 2  # one line per change
    numbers = [line for line in robust.numbers() if line.startswith("sound reward, after about 400 episodes")]
    assert len(numbers) == 2, robust.numbers()  # the claim in the sentence, its first word in lower case
    assert "parameter noise's return curve ends below action noise's" in numbers[0]  # not "from episode nan"
    three = Robustness(paper, {"Fig6-sized networks": turning, "no LayerNorm": turning}, turning, [])
    assert three.turned_by(claim, "return") == (
        "Fig6-sized networks, no LayerNorm and the sound reward",
        "does not hold",
    )


TINY_DDPG = ddpg.Config(hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)


@pytest.fixture
def tiny(monkeypatch):
    """Two-seed, three-episode versions of the three experiments, with one curve each."""
    param = ddpg.Config(hidden_sizes=(16,), noise="param", learning_starts=50, max_episode_steps=40)
    arm = {"task": {"l1": 90.0, "l2": 110.0}}
    monkeypatch.setitem(experiments.EXPERIMENTS, "ablation", {"Baselines settings": Curve(ddpg, param)})
    monkeypatch.setitem(experiments.EXPERIMENTS, "sound", {"DDPG": Curve(ddpg, TINY_DDPG, env=REACH_SOUND_ID)})
    other = {"task": {"l1": 110.0, "l2": 90.0}}
    monkeypatch.setitem(
        experiments.EXPERIMENTS,
        "mismatch",
        {
            "links 90-110": Curve(ddpg, TINY_DDPG, env=REACH_ID, env_kwargs=arm),
            "links 110-90": Curve(ddpg, TINY_DDPG, env=REACH_ID, env_kwargs=other),  # never trained here
        },
    )


def test_robustness_reads_finished_curves_only(tiny, tmp_path):
    for figure in ("ablation", "sound", "mismatch"):
        for seed in (0, 1):
            experiments.run(figure, next(iter(experiments.EXPERIMENTS[figure])), seed, 3, out_dir=tmp_path,
                            eval_episodes=2)  # fmt: skip
    experiments.run("sound", "DDPG", 3, 3, out_dir=tmp_path, eval_episodes=2)  # seed 2 missing: seeds 0-1 finish
    assert list(experiments.complete("sound", tmp_path, seeds=2, episodes=3)) == ["DDPG"]
    assert experiments.complete("sound", tmp_path, seeds=3, episodes=3) == {}  # seed 2 is not there
    assert experiments.complete("sound", tmp_path, seeds=2, episodes=2000) == {}  # not the full budget
    with pytest.raises(ValueError, match="unknown experiment"):
        experiments.complete("fig9", tmp_path)

    assert list(sound_summaries(experiments.complete("sound", tmp_path, 2, 3))) == ["fig6/DDPG"]  # the paper's key

    ctx = Context(control_results(REACH_ID, episodes=2))
    found = robustness({}, ctx, tmp_path, seeds=2, episodes=3, tuning_episodes=2)
    assert list(found.ablations) == ["Baselines settings"]
    assert {v.claim.text for v in found.ablations["Baselines settings"]} == {CLAIM_7}
    assert [a.arm for a in found.arms] == ["links 90-110"]
    assert found.arms[0].control["IK controller"].success_rate == 0.0  # the model is wrong
    assert set(found.arms[0].tuning) == set(found.arms[0].control)  # each controller tuned to the arm
    assert set(found.applicability.values()) == {"not measured"}  # links 110-90 is not finished
    by_claim = {v.claim.text: v.verdict for v in found.sound if v.reading == "success"}
    assert by_claim["DDPG converges after about 150 episodes."] in STATES  # 3 episodes: no learning, most likely
    assert by_claim["A3C trains fastest in wall-clock time."] == "not measured"  # sound/A3C is not
    assert len(found.markdown().splitlines()) == 3 + len(CLAIMS) and found.numbers()
    read = {f: experiments.complete(f, tmp_path, 2, 3) for f in ("ablation", "sound", "mismatch")}
    again = robustness({}, ctx, finished=read, tuning_episodes=2)  # runs read once by the caller: the same table
    assert again.markdown() == found.markdown() and again.numbers() == found.numbers()


def test_the_companion_figures_draw_finished_curves_only(tiny, tmp_path):
    from twolink_edu.book.fig_noise import sigma_paths
    from twolink_edu.book.fig_results import figure_sound

    for seed in (0, 1):
        experiments.run("sound", "DDPG", seed, 3, out_dir=tmp_path, eval_episodes=2)
        experiments.run("ablation", "Baselines settings", seed, 3, out_dir=tmp_path, eval_episodes=2)
    assert figure_sound(tmp_path).axes  # whatever is stored, marked as a small run
    with pytest.raises(ValueError, match="no curve of sound is finished"):
        figure_sound(tmp_path, finished=True)  # two seeds of three episodes are not the paper's budget
    with pytest.raises(ValueError, match="no curve of sound is finished"):
        figure_sound(tmp_path, finished={})  # the same, when the caller has read the finished curves
    read = experiments.complete("sound", tmp_path, seeds=2, episodes=3)
    assert len(figure_sound(finished=read).axes[0].lines) >= 1  # the curves handed in, not the folder's
    fig = sigma_paths(experiments.complete("ablation", tmp_path, seeds=2, episodes=3))
    (ax,) = fig.axes
    assert ax.get_title() == "Baselines settings (2 seeds)" and len(ax.lines) == 2 * 2 + 1  # σ and d per seed, δ


def test_a_damaged_run_is_an_error_not_an_unfinished_curve(tiny, tmp_path):
    for seed in (0, 1):
        experiments.run("sound", "DDPG", seed, 3, out_dir=tmp_path, eval_episodes=2)
    (tmp_path / "sound_ddpg_seed1.npz").write_bytes(b"not a history")
    with pytest.raises(DamagedRun, match="sound_ddpg_seed1"):
        experiments.complete("sound", tmp_path, seeds=2, episodes=3)


def test_readings_agree_counts_claims_judged_both_ways():
    s = {"fig6/DDPG": summary(eval_returns=(55.0, 55.5, 54.5, 55.2, 54.8))}  # more return than IK, less success
    found = verdicts(s, CTX)
    agree, judged, measured = readings_agree(found)
    by = {(v.claim.text, v.reading): v.verdict for v in found}
    assert by[("DDPG beats traditional control.", "return")] != by[("DDPG beats traditional control.", "success")]
    assert judged == 2 and agree == 1  # "converges after 150" agrees; "beats control" does not; the rest unmeasured
    assert measured == 2
    vague = verdicts({"fig6/DDPG": summary(to_90=times(150, 200, 250, 290, 340))}, CTX)  # success inconclusive
    assert readings_agree(vague)[1:] == (1, 2)  # measured both ways, but decided both ways only once
