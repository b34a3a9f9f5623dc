"""A3C and PPO/DPPO (chapters 06-07): returns and advantages, the losses against PyTorch, real processes, learning."""

import multiprocessing as mp
import os

import gymnasium as gym
import numpy as np
import pytest
import torch

import twolink_edu  # noqa: F401
from twolink_edu.algos import a3c, ppo
from twolink_edu.algos.onpolicy import ActorCritic, gae, n_step_returns, policy_loss_grad, value_loss_grad
from twolink_edu.algos.parallel import WorkerFailed
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.evaluation import RandomPolicy, evaluate
from twolink_edu.gradcheck import relative_error
from twolink_edu.torch_twin import flat_grad, torch_twin

TINY = dict(hidden_sizes=(16,), dtype="float64")


def test_n_step_returns_eq7_with_termination_and_truncation():
    g = 0.9
    rew = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    terminated = np.array([False, True, False, False, False])
    done = np.array([False, True, False, True, False])  # step 3 is a truncation
    v_next = np.array([10.0, 20.0, 30.0, 40.0, 50.0])  # V(s_{t+1})
    R = n_step_returns(rew, terminated, done, v_next, g)
    assert R[4] == pytest.approx(5 + g * 50)  # bootstrap from the state after the segment
    assert R[3] == pytest.approx(4 + g * 40)  # truncated: bootstrap from V(s_4)
    assert R[2] == pytest.approx(3 + g * R[3])
    assert R[1] == pytest.approx(2.0)  # terminated: nothing follows
    assert R[0] == pytest.approx(1 + g * 2)


def test_gae_limits():
    rng = np.random.default_rng(0)
    rew, v, v_next = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    terminated = np.array([False, False, True, False, False, False])
    done = np.array([False, False, True, False, True, False])
    v_next_consistent = np.append(v[1:], v_next[-1])  # V(s_{t+1}) = V of the next row, within an episode
    v_next_consistent[done] = v_next[done]
    A1 = gae(rew, terminated, done, v, v_next_consistent, 0.9, 1.0)
    np.testing.assert_allclose(A1, n_step_returns(rew, terminated, done, v_next_consistent, 0.9) - v)
    A0 = gae(rew, terminated, done, v, v_next, 0.9, 0.0)
    np.testing.assert_allclose(A0, rew + 0.9 * (1 - terminated) * v_next - v)  # the TD error


def test_clipped_surrogate_and_its_gradient_match_pytorch():
    rng = np.random.default_rng(1)
    logp_old = rng.normal(size=200)
    logp = logp_old + rng.normal(0, 0.3, size=200)  # ratios on both sides of the clip range
    A = rng.normal(size=200)
    loss, grad = ppo.clipped_surrogate(logp, logp_old, A, 0.2)
    logp_t = torch.tensor(logp, requires_grad=True)
    r = torch.exp(logp_t - torch.from_numpy(logp_old))
    At = torch.from_numpy(A)
    loss_t = -torch.min(r * At, torch.clamp(r, 0.8, 1.2) * At).mean()
    loss_t.backward()
    assert loss == pytest.approx(loss_t.item(), rel=1e-12)
    np.testing.assert_allclose(grad, logp_t.grad.numpy(), rtol=1e-10, atol=1e-15)
    ratio = np.exp(logp - logp_old)
    assert np.all(grad[(A > 0) & (ratio > 1.2)] == 0) and np.all(grad[(A < 0) & (ratio < 0.8)] == 0)


def test_a3c_policy_and_value_gradients_match_pytorch():
    env = ReachEnv()
    ac = ActorCritic(7, env.action_space, (32, 32), np.random.default_rng(0), np.float64)
    rng = np.random.default_rng(1)
    obs, act, A, R = rng.normal(size=(10, 7)), rng.normal(size=(10, 2)), rng.normal(size=10), rng.normal(size=10)
    beta = 0.01
    g_pi = policy_loss_grad(ac, obs, act, -A / 10, beta)  # Eqs. 8-9
    loss_v, g_v = value_loss_grad(ac, obs, R)  # Eq. 10

    pi_t, v_t = torch_twin(ac.pi), torch_twin(ac.value)
    s = torch.from_numpy(obs)
    z = pi_t(s)
    mu = torch.tanh(z[:, :2])
    std = torch.nn.functional.softplus(z[:, 2:]) + ac.policy.min_std
    dist = torch.distributions.Normal(mu, std)
    (
        -(dist.log_prob(torch.from_numpy(act)).sum(-1) * torch.from_numpy(A)).mean()
        - beta * dist.entropy().sum(-1).mean()
    ).backward()
    assert relative_error(g_pi, flat_grad(pi_t)) < 1e-10
    loss_t = ((torch.from_numpy(R) - v_t(s)[:, 0]) ** 2).mean()
    loss_t.backward()
    assert loss_v == pytest.approx(loss_t.item(), rel=1e-12)
    assert relative_error(g_v, flat_grad(v_t)) < 1e-10


def test_a3c_workers_are_separate_processes_that_all_update_and_then_exit():
    agent = a3c.train("twolink_edu/Reach-v0", a3c.Config(**TINY, workers=2), seed=0, episodes=6)
    pids = {s["pid"] for s in agent.worker_stats}
    assert len(agent.worker_stats) == 2 and len(pids) == 2 and os.getpid() not in pids
    assert all(s["updates"] > 0 for s in agent.worker_stats)
    assert set(agent.history["worker"]) <= {0.0, 1.0}
    assert mp.active_children() == []


def test_dppo_workers_are_separate_processes_and_match_single_process_ppo():
    cfg = ppo.Config(**TINY, workers=2, rollout_steps=64, epochs=2)
    parallel = ppo.train("twolink_edu/Reach-v0", cfg, seed=0, total_steps=256)
    single = ppo.train(
        "twolink_edu/Reach-v0",
        ppo.Config(**TINY, workers=2, rollout_steps=64, epochs=2, parallel=False),
        seed=0,
        total_steps=256,
    )
    pids = {s["pid"] for s in parallel.worker_stats}
    assert len(pids) == 2 and os.getpid() not in pids and all(s["rollouts"] > 0 for s in parallel.worker_stats)
    np.testing.assert_array_equal(parallel.ac.pi.theta, single.ac.pi.theta)  # synchronous: the same numbers
    assert mp.active_children() == []


def test_single_process_modes_are_deterministic_by_seed():
    for module, cfg in (
        (a3c, a3c.Config(**TINY, workers=2, parallel=False)),
        (ppo, ppo.Config(**TINY, workers=2, parallel=False, rollout_steps=64)),
    ):
        a = module.train("twolink_edu/Reach-v0", cfg, seed=3, episodes=3)
        assert len(a.history) == 3  # the budget is exact
        b = module.train("twolink_edu/Reach-v0", cfg, seed=3, episodes=3)
        c = module.train("twolink_edu/Reach-v0", cfg, seed=4, episodes=3)
        assert np.array_equal(a.history["return"], b.history["return"]) and np.array_equal(a.ac.pi.theta, b.ac.pi.theta)
        assert not np.array_equal(a.ac.pi.theta, c.ac.pi.theta)


class BrokenEnv(ReachEnv):
    """Fails on its 20th step: a worker must report it, and no process may be left behind."""

    def step(self, action):
        self.count = getattr(self, "count", 0) + 1
        if self.count >= 20:
            raise RuntimeError("the arm fell off")
        return super().step(action)


@pytest.mark.parametrize("module", [a3c, ppo])
def test_a_failing_worker_is_named_and_nothing_is_left_running(module):
    with pytest.raises(WorkerFailed, match=r"worker \d failed(.|\n)*the arm fell off"):
        module.train(BrokenEnv, module.Config(**TINY, workers=2), seed=0, episodes=50)
    assert mp.active_children() == []


def test_bad_input():
    with pytest.raises(ValueError, match="env id or a picklable factory"):
        a3c.train(ReachEnv(), a3c.Config(**TINY), episodes=1)
    with pytest.raises(ValueError, match="n_steps"):
        a3c.Config(n_steps=0)
    with pytest.raises(ValueError, match="clip_eps"):
        ppo.Config(clip_eps=0.0)
    with pytest.raises(ValueError, match="optimizer"):
        a3c.Config(optimizer="lbfgs")
    with pytest.raises(ValueError, match="Box action space"):
        ppo.train("CartPole-v1", ppo.Config(**TINY, parallel=False), episodes=1)


def evaluate_against_random(agent, episodes=20):
    env = gym.make("twolink_edu/Reach-v0")
    return evaluate(agent.act, env, episodes=episodes), evaluate(
        RandomPolicy(env.action_space, seed=0), env, episodes=episodes
    )


# How the learning tests below were measured: each seed 0-11 with the test's budget, under four floating-point
# settings, since training amplifies rounding chaotically and another CPU is another run: this machine's (OpenBLAS's
# Haswell kernel, NumPy's AVX-512 loops), NumPy without AVX-512 (NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL
# AVX512_SPR"), OPENBLAS_CORETYPE=SkylakeX, and OpenBLAS's Nehalem kernel with NumPy's SSE4.2 baseline (as
# OTHER_MACHINE in test_committed_runs.py).  A "gain" is the mean return over the 20 evaluation episodes minus the
# random policy's (-218.2 under every setting); with learning rates of 1e-12 (nothing learned) the gain is 2.3-2.6.


@pytest.mark.slow(seconds=25)
def test_a3c_learns_on_a_small_budget():
    """Learning test: 100 episodes of single-process A3C (2 workers); the median of seeds 0-2 beats random clearly.

    One seed is a coin toss here: the gains of single seeds spread from 42.2 to 215.3 (median 120.8) over the 48
    runs measured, and seed 0 alone gave 97.3 under this machine's setting (below the old single-seed bound of 100),
    134.4 to 141.1 under the others.  The median of three seeds is steadier: over every 3 of the 12 seeds under every
    setting it was at least 80.8 (seeds 0-2: 88.1 to 141.1), 30.8 above the bound of 50.
    """
    env = gym.make("twolink_edu/Reach-v0")
    random = evaluate(RandomPolicy(env.action_space, seed=0), env, episodes=20)
    gains = []
    for seed in (0, 1, 2):
        agent = a3c.train("twolink_edu/Reach-v0", a3c.Config(workers=2, parallel=False), seed=seed, episodes=100)
        gains.append(evaluate(agent.act, env, episodes=20).mean_return - random.mean_return)
    assert np.median(gains) > 50, gains


@pytest.mark.slow(seconds=25)
def test_ppo_learns_on_a_small_budget():
    """Learning test: about 60 episodes of single-process PPO (2 workers) beat random actions clearly.

    One seed suffices: the gains of single seeds spread from 157.0 to 239.8 (median 187.3) over the 48 runs
    measured (seed 0: 170.7 to 200.1), so the bound of 100 is 57 below the worst.
    """
    agent = ppo.train("twolink_edu/Reach-v0", ppo.Config(workers=2, parallel=False), seed=0, episodes=60)
    learned, random = evaluate_against_random(agent)
    assert learned.mean_return > random.mean_return + 100, learned.mean_return - random.mean_return


CTRL_C_SCRIPT = """
import sys
import twolink_edu
from twolink_edu.algos import a3c
from twolink_edu.algos.parallel import WorkerPool

enter = WorkerPool.__enter__

def announce(self):
    pool = enter(self)
    print("PIDS", *[p.pid for p in self.processes], flush=True)
    return pool

WorkerPool.__enter__ = announce
if __name__ == "__main__":
    a3c.train("twolink_edu/Reach-v0", a3c.Config(hidden_sizes=(16,), workers=2), seed=0, episodes=10**6)
"""


def test_ctrl_c_stops_every_worker(tmp_path):
    """Ctrl-C in the learner: the run stops with KeyboardInterrupt and no worker process survives it."""
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "run.py"
    script.write_text(CTRL_C_SCRIPT)
    proc = subprocess.Popen(
        [sys.executable, str(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # as a terminal's foreground job has it
    )
    line = proc.stdout.readline()
    assert line.startswith("PIDS"), proc.stderr.read()
    pids = [int(p) for p in line.split()[1:]]
    time.sleep(3.0)  # let the workers get going
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert "KeyboardInterrupt" in err
    time.sleep(0.5)
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.parametrize("parallel", [False, True])
def test_a_stack_of_seeds_gives_each_seed_its_own_ppo_run(parallel):
    """K = 3 seeds of PPO / DPPO as one stack (every worker collects for all three) equal three separate runs."""
    cfg = ppo.Config(workers=2, parallel=parallel, rollout_steps=48, hidden_sizes=(16, 16), max_episode_steps=40)
    stack = ppo.train_seeds("twolink_edu/Reach-v0", cfg, seeds=[4, 0, 2], episodes=7)
    for agent, seed in zip(stack, [4, 0, 2], strict=True):
        alone = ppo.train("twolink_edu/Reach-v0", cfg, seed=seed, episodes=7)
        for key in ("return", "length", "success", "steps", "worker"):
            np.testing.assert_allclose(agent.history[key], alone.history[key], rtol=1e-9, err_msg=key)
        np.testing.assert_allclose(agent.ac.pi.theta, alone.ac.pi.theta, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(agent.act(np.zeros(7)), alone.act(np.zeros(7)), rtol=1e-6, atol=1e-9)
    with pytest.raises(ValueError, match="distinct"):
        ppo.train_seeds("twolink_edu/Reach-v0", cfg, seeds=[1, 1], episodes=1)


@pytest.mark.parametrize("learner", [a3c, ppo], ids=["a3c", "ppo"])
def test_an_interrupted_run_goes_on_from_its_checkpoint(learner, tmp_path):
    """The parameters, optimiser statistics, history and the workers' episodes in progress are kept."""
    extra = {"n_steps": 5} if learner is a3c else {"rollout_steps": 64, "epochs": 2}
    cfg = learner.Config(**TINY, **extra, workers=2, parallel=False, checkpoint_every=2, max_episode_steps=40)
    path = tmp_path / "run.npz"
    first = learner.train("twolink_edu/Reach-v0", cfg, seed=3, episodes=4, checkpoint=path)
    copy = tmp_path / "copy.npz"
    copy.write_bytes(path.read_bytes())
    resumed = learner.train("twolink_edu/Reach-v0", cfg, seed=3, episodes=9, checkpoint=path)
    assert len(resumed.history) == 9
    np.testing.assert_array_equal(resumed.history["return"][:4], first.history["return"])
    assert np.all(np.diff(resumed.history["steps"]) >= 0)  # the step count goes on from the checkpoint's
    again = learner.train("twolink_edu/Reach-v0", cfg, seed=3, episodes=9, checkpoint=copy)
    np.testing.assert_array_equal(again.history["return"], resumed.history["return"])  # resuming is repeatable
    np.testing.assert_array_equal(again.ac.pi.theta, resumed.ac.pi.theta)
    with pytest.raises(ValueError, match="another seed or config"):
        learner.train("twolink_edu/Reach-v0", cfg, seed=4, episodes=9, checkpoint=path)


@pytest.mark.parametrize("learner", [a3c, ppo], ids=["a3c", "ppo"])
def test_a_trained_agent_keeps_and_restores_its_state(learner):
    cfg = learner.Config(**TINY, workers=1, parallel=False, max_episode_steps=20)
    agent = learner.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=2)
    fresh = learner.Agent.new("twolink_edu/Reach-v0", cfg, seed=1)
    fresh.load_state(*agent.state())
    obs = np.random.default_rng(0).uniform(-1, 1, size=(5, 7))
    np.testing.assert_array_equal(fresh.act(obs), agent.act(obs))
    np.testing.assert_array_equal(fresh.history["return"], agent.history["return"])
    with pytest.raises(ValueError, match="'policy' of shape"):
        fresh.set_weights({"policy": np.zeros(3), "value": agent.ac.value.theta})


@pytest.mark.parametrize(
    "learner,cfg",
    [(ppo, dict(workers=2, parallel=False, rollout_steps=64, epochs=2)), (a3c, dict(workers=2, parallel=False))],
    ids=["ppo", "a3c"],
)
def test_the_textbook_loop_gives_the_numbers_train_gives(learner, cfg):
    """The loop chapters 06 and 07 print is the loop that trains (``parallel=False``): same history but the wall time,
    same weights (with one BLAS thread, as ``train`` pins it)."""
    from twolink_edu.algos.loop import single_blas_thread

    cfg = learner.Config(**TINY, **cfg)
    with single_blas_thread():
        book = learner.textbook_train("twolink_edu/Reach-v0", cfg, seed=5, episodes=3)
    trained = learner.train("twolink_edu/Reach-v0", cfg, seed=5, episodes=3)
    assert len(book.history) == len(trained.history) == 3
    for key in trained.history.keys():
        if key != "wall_time":
            np.testing.assert_array_equal(book.history[key], trained.history[key], err_msg=key)
    for name, theta in trained.weights().items():
        np.testing.assert_array_equal(book.weights()[name], theta, err_msg=name)


class _CountedSteps(gym.Wrapper):
    """The reaching arm cut at 40 steps, writing the env steps done over every copy (``ENDS``) where one ends."""

    done = 0  # env steps over every copy, in the order they are taken
    ENDS: list[int] = []

    def step(self, action):
        out = super().step(action)
        _CountedSteps.done += 1
        if out[2] or out[3]:
            _CountedSteps.ENDS.append(_CountedSteps.done)
        return out


def _counted_reach() -> gym.Env:
    return _CountedSteps(gym.wrappers.TimeLimit(ReachEnv(), max_episode_steps=40))


@pytest.mark.parametrize("loop", ["train", "textbook_train"])
def test_ppo_records_each_episode_at_the_env_step_where_it_ended(loop):
    """Workers in turn take their rollouts in worker order, so a counter over every env is the true step index:
    an episode's ``steps`` is where it ended, also when it spans rollouts or several end in one (rollouts of 64 steps,
    episodes of 40)."""
    _CountedSteps.done, _CountedSteps.ENDS = 0, []
    cfg = ppo.Config(**TINY, workers=2, parallel=False, rollout_steps=64, epochs=1, max_episode_steps=1000)
    run = ppo.train if loop == "train" else lambda *a, **k: ppo.textbook_train(*a[:2], **k)
    h = run(_counted_reach, cfg, seed=0, episodes=8).history
    assert h["steps"].tolist() == _CountedSteps.ENDS[: len(h)]
    assert len(set(np.diff(h["steps"]))) > 1  # not every episode one rollout apart: the case the old rule got wrong


def test_the_stored_runs_correction_rebuilds_the_true_steps_from_the_lengths(tmp_path):
    """:func:`~twolink_edu.book.ppo_steps.true_steps` gives the steps a run records from its lengths and workers; a
    run with the old rule's steps is corrected once (with a note in its JSON), one with other steps is refused."""
    import json

    from twolink_edu.book import ppo_steps
    from twolink_edu.runs import write

    cfg = ppo.Config(**TINY, workers=2, parallel=False, rollout_steps=64, epochs=1, max_episode_steps=40)
    h = ppo.train("twolink_edu/Reach-v0", cfg, seed=1, episodes=7).history
    args = (h["length"], h["worker"], cfg.rollout_steps, cfg.n_workers)
    np.testing.assert_array_equal(ppo_steps.true_steps(*args), h["steps"])
    meta = {"schema": "twolink-edu/run/1", "figure": "fig6", "curve": "DPPO", "learner": "ppo", "seed": 1,
            "episodes": 7, "config": cfg.as_dict(), "evaluation": {"success_rate": 0, "mean_return": 0}}  # fmt: skip

    def stored(folder, steps):
        path = write(folder, "fig6_dppo_seed1", meta, h, {})
        np.savez(path.with_suffix(".npz"), **{k: h[k] for k in h.keys()} | {"steps": steps})
        return path

    path = stored(tmp_path, ppo_steps.old_steps(*args))  # as the committed runs recorded them
    assert ppo_steps.main(["--results", str(tmp_path)]) == 0
    with np.load(path.with_suffix(".npz")) as data:
        np.testing.assert_array_equal(data["steps"], h["steps"])
        np.testing.assert_array_equal(data["length"], h["length"])
    assert [c["by"] for c in json.loads(path.read_text())["corrections"]] == ["python -m twolink_edu.book.ppo_steps"]
    assert ppo_steps.correct(path) == "already correct"
    stored(tmp_path / "other", h["steps"] + 1)
    assert ppo_steps.main(["--results", str(tmp_path / "other")]) == 2
