"""The same network in PyTorch, with the same weights (for checks, benchmarks and appendix A1).

``torch_twin(net)`` builds a ``torch.nn.Sequential`` layer for layer like a
:class:`twolink_edu.nn.Network` and copies its parameters, so a forward pass on the same
input gives the same numbers, and autograd's gradients can be compared with ours.
``flat_grad(module)`` lays PyTorch's gradients out like ``net.theta``.
PyTorch is imported only here (``pip install torch``).
"""

from __future__ import annotations

import numpy as np

from twolink_edu import nn


def torch_twin(net: nn.Network):
    """A ``torch.nn.Sequential`` equal to ``net`` (same layers, same weights, same dtype)."""
    import torch

    dtype = {np.dtype(np.float64): torch.float64, np.dtype(np.float32): torch.float32}[net.dtype]
    modules = []
    for layer in net.layers:
        if isinstance(layer, nn.Linear):
            m = torch.nn.Linear(layer.n_in, layer.n_out, dtype=dtype)
            with torch.no_grad():
                m.weight.copy_(torch.from_numpy(layer.params["W"].T.copy()))  # torch stores W as (out, in)
                m.bias.copy_(torch.from_numpy(layer.params["b"].copy()))
        elif isinstance(layer, nn.LayerNorm):
            m = torch.nn.LayerNorm(layer.n, eps=layer.eps, dtype=dtype)
            with torch.no_grad():
                m.weight.copy_(torch.from_numpy(layer.params["gain"].copy()))
                m.bias.copy_(torch.from_numpy(layer.params["bias"].copy()))
        else:
            kinds = {nn.ReLU: torch.nn.ReLU, nn.Tanh: torch.nn.Tanh, nn.Softplus: torch.nn.Softplus}
            m = kinds[type(layer)]()
        modules.append(m)
    return torch.nn.Sequential(*modules)


def flat_params(module, grad: bool = False) -> np.ndarray:
    """A twin's parameters (or, with ``grad=True``, their ``.grad``), flat in the order of ``net.theta``."""
    parts = []
    for m in module:
        kind = m.__class__.__name__
        if kind in ("Linear", "LayerNorm"):
            for p, transpose in ((m.weight, kind == "Linear"), (m.bias, False)):  # torch keeps W as (out, in)
                value = (p.grad if grad else p).detach().cpu().numpy()
                parts.append((value.T if transpose else value).reshape(-1))
    return np.concatenate(parts)


def flat_grad(module) -> np.ndarray:
    """The ``.grad`` of every parameter of a twin, flat in the order of ``net.theta``."""
    return flat_params(module, grad=True)
