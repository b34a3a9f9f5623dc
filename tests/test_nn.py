"""The from-scratch networks (chapter 04): every backward pass against finite differences and PyTorch."""

import multiprocessing as mp

import numpy as np
import pytest
import torch

from twolink_edu import nn
from twolink_edu.gradcheck import numerical_gradient, relative_error
from twolink_edu.nn import MLP, SMALL, LayerNorm, Linear, Network, ReLU, Softplus, Tanh, soft_update, zero_like
from twolink_edu.torch_twin import flat_grad, torch_twin

TOL_FD = 1e-6  # central differences in float64, h = 1e-6
TOL_TORCH = 1e-10  # the same arithmetic in a different order

LAYERS = {
    "linear": lambda: [Linear(5, 4)],
    "relu": lambda: [Linear(5, 4), ReLU()],
    "tanh": lambda: [Linear(5, 4), Tanh()],
    "softplus": lambda: [Linear(5, 4), Softplus()],
    "layernorm": lambda: [Linear(5, 4), LayerNorm(4)],
}


def scalar_loss(net, x, w):
    """L = sum(w * f(x)): its gradient with respect to the output is w."""
    return float(np.sum(w * net.forward(x)))


def random_problem(net, batch=3, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(batch, net.n_in))
    w = rng.normal(size=(batch, net.n_out))
    net.theta[:] += 0.1 * rng.normal(size=net.size)  # move LayerNorm off gain 1 / bias 0
    return x, w


def check_against_finite_differences(net, x, w, n_params=None, seed=0):
    y, tape = net.forward(x, keep=True)
    dx, dtheta = net.backward(tape, w)
    assert relative_error(dx, numerical_gradient(lambda x_: scalar_loss(net, x_, w), x)) < TOL_FD
    rng = np.random.default_rng(seed)
    idx = None if n_params is None else rng.choice(net.size, size=n_params, replace=False)
    fd = numerical_gradient(lambda th: scalar_loss(net, x, w), net.theta, indices=idx)
    mine = dtheta if idx is None else np.where(np.isin(np.arange(net.size), idx), dtheta, 0.0)
    assert relative_error(mine, fd) < TOL_FD


def check_against_torch(net, x, w):
    twin = torch_twin(net)
    x_t = torch.tensor(x, requires_grad=True)
    y_t = twin(x_t)
    (y_t * torch.from_numpy(w)).sum().backward()
    y, tape = net.forward(x, keep=True)
    dx, dtheta = net.backward(tape, w)
    assert relative_error(y, y_t.detach().numpy()) < TOL_TORCH
    assert relative_error(dx, x_t.grad.numpy()) < TOL_TORCH
    assert relative_error(dtheta, flat_grad(twin)) < TOL_TORCH


@pytest.mark.parametrize("name", sorted(LAYERS))
def test_each_layer_backward(name):
    net = Network(LAYERS[name](), np.random.default_rng(1))
    x, w = random_problem(net)
    check_against_finite_differences(net, x, w)
    check_against_torch(net, x, w)


MLPS = {
    "ddpg 2x200": dict(sizes=[9, 200, 200, 1]),
    "actor tanh": dict(sizes=[7, 200, 200, 2], output_activation="tanh", final_init=3e-3),
    "fig7 layernorm": dict(sizes=[7, 128, 128, 64, 64, 2], layer_norm=True, output_activation="tanh"),
    "softplus tanh hidden": dict(sizes=[4, 16, 16, 3], activation="tanh", output_activation="softplus"),
}


@pytest.mark.parametrize("name", sorted(MLPS))
def test_mlp_backward(name):
    net = MLP(rng=np.random.default_rng(2), **MLPS[name])
    x, w = random_problem(net, batch=4)
    check_against_finite_differences(net, x, w, n_params=60)
    check_against_torch(net, x, w)


def test_layernorm_normalises_each_row():
    ln = Network([LayerNorm(6)], np.random.default_rng(0))
    y = ln.forward(np.random.default_rng(1).normal(3.0, 5.0, size=(4, 6)))
    np.testing.assert_allclose(y.mean(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(y.var(axis=1), 1.0, rtol=1e-4)  # var / (var + eps)


def test_softplus_and_sigmoid_are_stable_for_large_inputs():
    x = np.array([-1000.0, -30.0, 0.0, 30.0, 1000.0])
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        np.testing.assert_allclose(nn.softplus(x), [0.0, np.exp(-30.0), np.log(2.0), 30.0, 1000.0], rtol=1e-12)
        np.testing.assert_allclose(nn.sigmoid(x), [0.0, np.exp(-30.0), 0.5, 1.0, 1.0], rtol=1e-12)


def test_theta_is_one_flat_array_of_views():
    net = MLP([3, 4, 2], rng=np.random.default_rng(0))
    assert net.size == 3 * 4 + 4 + 4 * 2 + 2
    net.theta[:] = 0.0
    assert np.all(net.layers[0].params["W"] == 0.0)
    net.layers[-1].params["b"][:] = 7.0
    assert np.all(net.theta[-2:] == 7.0)
    np.testing.assert_array_equal(net.forward(np.ones((1, 3))), [[7.0, 7.0]])


def test_theta_can_be_moved_to_other_storage():
    net = MLP([3, 4, 2], rng=np.random.default_rng(0))
    y = net.forward(np.ones((2, 3)))
    shared = np.frombuffer(mp.RawArray("d", net.size), dtype=np.float64)
    shared[:] = net.theta
    net.theta = shared
    np.testing.assert_array_equal(net.forward(np.ones((2, 3))), y)
    shared[:] = 0.0
    assert np.all(net.forward(np.ones((2, 3))) == 0.0)
    with pytest.raises(ValueError, match="shape"):
        net.theta = np.zeros(3)
    with pytest.raises(ValueError, match="float64"):
        net.theta = np.zeros(net.size, dtype=np.float32)


def test_perturbable_mask_excludes_layernorm():
    net = MLP([3, 4, 2], rng=np.random.default_rng(0), layer_norm=True)
    views = net.views(net.perturbable)
    assert not views[1]["gain"].any() and not views[1]["bias"].any()
    assert views[0]["W"].all() and views[-1]["b"].all()
    assert net.perturbable.sum() == net.size - 2 * 4


def test_initialisation_is_reproducible_by_seed_and_pytorch_like():
    a = MLP([7, 200, 200, 2], rng=np.random.default_rng(5))
    b = MLP([7, 200, 200, 2], rng=np.random.default_rng(5))
    c = MLP([7, 200, 200, 2], rng=np.random.default_rng(6))
    assert np.array_equal(a.theta, b.theta) and not np.array_equal(a.theta, c.theta)
    W = a.layers[2].params["W"]
    assert np.abs(W).max() <= 1 / np.sqrt(200) and np.abs(W).max() > 0.9 / np.sqrt(200)
    final = MLP([7, 200, 2], rng=np.random.default_rng(0), final_init=3e-3).layers[-1].params["W"]
    assert np.abs(final).max() <= 3e-3


def test_copy_is_independent():
    net = MLP([3, 4, 2], rng=np.random.default_rng(0))
    twin = net.copy()
    assert np.array_equal(twin.theta, net.theta)
    twin.theta[:] = 0.0
    assert not np.all(net.theta == 0.0)
    assert np.all(twin.forward(np.ones((1, 3))) == 0.0)


def test_soft_update_eq6():
    target, theta = np.ones(5), np.full(5, 3.0)
    soft_update(target, theta, tau=0.01)
    np.testing.assert_allclose(target, 0.01 * 3.0 + 0.99 * 1.0)
    with pytest.raises(ValueError, match="tau"):
        soft_update(target, theta, tau=1.5)


def test_float32_networks_run_in_float32():
    net = MLP([7, 200, 200, 2], rng=np.random.default_rng(0), dtype=np.float32)
    y, tape = net.forward(np.ones((16, 7)), keep=True)
    dx, dtheta = net.backward(tape, np.ones((16, 2)))
    assert y.dtype == dx.dtype == dtheta.dtype == np.float32
    with pytest.raises(ValueError, match="float64"):
        numerical_gradient(lambda t: 0.0, net.theta)


def test_bad_input():
    net = MLP([3, 4, 2], rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"shape \(batch, 3\)"):
        net.forward(np.ones(3))
    with pytest.raises(ValueError, match="tape"):
        net.backward([], np.ones((1, 2)))
    with pytest.raises(ValueError, match="unknown activation"):
        MLP([3, 4, 2], rng=np.random.default_rng(0), activation="gelu")
    with pytest.raises(ValueError, match="sizes"):
        MLP([3], rng=np.random.default_rng(0))
    with pytest.raises(TypeError, match="Generator"):
        MLP([3, 2], rng=0)


def test_a_tiny_supervised_fit_learns():
    """Learning test: fit y = sin(x) on [-pi, pi] with Adam; the loss falls by 20x in 300 steps.

    Measured with seeds 0-11 (the generator of the weights and the data) and this budget, each under four
    floating-point settings (this machine's OpenBLAS Haswell kernel and NumPy's AVX-512 loops; NumPy without AVX-512,
    ``NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL AVX512_SPR"``; ``OPENBLAS_CORETYPE=SkylakeX``; OpenBLAS Nehalem with
    NumPy's SSE4.2 baseline): the loss fell by 1,082x to 110,570x (median 34,694x; seed 0: 22,231x), the same under
    every setting, as a supervised fit does not amplify rounding as RL training does.  The bound is 54x below the
    worst seed; with a learning rate of 1e-12 (nothing learned) the loss falls by 1.0x.
    """
    from twolink_edu.optim import Adam

    rng = np.random.default_rng(0)
    net = MLP([1, 32, 32, 1], rng=rng, activation="tanh")
    opt = Adam(net.size, lr=1e-2)
    x = rng.uniform(-np.pi, np.pi, size=(128, 1))
    y = np.sin(x)

    def loss_and_grad():
        pred, tape = net.forward(x, keep=True)
        err = pred - y
        return float(np.mean(err**2)), net.backward(tape, 2.0 * err / len(x))[1]

    first, _ = loss_and_grad()
    for _ in range(300):
        loss, grad = loss_and_grad()
        opt.step(net.theta, grad)
    assert loss < first / 20


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_relu_against_an_array_of_zeros_gives_the_bits_of_the_scalar_maximum(dtype):
    """The faster form of max(x, 0) in ReLU's forward pass: the same bits, signed zeros and NaN included."""
    special = [-0.0, 0.0, np.nan, -np.nan, np.inf, -np.inf, 1e-45, -1e-45, 3.0, -2.0]
    for rows in (1, 3, 16, 129):
        x = np.array(special * rows, dtype=dtype).reshape(rows, len(special))
        assert ReLU().forward(x)[0].tobytes() == np.maximum(x, 0.0).tobytes()
    zeros = zero_like(x)
    assert zeros.shape == x.shape and not zeros.any() and not zeros.flags.writeable
    assert zero_like(np.ones(SMALL + 1, dtype)) == 0.0  # a large array: the scalar, no big array kept
