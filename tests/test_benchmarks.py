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
