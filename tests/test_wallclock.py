"""How the wall-clock verdict depends on the costs per env step (chapter 10): where it turns, on each measurement."""

import numpy as np
import pytest
from test_verdicts import IK, steps, summary

from twolink_edu import experiments, stats, timing
from twolink_edu.book import wallclock
from twolink_edu.book.verdicts import Context, paper_summaries, smaller

COSTS = {"timings": [{"curve": c, "steps": 1000, "wall_s": w, "core_s": w} for c, w in
                     (("DDPG", 1.0), ("A3C", 1.0), ("DPPO", 1.0))]}  # fmt: skip
S = {
    "fig6/A3C": summary(steps_to_90=steps(10e3, 11e3, 12e3, 13e3, 14e3)),
    "fig6/DDPG": summary(steps_to_90=steps(20e3, 21e3, 22e3, 23e3, 24e3)),
    "fig6/DPPO": summary(steps_to_90=steps(30e3, 32e3, 34e3, 36e3, 38e3)),
}


def test_the_turns_cover_every_factor_and_agree_with_the_rank_test_there():
    ctx = Context({"IK controller": IK}, COSTS)
    reading = wallclock.CLAIM.by_success
    found = wallclock.turns(reading, S, ctx)
    assert set(found) == {"fig6/DDPG", "fig6/DPPO"}
    for key, segments in found.items():
        assert segments[0][0] == 0 and segments[-1][1] == np.inf
        assert all(a[1] == b[0] and a[2] != b[2] for a, b in zip(segments, segments[1:], strict=False))
        assert segments[0][2] == stats.HOLDS and segments[-1][2] == stats.FAILS
        a3c, other = reading.values(S, ctx, "fig6/A3C"), reading.values(S, ctx, key)
        for f in (0.3, 1.0, 1.5, 1.7, 2.0, 2.3, 3.0, 5.0):  # the state at a factor is the rank test's on the seconds
            assert wallclock.state_at(segments, f) == smaller(a3c.scaled(f), other), (key, f)
    # every A3C seed faster than every DDPG seed up to 20/14: the claimed order holds there, the reverse from 24/10
    (low, high, first), *_ = found["fig6/DDPG"]
    assert first == stats.HOLDS and high > 20 / 14 - 1e-9
    assert found["fig6/DDPG"][-1][0] <= 24 / 10 + 1e-9


def test_a_measurement_gives_its_factors_and_verdicts():
    ctx = Context({"IK controller": IK}, COSTS)
    slower = {"timings": [*COSTS["timings"][:1], {"curve": "A3C", "steps": 1000, "wall_s": 3.0, "core_s": None},
                          *COSTS["timings"][2:]], "how": "", "provenance": {"platform": {"cpu": "Y"}}}  # fmt: skip
    (m,) = wallclock.measurements(S, ctx, {"slower A3C": slower})
    assert m["factors"] == {"fig6/DDPG": pytest.approx(3.0), "fig6/DPPO": pytest.approx(3.0)}
    assert m["verdicts"]["success"] == stats.FAILS and m["cost_us"]["A3C"] == pytest.approx(3000)
    record = {"turns": {"success": {}}, "measurements": [m, {**m, "cpu": "Z", "verdicts": {"success": stats.HOLDS}}]}
    assert wallclock.overall(record) == {"success": "depends on the CPU"}


def test_the_shipped_sensitivity_is_what_the_committed_runs_and_timing_give():
    shipped = wallclock.read()
    ctx = Context({}, timing.read())
    again = wallclock.sensitivity(paper_summaries(), ctx, wallclock.shipped_records(experiments.stored_runs("fig6")))
    for r, by in again["turns"].items():
        for key, segments in by.items():
            kept = shipped["turns"][r][key]
            assert [s for *_, s in kept] == [s for *_, s in segments], (r, key)
            assert [lo for lo, *_ in kept] == pytest.approx([lo for lo, *_ in segments])
    for kept, now in zip(shipped["measurements"], again["measurements"], strict=True):
        assert kept["verdicts"] == now["verdicts"] and kept["factors"] == pytest.approx(now["factors"])
        assert kept["cpu"] == now["cpu"] and kept["git_dirty"] == now["git_dirty"]
    # each measurement's verdict is the turns' state at its factors, for both comparisons
    for m in shipped["measurements"]:
        for r, by in shipped["turns"].items():
            segments = {k: [(lo, np.inf if hi is None else hi, s) for lo, hi, s in v] for k, v in by.items()}
            at = [wallclock.state_at(segments[k], f) for k, f in m["factors"].items()]
            assert stats.all_of(at) == m["verdicts"][r], (m["name"], r)
    assert shipped["provenance"]["git_dirty"] is False  # made from a committed tree
    cpus = {m["cpu"] for m in shipped["measurements"]}
    assert any(c.startswith("AMD") for c in cpus) and any(c.startswith("Intel") for c in cpus)


def test_the_command_refuses_a_folder_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        wallclock.main(["--out", str(tmp_path)])
    assert err.value.code == 2 and "is a folder" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"python -m twolink_edu.book.wallclock --out .*missing.json"):
        wallclock.read(tmp_path / "missing.json")
