"""The controlled timings behind the wall-clock claim, and the sampled evaluations behind the A3C claims."""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from twolink_edu import experiments, timing
from twolink_edu.book import sampled
from twolink_edu.cli import RESCORE_RETURN_TOLERANCE, RESCORE_SUCCESS_TOLERANCE
from twolink_edu.runs import RESULTS_DIR, platform_fingerprint


def test_a_small_timing_measures_each_learner_alone_and_interleaved(tmp_path):
    record = timing.measure(repeats=2, steps={"DDPG": 400, "A3C": 600, "DPPO": 600}, report=lambda line: None)
    order = [(t["repeat"], t["curve"]) for t in record["timings"]]
    assert order == [(0, "DDPG"), (0, "A3C"), (0, "DPPO"), (1, "A3C"), (1, "DPPO"), (1, "DDPG")]  # rotated
    for t in record["timings"]:
        assert t["steps"] >= {"DDPG": 400, "A3C": 600, "DPPO": 600}[t["curve"]] and t["wall_s"] > 0
    a3c = [t for t in record["timings"] if t["curve"] == "A3C"]
    assert all(t["core_s"] > 0 for t in a3c)  # the worker processes' time is counted
    assert record["schema"] == timing.SCHEMA and record["provenance"]["platform"] == platform_fingerprint()
    path = tmp_path / "timing.json"
    path.write_text(json.dumps(record))
    again = timing.read(path)
    cost = timing.per_step(again, "DDPG")
    assert cost == pytest.approx(
        np.median([t["wall_s"] / t["steps"] for t in record["timings"] if t["curve"] == "DDPG"])
    )
    assert timing.seconds_at(1000, again, "DDPG") == pytest.approx(1000 * cost)


def test_the_learners_can_be_timed_on_the_spatial_arm(tmp_path):
    t = timing.time_alone("DDPG", 300, figure="fig6_3d")
    assert t["steps"] >= 300 and t["wall_s"] > 0
    with pytest.raises(ValueError, match=r"--figure fig6_3d"):
        timing.read(tmp_path / "missing.json", figure="fig6_3d")


def test_a_damaged_timing_record_says_how_to_make_one(tmp_path):
    bad = tmp_path / "timing.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match=r"python -m twolink_edu.timing --out .*timing.json"):
        timing.read(bad)
    bad.write_text(json.dumps({"schema": "something else"}))
    with pytest.raises(ValueError, match="not a timing record"):
        timing.read(bad)
    with pytest.raises(ValueError, match="no timings of 'SAC'"):
        timing.per_step({"timings": []}, "SAC")


def test_the_timing_command_refuses_a_folder_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        timing.main(["--out", str(tmp_path)])
    assert err.value.code == 2 and "is a folder" in capsys.readouterr().err


@pytest.mark.parametrize(("figure", "repeats"), [("fig6", 5), ("fig6_3d", 3)])
def test_the_shipped_timing_is_complete_and_says_how_it_was_taken(figure, repeats):
    record = timing.read(figure=figure)
    assert {t["curve"] for t in record["timings"]} == set(timing.CURVES)
    assert len(record["timings"]) == repeats * len(timing.CURVES)
    assert "alone" in record["how"] and "interleaved" in record["how"] and "idle" in record["how"]
    assert f"{repeats} repeats" in record["how"] and ("Reach3D" in record["how"]) == (figure == "fig6_3d")
    made = record["provenance"]
    assert made["git_commit"] != "unknown" and made["platform"]["cpu"] and made["finished"]
    for curve in timing.CURVES:  # the repeats agree: a quiet machine
        costs = [t["wall_s"] / t["steps"] for t in record["timings"] if t["curve"] == curve]
        assert max(costs) / min(costs) < 1.25, curve


def test_the_shipped_sampled_evaluations_cover_every_on_policy_run():
    record = sampled.read()
    runs = sampled.on_policy_runs()
    # every A3C and DPPO run of fig6, sound and fig6_3d
    assert len(runs) == 30 and sorted(record) == sorted(sampled.key(r) for r in runs)
    assert all(sampled.of(r, record) is not None for r in runs)


def test_a_sampled_evaluation_scores_again_as_recorded():
    record = sampled.read()
    run = experiments.stored_runs("fig6")["A3C"][0]
    kept, again = sampled.of(run, record), sampled.score(run)
    made = json.loads((RESULTS_DIR / "sampled.json").read_text())["provenance"]
    if made["platform"] == platform_fingerprint():
        assert again == kept
    else:  # another CPU rounds differently: within the re-score's calibrated tolerance
        assert abs(again["mean_return"] - kept["mean_return"]) <= RESCORE_RETURN_TOLERANCE
        assert abs(again["success_rate"] - kept["success_rate"]) <= RESCORE_SUCCESS_TOLERANCE + 1e-12


def test_a_record_of_another_run_of_the_same_name_is_not_used():
    record = sampled.read()
    run = experiments.stored_runs("fig6")["A3C"][0]
    other = {sampled.key(run): {**sampled.of(run, record), "finished": "some other day"}}
    assert sampled.of(run, other) is None


def stored(seed, steps, wall, trained_with):
    history = {"steps": np.asarray(steps, float), "wall_time": np.asarray(wall, float)}
    return SimpleNamespace(meta={"seed": seed, "provenance": {"trained_with": trained_with, "platform": {"cpu": "X"}}},
                           history=history)  # fmt: skip


def test_the_runs_own_costs_come_from_where_a_learner_trained_alone():
    stack = {"seeds": [0, 1, 2]}
    # a stack of three: seed 1 trains on alone from step 3000 (where seed 2 ended) to 5000, in 3 more seconds
    ddpg = [stored(0, [1000, 2000], [1, 2], stack), stored(1, [1000, 2000, 3000, 4000, 5000], [1, 2, 3, 4.5, 6], stack),
            stored(2, [1500, 3000], [1.5, 3], stack)]  # fmt: skip
    a3c = [stored(s, [500, 1000], [0.05, 0.1 + s / 100], "alone") for s in range(3)]
    record = timing.from_runs({"DDPG": ddpg, "A3C": a3c})
    (alone,) = [t for t in record["timings"] if t["curve"] == "DDPG"]
    assert (alone["steps"], alone["wall_s"], alone["stretch"]) == (2000, 3.0, "seed 1 alone, after the stack's other "
                                                                   "seeds finished")  # fmt: skip
    assert timing.per_step(record, "DDPG") == pytest.approx(1.5e-3)
    assert timing.per_step(record, "A3C") == pytest.approx(0.11 / 1000)  # the median seed's whole run
    assert np.isnan(timing.per_step(record, "A3C", "core_s"))  # not recorded
    assert record["provenance"] == {"platform": {"cpu": "X"}} and "not controlled" in record["how"]
    partial = timing.from_runs({"DDPG": ddpg[:2]})  # a stack not all there: when its last seed was alone is unknown
    assert partial["timings"] == []


def test_the_committed_fig6_runs_give_their_training_machines_costs():
    record = timing.from_runs(experiments.stored_runs("fig6"))
    assert record["provenance"]["platform"]["cpu"].startswith("Intel")
    by = {c: [t for t in record["timings"] if t["curve"] == c] for c in timing.CURVES}
    assert len(by["A3C"]) == 5 and len(by["DDPG"]) == len(by["DPPO"]) == 1  # five runs alone; one stack each
    assert all(t["steps"] > 1000 for ts in by.values() for t in ts)
    a3c = [1e6 * t["wall_s"] / t["steps"] for t in by["A3C"]]
    assert 100 < min(a3c) and max(a3c) < 150  # A3C's five runs: 120-127 µs per step on the Xeon


def test_chapter_10s_account_of_the_shipped_timing_is_its_provenance():
    """Chapter 10 says the shipped record predates the timer's warning (its description is the older timer's), and the
    README that it was made from a tree with uncommitted changes: a new record, made by today's timer, must change
    those words."""
    record = timing.read()
    assert "meant to be otherwise idle" not in record["how"]  # today's timer writes this beside its warning
    assert record["provenance"]["git_dirty"] is True
    chapter = json.loads((Path(__file__).parents[1] / "book" / "10_what_holds_up.ipynb").read_text())
    text = " ".join(" ".join("".join(c["source"]) for c in chapter["cells"]).split())
    assert "the shipped record is older than that warning" in text
