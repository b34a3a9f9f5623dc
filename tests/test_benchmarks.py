"""The benchmarks run (they are timed by hand, not here): each part of a learning step that ``ddpg_flops.py`` times
alone runs on the step's shapes, for one agent and a stack, and leaves the agent as it was."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from twolink_edu.algos import ddpg

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "ddpg_flops.py"


def _module():
    spec = importlib.util.spec_from_file_location("ddpg_flops", BENCH)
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
