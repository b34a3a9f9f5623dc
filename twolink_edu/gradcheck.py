"""Checking gradients by finite differences (chapter 04).

``numerical_gradient(f, x)`` estimates ``df/dx`` of a scalar function by central
differences, ``(f(x + h e_i) - f(x - h e_i)) / 2h``, one coordinate at a time; its error is
``O(h^2)``.  Compare it with a hand-written gradient through :func:`relative_error`.
Use float64: in float32 the rounding error ``~ 1e-7 / h`` swamps the estimate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def numerical_gradient(
    f: Callable[[np.ndarray], float], x: np.ndarray, h: float = 1e-6, indices: np.ndarray | None = None
) -> np.ndarray:
    """Central-difference gradient of the scalar ``f`` at ``x`` (any shape; ``x`` is restored).

    ``indices`` (flat positions) limits the estimate to some coordinates, the rest are 0:
    for a network with tens of thousands of weights, a random sample of them is enough.
    """
    if x.dtype != np.float64:
        raise ValueError(f"finite differences need float64, got {x.dtype}: rounding would dominate the estimate")
    flat = x.reshape(-1)  # a view: perturbing it perturbs x
    grad = np.zeros_like(flat)
    for i in range(flat.size) if indices is None else indices:
        saved = flat[i]
        flat[i] = saved + h
        f_plus = float(f(x))
        flat[i] = saved - h
        f_minus = float(f(x))
        flat[i] = saved
        grad[i] = (f_plus - f_minus) / (2.0 * h)
    return grad.reshape(x.shape)


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """``max |a - b| / max(max |a| + max |b|, 1e-12)``: scale-free, 0 for equal arrays."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"shapes differ: {a.shape} and {b.shape}")
    return float(
        np.max(np.abs(a - b), initial=0.0) / max(np.max(np.abs(a), initial=0.0) + np.max(np.abs(b), initial=0.0), 1e-12)
    )
