"""A contributor extends the package through its front door: a learner of their own, declared and checked."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from twolink_edu.algos import registry

OUTSIDE = Path(__file__).parent / "outside"
AGREES = re.compile(r"-> (the same|within rounding on another CPU)")
"""What a re-score says when it agrees with the stored evaluation: bit for bit where the platform fingerprint matches
(a test process may see other BLAS or SIMD settings than the command it starts), within rounding elsewhere."""


@pytest.fixture
def declared(tmp_path, monkeypatch):
    """``tinylearner`` as a package of its own would declare it: an entry point in ``twolink_edu.learners``."""
    dist = tmp_path / "site" / "tinylearner-0.1.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: tinylearner\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[twolink_edu.learners]\nrandom = tinylearner\n"
        "[twolink_edu.exploration]\nuniform = tinyplugins:UniformExploration\n"
        "[twolink_edu.envs]\noutside/LongArm-v0 = tinyplugins:LONG\n"
    )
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
    assert AGREES.search(done.stdout), done.stdout  # re-scored from its stored weights, as it was stored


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


def _cli(declared: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([declared, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "twolink_edu", *args], capture_output=True, text=True, env=env,
                          timeout=300)  # fmt: skip


def test_an_outside_exploration_kind_and_arm_are_named_by_a_run_and_found_by_the_cli(declared, tmp_path, monkeypatch):
    """A DDPG run with uniform noise on a longer-armed arm, both declared by another package: the run records them by
    name, and the command line, in a process of its own, re-scores it and evaluates the IK controller on that arm."""
    import gymnasium as gym

    from twolink_edu import experiments
    from twolink_edu.algos import ddpg
    from twolink_edu.envs import register_envs

    register_envs()  # as ``import twolink_edu`` does in a process where the package was installed with them
    assert gym.make("outside/LongArm-v0").unwrapped.task.l2 == 150.0
    cfg = ddpg.Config(noise="uniform", hidden_sizes=(16,), learning_starts=50, max_episode_steps=40)
    curve = experiments.Curve(ddpg, cfg, env="outside/LongArm-v0")
    monkeypatch.setitem(experiments.EXPERIMENTS, "long", {"uniform": curve})
    path = experiments.run("long", "uniform", 0, episodes=2, out_dir=tmp_path / "runs", eval_episodes=3)
    done = _cli(declared, "evaluate", "--run", str(path))
    assert done.returncode == 0 and AGREES.search(done.stdout), done.stderr
    done = _cli(declared, "evaluate", "--env", "outside/LongArm-v0", "--episodes", "30")
    assert done.returncode == 0, done.stderr  # targets in the arm's inner hole: aimed at the nearest reachable point
    assert "success" in done.stdout


def test_an_arm_variant_and_an_exploration_kind_are_refused_in_one_line_when_wrong():
    from twolink_edu.envs import TaskVariant, register_variant
    from twolink_edu.noise import exploration_kind, register_exploration

    with pytest.raises(ValueError, match="changes fields of ReachTask"):
        TaskVariant.of(forearm=150.0)
    with pytest.raises(ValueError, match="the form 'namespace/Name-v0'"):
        register_variant("LongArm", TaskVariant.of(l2=150.0))
    with pytest.raises(ValueError, match="registered already"):
        register_variant("twolink_edu/Reach-v0", TaskVariant.of(l2=150.0))
    with pytest.raises(ValueError, match="subclass of twolink_edu.noise.Exploration"):
        register_exploration("pink", object)
    with pytest.raises(ValueError, match="Config.noise must be one of"):
        exploration_kind("pink")


def test_the_target_box_comes_from_the_workspace_and_ik_aims_at_the_nearest_reachable_point():
    from twolink_edu.control import IKController
    from twolink_edu.kinematics import forward_kinematics, nearest_reachable
    from twolink_edu.task import ReachTask

    assert ReachTask().target_box == 100.0 and ReachTask(l1=100.0, l2=150.0).target_box == 125.0
    assert ReachTask(target_range=80.0).target_box == 80.0
    p = np.array([[3.0, -4.0], [0.0, 0.0], [300.0, 0.0], [60.0, 80.0]])
    np.testing.assert_allclose(nearest_reachable(p, 100.0, 150.0), [[30, -40], [50, 0], [250, 0], [60, 80]])
    task = ReachTask(l1=100.0, l2=150.0)
    controller = IKController(task)
    obs = task.observe(*forward_kinematics(np.array([0.3, 0.4]), 100.0, 150.0), np.array([3.0, -4.0]), False,
                       None)  # fmt: skip
    tip = forward_kinematics(controller.target_angles(obs), 100.0, 150.0)[1]
    np.testing.assert_allclose(tip, [30.0, -40.0], atol=1e-6)  # the target in the hole: its nearest reachable point
