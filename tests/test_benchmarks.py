"""The benchmarks run (they are timed by hand, not here): each part of a learning step that ``ddpg_flops.py`` times
alone runs on the step's shapes, for one agent and a stack, and leaves the agent as it was; its variant of Adam is
Adam; ``reproduction_time.py`` adds a stack's phases and schedules tasks as ``reproduce`` runs them."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from twolink_edu.algos import ddpg
from twolink_edu.optim import Adam

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _module(name: str = "ddpg_flops"):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("k", [1, 2])
@pytest.mark.parametrize("fig7", [False, True], ids=["fig6", "fig7"])
def test_the_parts_of_a_step_run_alone_and_leave_the_agent_unchanged(k, fig7):
    bench = _module()
    cfg = ddpg.Config.fig7(hidden_sizes=(16, 16), batch_size=8) if fig7 else ddpg.Config(hidden_sizes=(16, 16))
    agent = bench.filled_agent(cfg, k)
    before = [a.copy() for a in (agent.actor.net.theta, agent.critic.theta, agent.opt_actor.state)]
    parts = bench.parts(agent, cfg, k, np.random.default_rng(0))
    assert list(parts) == ["products", "Adam x2", "soft updates x2", "replay sample", "layers' elementwise"]
    for run in parts.values():
        run()
    after = (agent.actor.net.theta, agent.critic.theta, agent.opt_actor.state)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    assert bench.step_flops(cfg) > 0


def test_the_float32_variant_of_adam_is_adam_to_rounding_and_the_variants_run():
    bench = _module()
    rng = np.random.default_rng(0)
    grads = rng.standard_normal((30, 50)).astype(np.float32)
    thetas = [np.ones(50, np.float32), np.ones(50, np.float32)]
    for opt, theta in zip(
        (Adam(50, dtype=np.float32), bench.Float32BiasAdam(50, dtype=np.float32)), thetas, strict=True
    ):
        for g in grads:
            opt.step(theta, g)
    np.testing.assert_allclose(thetas[1], thetas[0], rtol=1e-6)
    assert not np.allclose(thetas[0], 1.0)  # the steps moved it
    cfg = ddpg.Config(hidden_sizes=(16, 16))
    for k in (1, 2):
        out = bench.variants(cfg, k, calls=2, rounds=1)
        assert set(out) == {"step, Adam in float32", "Adam x2 as one call"}
        assert all(t > 0 for pair in out.values() for t in pair)


def test_the_reproduction_estimate_adds_a_stacks_phases_and_schedules_like_reproduce():
    bench = _module("reproduction_time")
    # a stack of seeds 0 and 1 stepping 100 and 250 times: 100 steps at c(2), then 150 at c(1)
    assert bench.task_seconds({0: 100, 1: 250}, (0, 1), {1: 1.0, 2: 1.5}) == 100 * 1.5 + 150 * 1.0
    # two cores, longest first: 10 and 6 side by side, then 3 on the core free at 6; a two-core task waits for both
    assert bench.schedule([("a", 10, 1), ("b", 6, 1), ("c", 3, 1)], 2) == 10
    assert bench.schedule([("a", 10, 1), ("b", 6, 1), ("c", 3, 2)], 2) == 13
    spec = bench.experiments.Curve(ddpg, ddpg.Config(hidden_sizes=(8,), learning_starts=50))
    assert 0 < bench.seconds_per_step(spec, 2, steps=900, skip=100) < 0.1
    with pytest.raises(ValueError, match="no window"):
        bench.seconds_per_step(spec, 1, steps=100, skip=100)


def test_the_committed_simulation_of_the_abrupt_criterion_is_the_scripts_and_holds_its_size():
    """The committed record of ``abrupt_null.py``: every scenario, the criterion's constants as they are now, its
    provenance; no gradual scenario flagged in more than 5% of seeds, the jump of half the rise in most."""
    from twolink_edu import stats
    from twolink_edu.book.fig_verdicts import read_simulation, simulation_table
    from twolink_edu.book.verdicts import AbruptRise
    from twolink_edu.curves import NULL_RESAMPLES, RISE

    bench, record = _module("abrupt_null"), read_simulation()
    c, criterion = record["config"], AbruptRise("x", "return")
    assert (c["resamples"], c["gradual_most"], c["block"], c["rise"]) == (NULL_RESAMPLES, stats.GRADUAL_MOST,
                                                                          stats.BLOCK, RISE)  # fmt: skip
    assert (c["alpha"], tuple(c["window"]), c["holds_from"]) == (criterion.p, criterion.window, criterion.holds_from)
    assert [r["scenario"] for r in record["rows"]] == list(bench.SCENARIOS) and c["seeds"] >= 300
    assert {"git_commit", "numpy", "twolink_edu", "platform"} <= set(record["provenance"])
    assert record["seconds"] > 0 and isinstance(record["seed"], int)
    gradual = [r for r in record["rows"] if r["kind"] == "gradual"]
    assert len(gradual) >= 6 and all(r["flagged"] <= stats.ALPHA and r["holds"] <= stats.ALPHA for r in gradual)
    rows = dict(zip(bench.SCENARIOS, record["rows"], strict=True))
    big = rows["jump of 0.5 of the rise at episode 500"]
    assert big["flagged"] >= 0.7 and big["holds"] >= 0.9  # chapter 10: "found in most seeds", "nearly every set"
    small = [r["flagged"] for k, r in rows.items() if r["kind"] == "jump" and ("0.2" in k or "0.3" in k)]
    persistent = [r["flagged"] for k, r in rows.items() if r["kind"] == "jump" and "phi" in k]  # phi rising
    assert len(small) == 3 and max(small) < 0.5 and len(persistent) == 3  # "a third or less is mostly missed"
    assert max(persistent) < 0.5 and persistent == sorted(persistent, reverse=True)  # "the more persistent"
    assert simulation_table(record).count("\n") == len(record["rows"]) + 1


def test_a_small_run_of_the_abrupt_simulation_agrees_in_kind_and_writes_its_record(tmp_path, capsys):
    bench = _module("abrupt_null")
    out = tmp_path / "sim.json"
    assert bench.main(["--seeds", "5", "--seed", "1", "--out", str(out)]) == 0
    from twolink_edu.book.fig_verdicts import read_simulation

    record = read_simulation(out)
    assert record["config"]["seeds"] == 5 and record["seed"] == 1 and record["rows"][0]["sets"] == 1
    flagged = {r["scenario"]: r["flagged"] for r in record["rows"]}
    assert all(flagged[k] <= 0.4 for k, (kind, _, _) in bench.SCENARIOS.items() if kind == "gradual"), flagged
    assert flagged["jump of 0.5 of the rise at episode 500"] >= 0.6, flagged
    assert "| jump of 0.5 of the rise at episode 500 | jump |" in capsys.readouterr().out
    assert bench.main(["--seeds", "0", "--out", str(tmp_path / "none.json")]) == 2
    assert not (tmp_path / "none.json").exists()
