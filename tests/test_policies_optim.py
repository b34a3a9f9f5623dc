"""Policy heads and optimisers (chapter 04) against finite differences and PyTorch."""

import multiprocessing as mp

import numpy as np
import pytest
import torch

from twolink_edu.gradcheck import numerical_gradient, relative_error
from twolink_edu.nn import MLP
from twolink_edu.optim import SGD, Adam, RMSProp
from twolink_edu.policies import (
    ActionBounds,
    DeterministicActor,
    GaussianPolicy,
    gaussian_entropy,
    gaussian_entropy_grad,
    gaussian_kl,
    gaussian_log_prob,
    gaussian_log_prob_grad,
)
from twolink_edu.torch_twin import flat_grad, torch_twin

BOUNDS = ActionBounds(np.array([-1.0, -2.0]), np.array([1.0, 3.0]))  # not symmetric: tests the affine map


def test_gaussian_log_prob_and_entropy_match_torch():
    rng = np.random.default_rng(0)
    a, mu = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    std = rng.uniform(0.2, 2.0, size=(5, 3))
    mu_t, std_t = torch.tensor(mu, requires_grad=True), torch.tensor(std, requires_grad=True)
    dist = torch.distributions.Normal(mu_t, std_t)
    logp_t = dist.log_prob(torch.from_numpy(a)).sum(-1)
    np.testing.assert_allclose(gaussian_log_prob(a, mu, std), logp_t.detach().numpy(), rtol=1e-12)
    logp_t.sum().backward()
    d_mu, d_std = gaussian_log_prob_grad(a, mu, std)
    np.testing.assert_allclose(d_mu, mu_t.grad.numpy(), rtol=1e-12)
    np.testing.assert_allclose(d_std, std_t.grad.numpy(), rtol=1e-12)
    std_t.grad = None
    ent_t = dist.entropy().sum(-1)
    np.testing.assert_allclose(gaussian_entropy(std), ent_t.detach().numpy(), rtol=1e-12)
    ent_t.sum().backward()
    np.testing.assert_allclose(gaussian_entropy_grad(std), std_t.grad.numpy(), rtol=1e-12)


def policy_loss(policy, s, a, advantage, beta):
    """The actor loss of Eqs. 8-9: -(mean of log pi(a|s) A + beta H(pi(.|s)))."""
    mu, std = policy.forward(s)
    return -float(np.mean(gaussian_log_prob(a, mu, std) * advantage + beta * gaussian_entropy(std)))


def test_gaussian_policy_gradient_through_the_network():
    rng = np.random.default_rng(1)
    net = MLP([7, 32, 32, 4], rng=rng)
    policy = GaussianPolicy(net, BOUNDS)
    s, a = rng.normal(size=(6, 7)), rng.normal(size=(6, 2))
    advantage, beta = rng.normal(size=6), 0.01

    mu, std, tape = policy.forward(s, keep=True)
    dlogp_mu, dlogp_std = gaussian_log_prob_grad(a, mu, std)
    n = len(s)
    d_mu = -(advantage[:, None] * dlogp_mu) / n
    d_std = -(advantage[:, None] * dlogp_std + beta * gaussian_entropy_grad(std)) / n
    ds, dtheta = policy.backward(tape, d_mu, d_std)

    fd = numerical_gradient(lambda th: policy_loss(policy, s, a, advantage, beta), net.theta)
    assert relative_error(dtheta, fd) < 1e-6
    assert relative_error(ds, numerical_gradient(lambda s_: policy_loss(policy, s_, a, advantage, beta), s)) < 1e-6

    twin = torch_twin(net)
    s_t = torch.tensor(s, requires_grad=True)
    z = twin(s_t)
    centre, half = torch.tensor(BOUNDS.centre), torch.tensor(BOUNDS.half)
    mu_t = centre + half * torch.tanh(z[:, :2])
    std_t = half * (torch.nn.functional.softplus(z[:, 2:]) + policy.min_std)
    dist = torch.distributions.Normal(mu_t, std_t)
    loss = -(dist.log_prob(torch.from_numpy(a)).sum(-1) * torch.from_numpy(advantage) + beta * dist.entropy().sum(-1))
    loss.mean().backward()
    assert relative_error(dtheta, flat_grad(twin)) < 1e-10
    assert relative_error(ds, s_t.grad.numpy()) < 1e-10


def test_ddpg_actor_gradient_through_the_critic():
    """dJ/dtheta_mu = mean over the batch of dQ/da * dmu/dtheta_mu (the deterministic policy gradient, Eq. 5)."""
    rng = np.random.default_rng(2)
    actor = DeterministicActor(MLP([7, 64, 64, 2], rng=rng, output_activation="tanh"), BOUNDS)
    critic = MLP([9, 64, 64, 1], rng=rng)
    s = rng.normal(size=(8, 7))

    def actor_loss(theta_mu):
        a = actor.forward(s)
        return -float(np.mean(critic.forward(np.concatenate([s, a], axis=1))))

    a, tape_mu = actor.forward(s, keep=True)
    _, tape_q = critic.forward(np.concatenate([s, a], axis=1), keep=True)
    dx, _ = critic.backward(tape_q, np.full((8, 1), -1.0 / 8))  # d(-mean Q)/dQ
    dq_da = dx[:, 7:]
    _, dtheta_mu = actor.backward(tape_mu, dq_da)
    assert relative_error(dtheta_mu, numerical_gradient(actor_loss, actor.net.theta)) < 1e-6

    actor_t, critic_t = torch_twin(actor.net), torch_twin(critic)
    s_t = torch.from_numpy(s)
    a_t = torch.tensor(BOUNDS.centre) + torch.tensor(BOUNDS.half) * actor_t(s_t)
    (-critic_t(torch.cat([s_t, a_t], dim=1)).mean()).backward()
    assert relative_error(dtheta_mu, flat_grad(actor_t)) < 1e-10


def test_actor_actions_stay_within_bounds():
    rng = np.random.default_rng(3)
    actor = DeterministicActor(MLP([7, 16, 2], rng=rng, output_activation="tanh"), BOUNDS)
    actor.net.theta[:] *= 100.0  # saturate
    a = actor.forward(rng.normal(size=(100, 7)))
    assert np.all(a >= BOUNDS.low) and np.all(a <= BOUNDS.high)


def test_heads_check_their_networks():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="tanh"):
        DeterministicActor(MLP([7, 2], rng=rng), BOUNDS)
    with pytest.raises(ValueError, match="outputs"):
        DeterministicActor(MLP([7, 3], rng=rng, output_activation="tanh"), BOUNDS)
    with pytest.raises(ValueError, match="needs 4 network outputs"):
        GaussianPolicy(MLP([7, 2], rng=rng), BOUNDS)
    with pytest.raises(ValueError, match="high > low"):
        ActionBounds(np.array([1.0]), np.array([-1.0]))


def test_gaussian_sampling_is_seeded():
    policy = GaussianPolicy(MLP([7, 8, 4], rng=np.random.default_rng(0)), BOUNDS)
    s = np.ones((3, 7))
    a1 = policy.sample(s, np.random.default_rng(9))
    a2 = policy.sample(s, np.random.default_rng(9))
    assert np.array_equal(a1, a2)
    assert policy.mean_action(s).shape == (3, 2)


@pytest.mark.parametrize(
    "ours,theirs",
    [
        (lambda n: SGD(n, lr=0.1), lambda p: torch.optim.SGD(p, lr=0.1)),
        (lambda n: Adam(n, lr=1e-3), lambda p: torch.optim.Adam(p, lr=1e-3)),
        (
            lambda n: Adam(n, lr=1e-2, betas=(0.8, 0.99), eps=1e-6),
            lambda p: torch.optim.Adam(p, 1e-2, (0.8, 0.99), 1e-6),
        ),
        (lambda n: RMSProp(n, lr=1e-3), lambda p: torch.optim.RMSprop(p, lr=1e-3)),
    ],
    ids=["sgd", "adam", "adam-options", "rmsprop"],
)
def test_optimisers_match_torch_step_for_step(ours, theirs):
    rng = np.random.default_rng(0)
    theta = rng.normal(size=50)
    theta_t = torch.tensor(theta.copy(), requires_grad=True)
    opt, opt_t = ours(50), theirs([theta_t])
    for _ in range(10):
        grad = rng.normal(size=50)
        opt.step(theta, grad)
        theta_t.grad = torch.from_numpy(grad.copy())
        opt_t.step()
    np.testing.assert_allclose(theta, theta_t.detach().numpy(), rtol=1e-12, atol=1e-14)
    assert opt.t == 10


def test_optimiser_state_in_shared_memory():
    n = 20
    buffer = np.frombuffer(mp.RawArray("d", Adam.state_size(n)), dtype=np.float64)
    opt_a, opt_b = Adam(n, lr=1e-2, state=buffer), Adam(n, lr=1e-2, state=buffer)  # two workers, one state
    theta = np.zeros(n)
    opt_a.step(theta, np.ones(n))
    opt_b.step(theta, np.ones(n))
    assert opt_a.t == opt_b.t == 2
    reference, theta_ref = Adam(n, lr=1e-2), np.zeros(n)
    for _ in range(2):
        reference.step(theta_ref, np.ones(n))
    np.testing.assert_allclose(theta, theta_ref)


def test_optimiser_bad_input_leaves_theta_alone():
    opt, theta = Adam(3, lr=1e-3), np.ones(3)
    with pytest.raises(ValueError, match="NaN"):
        opt.step(theta, np.array([1.0, np.nan, 0.0]))
    assert np.all(theta == 1.0) and opt.t == 0
    with pytest.raises(ValueError, match="shape"):
        opt.step(theta, np.ones(4))
    with pytest.raises(ValueError, match="learning rate"):
        Adam(3, lr=-1.0)
    with pytest.raises(ValueError, match="state"):
        Adam(3, state=np.zeros(3))
    with pytest.raises(ValueError, match="betas"):
        Adam(3, betas=(0.9, 1.0))


def test_gaussian_kl_of_eq11_matches_torch():
    rng = np.random.default_rng(3)
    mu_old, mu = rng.normal(size=(2, 6, 2))
    std_old, std = rng.uniform(0.1, 2.0, size=(2, 6, 2))
    ours = gaussian_kl(mu_old, std_old, mu, std)
    old = torch.distributions.Normal(torch.tensor(mu_old), torch.tensor(std_old))
    new = torch.distributions.Normal(torch.tensor(mu), torch.tensor(std))
    np.testing.assert_allclose(ours, torch.distributions.kl_divergence(old, new).sum(-1).numpy(), rtol=1e-12)
    assert np.allclose(gaussian_kl(mu, std, mu, std), 0.0)
