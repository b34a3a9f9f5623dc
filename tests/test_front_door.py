"""A contributor extends the package through its front door: a learner of their own, declared and checked."""

from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from twolink_edu.algos import registry

OUTSIDE = Path(__file__).parent / "outside"


@pytest.fixture
def declared(tmp_path, monkeypatch):
    """``tinylearner`` as a package of its own would declare it: an entry point in ``twolink_edu.learners``."""
    dist = tmp_path / "site" / "tinylearner-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tinylearner\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[twolink_edu.learners]\nrandom = tinylearner\n")
    paths = [str(OUTSIDE), str(tmp_path / "site")]
    for p in paths:
        monkeypatch.syspath_prepend(p)
    return os.pathsep.join(paths)


def test_a_learner_from_outside_is_trained_stored_rescored_and_evaluated_through_the_cli(
    declared, tmp_path, monkeypatch
):
    from twolink_edu import experiments

    learner = registry.get("random")
    assert registry.name_of(learner) == "random" and "random" in registry.names()
    monkeypatch.setitem(experiments.EXPERIMENTS, "mine", {"random": experiments.Curve(learner, learner.Config(0.5))})
    path = experiments.run("mine", "random", 0, episodes=2, out_dir=tmp_path / "runs", eval_episodes=3)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([declared, os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-m", "twolink_edu", "evaluate", "--run", str(path)],
                          capture_output=True, text=True, env=env, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "mine_random_seed0 (random, seed 0, 2 episodes trained)" in done.stdout
    assert "the same" in done.stdout  # re-scored from its stored weights, as it was stored


def test_a_learner_lacking_part_of_the_surface_is_refused_in_one_line_naming_it(monkeypatch):
    stub = types.ModuleType("stub_learner")

    class Agent:  # no new, no weights: what evaluate --run needs
        def act(self, obs): ...

    class Config:
        def as_dict(self): ...

    stub.Agent, stub.Config, stub.train = Agent, Config, lambda *a, **k: None
    monkeypatch.setitem(sys.modules, "stub_learner", stub)
    with pytest.raises(ValueError, match=r"lacks Config.from_dict, Agent.new, Agent.load, Agent.weights"):
        registry.register("stub", "stub_learner")
    assert "stub" not in registry.LEARNERS
    with pytest.raises(ValueError, match="no learner 'sac': the learners are ddpg, a3c, ppo"):
        registry.get("sac")
