"""DDPG (chapter 05) and parameter noise (chapter 09): each equation, checkpoints, determinism, learning."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

import twolink_edu  # noqa: F401
from twolink_edu.algos import ddpg
from twolink_edu.algos.common import TrainingDiverged
from twolink_edu.evaluation import RandomPolicy, evaluate
from twolink_edu.gradcheck import relative_error
from twolink_edu.noise import AdaptiveParamNoise, GaussianNoise, OUNoise, policy_distance
from twolink_edu.torch_twin import flat_grad, torch_twin

SMALL = dict(hidden_sizes=(16, 16), learning_starts=20, batch_size=8, max_episode_steps=40, dtype="float64")


def agent_with_data(cfg=None, n=64, seed=0):
    env = gym.make("twolink_edu/Reach-v0")
    agent = ddpg.DDPG(7, env.action_space, cfg or ddpg.Config(**SMALL), seed=seed)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(n):
        a = rng.uniform(-1, 1, size=2)
        next_obs, r, terminated, truncated, _ = env.step(a)
        agent.replay.add(obs, a, r, next_obs, terminated or rng.random() < 0.2)  # some terminal transitions
        obs = env.reset()[0] if terminated or truncated else next_obs
    return agent


def test_bellman_target_eq4():
    agent = agent_with_data()
    batch = agent.replay.sample(32, np.random.default_rng(1))
    y = agent.bellman_target(batch)
    for i in range(32):
        a_next = agent.actor_target.forward(batch["next_obs"][i : i + 1])  # bounds are [-1, 1]
        q_next = agent.critic_target.forward(np.concatenate([batch["next_obs"][i : i + 1], a_next], axis=1))[0, 0]
        expected = batch["rew"][i] + 0.9 * (0.0 if batch["terminated"][i] else q_next)
        assert y[i, 0] == pytest.approx(expected, rel=1e-12)
    assert batch["terminated"].any() and not batch["terminated"].all()


def test_critic_and_actor_gradients_match_pytorch():
    agent = agent_with_data()
    batch = agent.replay.sample(16, np.random.default_rng(2))
    y = agent.bellman_target(batch)
    loss, grad_q = agent.critic_gradient(batch, y)
    grad_q = grad_q.copy()
    grad_mu = agent.actor_gradient(batch["obs"])[1].copy()

    critic_t, actor_t = torch_twin(agent.critic), torch_twin(agent.actor.net)
    s, a = torch.from_numpy(batch["obs"]), torch.from_numpy(batch["act"])
    loss_t = ((torch.from_numpy(y) - critic_t(torch.cat([s, a], 1))) ** 2).mean()
    loss_t.backward()
    assert loss == pytest.approx(loss_t.item(), rel=1e-12)
    assert relative_error(grad_q, flat_grad(critic_t)) < 1e-12
    critic_t.zero_grad()
    (-critic_t(torch.cat([s, actor_t(s)], 1)).mean()).backward()  # Eq. 5 as the gradient of -J
    assert relative_error(grad_mu, flat_grad(actor_t)) < 1e-12


def test_learn_step_does_adam_then_soft_updates_eq6():
    agent = agent_with_data()
    target_before = agent.critic_target.theta.copy()
    actor_target_before = agent.actor_target.theta.copy()
    agent.learn()
    tau = agent.cfg.tau
    np.testing.assert_allclose(agent.critic_target.theta, tau * agent.critic.theta + (1 - tau) * target_before)
    np.testing.assert_allclose(agent.actor_target.theta, tau * agent.actor.net.theta + (1 - tau) * actor_target_before)


def test_gaussian_noise_statistics_and_decay():
    noise = GaussianNoise(2.0, 0.1, 0.9)
    x = np.array([noise.sample(2, np.random.default_rng(i)) for i in range(4000)])
    assert x.std() == pytest.approx(2.0, rel=0.05) and abs(x.mean()) < 0.1
    for _ in range(100):
        noise.decay_step()
    assert noise.sigma == 0.1  # floored


def test_ou_noise_is_correlated_mean_reverting_and_resets():
    ou = OUNoise(1, theta=0.15, sigma=0.2, dt=1e-2)
    rng = np.random.default_rng(0)
    x = np.array([ou.sample(1, rng)[0] for _ in range(200_000)])
    stationary_std = 0.2 / np.sqrt(2 * 0.15)  # the OU process's stationary std, sigma / sqrt(2 theta)
    assert x[50_000:].std() == pytest.approx(stationary_std, rel=0.15)
    assert np.corrcoef(x[:-1], x[1:])[0, 1] > 0.99  # consecutive samples nearly equal
    ou.reset()
    assert np.all(ou.x == 0.0)


def test_sigma_adaptation_rule():
    noise = AdaptiveParamNoise(sigma_init=0.1, alpha=1.01)
    noise.adapt(distance=0.05, delta=0.1)
    assert noise.sigma == pytest.approx(0.101)
    noise.adapt(distance=0.2, delta=0.1)
    assert noise.sigma == pytest.approx(0.1)
    noise.adapt(distance=0.1, delta=0.1)  # d <= delta: perturb more
    assert noise.sigma == pytest.approx(0.101)


def test_eq13_distance_of_gaussian_action_noise_is_its_sigma():
    """The delta = sigma argument: Gaussian action noise of std sigma has d(pi, pi~) = sigma."""
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, size=(20_000, 2))
    assert policy_distance(u, u + 0.3 * rng.standard_normal(u.shape)) == pytest.approx(0.3, rel=0.02)


def test_parameter_noise_perturbs_weights_not_layernorm_nor_targets():
    cfg = ddpg.Config(**{**SMALL, "noise": "param", "layer_norm": True})
    agent = agent_with_data(cfg)
    targets_before = agent.actor_target.theta.copy(), agent.critic_target.theta.copy()
    agent.begin_episode()
    mask = agent.actor.net.perturbable
    diff = agent.perturbed.theta - agent.actor.net.theta
    assert np.all(diff[~mask] == 0.0) and np.all(diff[mask] != 0.0)  # LayerNorm gains and biases untouched
    assert np.std(diff[mask]) == pytest.approx(cfg.param_sigma_init, rel=0.1)
    assert np.array_equal(agent.actor_target.theta, targets_before[0])
    assert np.array_equal(agent.critic_target.theta, targets_before[1])
    perturbed_before = agent.perturbed.theta.copy()
    agent.learn()
    assert np.array_equal(agent.perturbed.theta, perturbed_before)  # only the unperturbed actor is trained
    s = agent.replay.obs[:1]
    a = agent.explore(s[0])
    np.testing.assert_allclose(a, np.clip(agent.perturbed.forward(s)[0], -1, 1))  # the perturbed actor acts


def test_parameter_noise_run_records_perturbed_actions_and_adapts_sigma():
    cfg = ddpg.Config(**{**SMALL, "noise": "param", "param_adapt_every": 10, "param_delta": 0.2})
    agent = ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=3)
    sigmas = agent.history["sigma"]
    assert not np.allclose(sigmas, cfg.param_sigma_init)  # it adapted
    ratios = sigmas / cfg.param_sigma_init
    steps_taken = np.round(np.log(ratios) / np.log(1.01))
    np.testing.assert_allclose(ratios, 1.01**steps_taken, rtol=1e-9)  # only ever multiplied or divided by alpha


def test_parameter_noise_waits_for_param_adapt_starts_before_adapting():
    """Baselines adapts sigma only once the replay holds a batch: before ``param_adapt_starts`` steps, no adaptation."""
    cfg = ddpg.Config(**{**SMALL, "noise": "param", "param_adapt_every": 10, "param_adapt_starts": 60})
    agent = ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=3)  # 40 steps an episode
    distance, sigma = agent.history["distance"], agent.history["sigma"]
    assert np.isnan(distance[0]) and sigma[0] == cfg.param_sigma_init  # steps 1-40: none yet
    assert not np.isnan(distance[1]) and sigma[1] != cfg.param_sigma_init  # steps 60, 70, 80
    k = np.log(sigma[1] / cfg.param_sigma_init) / np.log(cfg.param_alpha)
    assert round(k) in (-3, -1, 1, 3) and k == pytest.approx(round(k))  # three adaptations, each up or down by alpha
    early = ddpg.train("twolink_edu/Reach-v0", dataclasses.replace(cfg, param_adapt_starts=0), 0, episodes=1)
    assert not np.isnan(early.history["distance"][0])  # the default adapts from the first steps


def test_resume_gives_the_same_numbers_as_an_uninterrupted_run(tmp_path):
    for noise in ("gaussian", "param", "ou"):
        cfg = ddpg.Config(**{**SMALL, "noise": noise, "checkpoint_every": 2})
        whole = ddpg.train("twolink_edu/Reach-v0", cfg, seed=4, episodes=6)
        path = tmp_path / f"{noise}.npz"
        ddpg.train("twolink_edu/Reach-v0", cfg, seed=4, episodes=3, checkpoint=path)  # "interrupted" after 3
        resumed = ddpg.train("twolink_edu/Reach-v0", cfg, seed=4, episodes=6, checkpoint=path)
        for key in ("return", "length", "success", "steps", "sigma", "critic_loss"):
            np.testing.assert_array_equal(resumed.history[key], whole.history[key], err_msg=f"{noise}: {key}")
        assert np.array_equal(resumed.actor.net.theta, whole.actor.net.theta)


def test_same_seed_same_numbers():
    cfg = ddpg.Config(**SMALL)
    a = ddpg.train("twolink_edu/Reach-v0", cfg, seed=1, episodes=3)
    b = ddpg.train("twolink_edu/Reach-v0", cfg, seed=1, episodes=3)
    c = ddpg.train("twolink_edu/Reach-v0", cfg, seed=2, episodes=3)
    assert np.array_equal(a.history["return"], b.history["return"])
    assert np.array_equal(a.critic.theta, b.critic.theta)
    assert not np.array_equal(a.history["return"], c.history["return"])


def test_total_steps_budget_and_bad_budgets():
    agent = ddpg.train("twolink_edu/Reach-v0", ddpg.Config(**SMALL), seed=0, total_steps=100)
    assert agent.history["steps"][-1] >= 100 and agent.history["steps"][-2] < 100
    with pytest.raises(ValueError, match="exactly one budget"):
        ddpg.train("twolink_edu/Reach-v0", ddpg.Config(**SMALL), episodes=2, total_steps=10)
    with pytest.raises(ValueError, match="budget"):
        ddpg.train("twolink_edu/Reach-v0", ddpg.Config(**SMALL), episodes=0)


def test_bad_configs_are_named():
    with pytest.raises(ValueError, match="gamma"):
        ddpg.Config(gamma=1.5)
    with pytest.raises(ValueError, match="noise"):
        ddpg.Config(noise="pink")
    with pytest.raises(ValueError, match="batch_size"):
        ddpg.Config(batch_size=0)
    with pytest.raises(ValueError, match="lr_actor"):
        ddpg.Config(lr_actor=float("nan"))


def test_checkpoint_errors(tmp_path):
    cfg = ddpg.Config(**SMALL)
    path = tmp_path / "run.npz"
    ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=1, checkpoint=path)
    with pytest.raises(ValueError, match="another seed or config"):
        ddpg.train("twolink_edu/Reach-v0", cfg, seed=1, episodes=2, checkpoint=path)
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="cannot be read as a twolink-edu checkpoint.*left as it is"):
        ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=2, checkpoint=path)
    assert path.read_bytes() == b"not a checkpoint"  # left as it was


class NaNRewardEnv(gym.Env):
    """A Box env whose reward turns NaN after 30 steps: training must stop with a clear error."""

    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    action_space = gym.spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(3, dtype=np.float32), (np.nan if self.t > 30 else 0.0), False, self.t >= 40, {}


def test_divergence_is_reported_with_episode_and_step():
    with pytest.raises(TrainingDiverged, match=r"episode 0, step \d+"):
        ddpg.train(NaNRewardEnv, ddpg.Config(**SMALL), seed=0, episodes=2)


def test_other_box_envs_and_action_bounds():
    agent = ddpg.train("Pendulum-v1", ddpg.Config(**SMALL), seed=0, episodes=2)
    a = agent.act(np.zeros(3))
    assert a.shape == (1,) and -2.0 <= a[0] <= 2.0
    with pytest.raises(ValueError, match="Box action space"):
        ddpg.train("CartPole-v1", ddpg.Config(**SMALL), seed=0, episodes=1)


def test_ddpg_learns_to_reach_on_a_small_budget():
    """Learning test: 30 episodes of DDPG with the paper's Fig. 6 defaults beat random actions by far.

    Training amplifies rounding chaotically, so another CPU is another run.  Measured with this budget, seeds 0-11
    under four floating-point settings (this machine's OpenBLAS Haswell kernel and NumPy's AVX-512 loops; NumPy
    without AVX-512, ``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR"``; ``OPENBLAS_CORETYPE=SkylakeX``;
    OpenBLAS Nehalem with NumPy's SSE4.2 baseline) and seeds 12-23 under the first and the last: the mean return
    over the 20 evaluation episodes beat random's (-218.2) by 118.1 to 259.3 in the 72 runs (median 209.8, every
    other run at least 167.8; seed 0: 208.0 to 245.7).  The bound of 90 is 28 below the worst run; with learning
    rates of 1e-12 (nothing learned) the gain is 1.8-4.7.  The success rate is not tested: after 30 episodes it was
    0 in 33 of the 72 runs (at most 0.55), and the old bound of 0.15 failed for seed 0 under the last setting.
    """
    agent = ddpg.train("twolink_edu/Reach-v0", ddpg.Config(), seed=0, episodes=30)
    env = gym.make("twolink_edu/Reach-v0")
    learned = evaluate(agent.act, env, episodes=20)
    random = evaluate(RandomPolicy(env.action_space, seed=0), env, episodes=20)
    assert random.success_rate == 0.0
    assert learned.mean_return > random.mean_return + 90, learned.mean_return - random.mean_return


def test_the_pytorch_port_gives_the_same_numbers():
    """Appendix A1: the same weights and batches give the same DDPG updates in NumPy and in PyTorch."""
    from twolink_edu.torch_ddpg import TorchDDPG
    from twolink_edu.torch_twin import flat_params

    for cfg in (ddpg.Config(**SMALL), ddpg.Config.fig7(**{**SMALL, "batch_size": 8})):
        agent = agent_with_data(cfg)
        port = TorchDDPG(agent)
        rng = np.random.default_rng(7)
        for _ in range(5):
            batch = agent.replay.sample(8, rng)
            assert agent.learn(batch) == pytest.approx(port.learn(batch), rel=1e-10)
        for ours, theirs in (
            (agent.actor.net, port.actor),
            (agent.critic, port.critic),
            (agent.actor_target, port.actor_target),
            (agent.critic_target, port.critic_target),
        ):
            assert relative_error(ours.theta, flat_params(theirs)) < 1e-10


class RandomLengthEpisodes(gym.Env):
    """A tiny Box env whose episodes last 3 to 12 steps (drawn at reset): seeds finish at different times."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (3,))
    action_space = gym.spaces.Box(-2.0, 2.0, (1,))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.left = int(self.np_random.integers(3, 13))
        return self.np_random.uniform(-1, 1, 3).astype(np.float32), {}

    def step(self, action):
        self.left -= 1
        obs = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return obs, float(-np.sum(obs**2) - 0.1 * float(action[0]) ** 2), self.left == 0, False, {}


@pytest.mark.parametrize("noise", ["gaussian", "param", "ou"])
def test_a_stack_of_seeds_gives_each_seed_its_own_numbers(noise):
    """K = 3 agents trained as one stack (batched matrix products, one vector env) equal three separate runs."""
    cfg = ddpg.Config(**{**SMALL, "noise": noise, "layer_norm": True, "param_adapt_every": 7})
    stack = ddpg.train_seeds("twolink_edu/Reach-v0", cfg, seeds=[3, 0, 5], episodes=5)
    for agent, seed in zip(stack, [3, 0, 5], strict=True):
        alone = ddpg.train("twolink_edu/Reach-v0", cfg, seed=seed, episodes=5)
        assert agent.seeds == [seed] and not agent.stacked and agent.learn_steps == alone.learn_steps
        for key in ("return", "length", "success", "steps", "sigma", "distance", "critic_loss"):
            np.testing.assert_allclose(agent.history[key], alone.history[key], rtol=1e-9, err_msg=key)
        np.testing.assert_allclose(agent.actor.net.theta, alone.actor.net.theta, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(agent.act(np.zeros(7)), alone.act(np.zeros(7)), rtol=1e-9)


def test_seeds_that_finish_at_different_times_leave_the_stack_with_their_own_numbers():
    cfg = ddpg.Config(**{**SMALL, "learning_starts": 5})
    seeds = [0, 1, 2, 3]
    stack = ddpg.train_seeds(RandomLengthEpisodes, cfg, seeds=seeds, episodes=6)
    steps = [agent.history["steps"][-1] for agent in stack]
    assert len(set(steps)) > 1  # they did leave at different times
    for agent, seed in zip(stack, seeds, strict=True):
        alone = ddpg.train(RandomLengthEpisodes, cfg, seed=seed, episodes=6)
        np.testing.assert_allclose(agent.history["return"], alone.history["return"], rtol=1e-9)
        np.testing.assert_allclose(agent.critic.theta, alone.critic.theta, rtol=1e-9, atol=1e-12)
    with pytest.raises(ValueError, match="distinct"):
        ddpg.train_seeds(RandomLengthEpisodes, cfg, seeds=[1, 1], episodes=1)
    with pytest.raises(ValueError, match="factory"):
        ddpg.train_seeds(RandomLengthEpisodes(), cfg, seeds=[0, 1], episodes=1)


def test_a_new_kind_of_exploration_is_one_class_and_one_registry_line(monkeypatch):
    """Uniform action noise, added as a user would: a subclass of ``Exploration`` and a line in ``EXPLORATION``."""
    from twolink_edu.noise import EXPLORATION, Exploration

    class UniformExploration(Exploration):
        additive = True

        def sample(self, k, rng):
            return rng.uniform(-self.schedule.sigma, self.schedule.sigma, self.act_dim)

        def sigmas(self):
            return [self.schedule.sigma] * self.agents

    monkeypatch.setitem(EXPLORATION, "uniform", UniformExploration)
    cfg = ddpg.Config(noise="uniform", sigma_start=0.5, sigma_end=0.5, learning_starts=32, batch_size=16)
    agent = ddpg.train("twolink_edu/Reach-v0", cfg, seed=0, episodes=2)
    assert agent.sigma == 0.5 and len(agent.history) == 2
    obs = np.zeros(agent.obs_dim)
    spread = agent.explore(obs) - agent.act(obs)
    assert np.all(np.abs(spread) <= 0.5 * agent.bounds.half + 1e-12) and np.any(spread != 0)


def _arrays(obj, seen=None, depth=0):
    """Every NumPy array reachable from ``obj`` through attributes, lists, tuples and dicts."""
    seen = set() if seen is None else seen
    if id(obj) in seen or depth > 6 or isinstance(obj, (str, bytes, int, float, type, np.random.Generator)):
        return []
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return [obj]
    if isinstance(obj, dict):
        items = list(obj.values())
    elif isinstance(obj, (list, tuple)):
        items = list(obj)
    elif hasattr(obj, "__dict__"):
        items = list(vars(obj).values())
    else:
        return []
    return [a for item in items for a in _arrays(item, seen, depth + 1)]


@pytest.mark.parametrize("noise", ["gaussian", "ou", "param"])
def test_an_agent_selected_from_a_stack_shares_no_array_with_the_stack(noise):
    """``select(k)`` copies the agent out: what it learns or draws from now on changes nothing of the others (the
    action bounds, read-only constants, are the only arrays they share)."""
    cfg = ddpg.Config(noise=noise, learning_starts=16, batch_size=8, hidden_sizes=(8,))
    stack = ddpg.DDPG(4, gym.spaces.Box(-1.0, 1.0, (2,)), cfg, seed=[0, 1, 2])
    one = stack.select(1)
    ours, theirs = _arrays(one), _arrays(stack)
    assert ours and theirs
    shared = [(a.shape, b.shape) for a in ours for b in theirs if a.flags.writeable and np.shares_memory(a, b)]
    assert not shared, shared


@pytest.mark.parametrize("noise", ["gaussian", "param"])
def test_the_textbook_loop_gives_the_numbers_train_gives(noise):
    """The loop chapter 05 prints is the loop that trains: same history (but the wall time) and same weights, with
    one BLAS thread (as ``train`` pins it; more threads may sum a matrix product in another order)."""
    from twolink_edu.algos.loop import single_blas_thread

    cfg = ddpg.Config(noise=noise, learning_starts=50, batch_size=16, hidden_sizes=(64, 64), param_adapt_every=20,
                      param_adapt_starts=60, max_episode_steps=120)  # fmt: skip
    with single_blas_thread():
        book = ddpg.textbook_train("twolink_edu/Reach-v0", cfg, seed=3, episodes=3)
    trained = ddpg.train("twolink_edu/Reach-v0", cfg, seed=3, episodes=3)
    for key in trained.history.keys():
        if key != "wall_time":
            np.testing.assert_array_equal(book.history[key], trained.history[key], err_msg=key)
    for name, theta in trained.weights().items():
        np.testing.assert_array_equal(book.weights()[name], theta, err_msg=name)
