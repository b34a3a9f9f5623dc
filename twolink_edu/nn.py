"""Neural networks from scratch (chapter 04): layers, an MLP, hand-written backpropagation.

Design
------
* All parameters of a network live in **one flat array** ``net.theta``; every layer's
  weights are *views* into it.  An optimiser step, the soft update of Eq. 6 and a
  parameter perturbation (chapter 09) are then single vector operations on ``theta``.
* ``forward(x)`` computes the output; ``forward(x, keep=True)`` also returns a *tape*, the
  activations each layer needs for its backward pass.  ``backward(tape, dy)`` takes the
  gradient of a scalar loss with respect to the output, ``dy = dL/dy``, and returns
  ``(dL/dx, dL/dtheta)``, the latter flat like ``theta``.  Nothing is cached inside the
  network, so two forward passes never overwrite each other's tape.
* Batches are rows: ``x`` has shape ``(batch, n_in)``.
* Random initialisation only from a ``numpy.random.Generator`` passed in.

Layers
------
``Linear`` (``y = x W + b``), ``ReLU``, ``Tanh``, ``Softplus`` and ``LayerNorm`` (with
learnable gain and bias).  ``MLP(sizes, ...)`` stacks them: each hidden layer is
``Linear -> [LayerNorm] -> activation`` (the order of Plappert et al. 2018, chapter 09).
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Sequence
from typing import Any

import numpy as np

ACTIVATIONS = ("relu", "tanh", "softplus")


@functools.cache
def fill(n: int, value: float, dtype: Any) -> np.ndarray:
    """A read-only vector of ``n`` copies of ``value``: sums and means as fast matrix-vector products."""
    v = np.full(n, value, dtype=dtype)
    v.flags.writeable = False
    return v


SMALL = 1 << 16
"""Arrays of at most this many entries get a cached constant operand (:func:`zero_like`)."""


@functools.lru_cache(maxsize=64)
def _zeros(shape: tuple[int, ...], dtype: Any) -> np.ndarray:
    z = np.zeros(shape, dtype=dtype)
    z.flags.writeable = False
    return z


def zero_like(x: np.ndarray) -> np.ndarray | float:
    """0 as an operand for ``x``: a cached read-only array of zeros of its shape (small arrays), else the scalar.

    ``np.maximum(x, zero_like(x))`` gives the numbers ``np.maximum(x, 0.0)`` gives, but NumPy's loop for a
    scalar operand is about three times slower than for an array of the same shape (NumPy 2).
    """
    return _zeros(x.shape, x.dtype) if x.size <= SMALL else 0.0


def ones(n: int, dtype: Any) -> np.ndarray:
    """``fill(n, 1)``: ``ones(B) @ dy`` sums ``dy`` over the batch (faster in BLAS than ``dy.sum(axis=0)``)."""
    return fill(n, 1.0, dtype)


# --- layers ---------------------------------------------------------------------------
class Layer:
    """A differentiable function ``y = f(x; params)``.

    ``shapes`` names the layer's parameters and their shapes; :class:`Network` places them
    in its flat array and sets ``self.params`` to a dict of views.  ``perturb`` says
    whether parameter-space noise may perturb them.
    """

    shapes: dict[str, tuple[int, ...]] = {}
    perturb: bool = True

    def __init__(self) -> None:
        self.params: dict[str, np.ndarray] = {}

    def init(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Initial parameter values (a dict like ``shapes``)."""
        return {}

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, Any]:
        """Output and what the backward pass needs."""
        raise NotImplementedError

    def backward(self, saved: Any, dy: np.ndarray, grads: dict[str, np.ndarray] | None) -> np.ndarray:
        """``dL/dx`` from ``dL/dy``; writes ``dL/dparam`` into the views ``grads`` (skipped if ``None``)."""
        raise NotImplementedError


class Linear(Layer):
    """``y = x W + b`` with ``W`` of shape ``(n_in, n_out)``.

    Initialised as PyTorch's ``nn.Linear``: ``W, b ~ U(-k, k)``, ``k = 1/sqrt(n_in)``, or
    ``U(-init_scale, init_scale)`` when ``init_scale`` is given (DDPG's output layers).
    """

    def __init__(self, n_in: int, n_out: int, init_scale: float | None = None) -> None:
        super().__init__()
        self.n_in, self.n_out = n_in, n_out
        self.shapes = {"W": (n_in, n_out), "b": (n_out,)}
        self.init_scale = init_scale

    def init(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        k = 1.0 / np.sqrt(self.n_in) if self.init_scale is None else self.init_scale
        return {"W": rng.uniform(-k, k, size=self.shapes["W"]), "b": rng.uniform(-k, k, size=self.shapes["b"])}

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, Any]:
        y = x @ self.params["W"]
        y += self.params["b"][..., None, :]  # the same b for every row of the batch
        return y, x

    def backward(self, x: np.ndarray, dy: np.ndarray, grads: dict[str, np.ndarray] | None) -> np.ndarray:
        """``dL/dx`` from ``dL/dy`` for ``y = x W + b``; ``dL/dW`` and ``dL/db`` into ``grads``.

        Shown in chapter 04.
        """
        if grads is not None:
            np.matmul(x.swapaxes(-1, -2), dy, out=grads["W"])  # dL/dW = x^T dL/dy
            np.matmul(ones(dy.shape[-2], dy.dtype), dy, out=grads["b"])  # dL/db = sum over the batch of dL/dy
        return dy @ self.params["W"].swapaxes(-1, -2)  # dL/dx = dL/dy W^T


class ReLU(Layer):
    """``y = max(x, 0)``; ``dy/dx = 1[x > 0]``."""

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, Any]:
        y = np.maximum(x, zero_like(x))  # max(x, 0), against an array of zeros: faster than against a scalar
        return y, y

    def backward(self, y: np.ndarray, dy: np.ndarray, grads: dict[str, np.ndarray] | None) -> np.ndarray:
        return dy * (y > 0.0)


class Tanh(Layer):
    """``y = tanh(x)``; ``dy/dx = 1 - y^2``."""

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, Any]:
        y = np.tanh(x)
        return y, y

    def backward(self, y: np.ndarray, dy: np.ndarray, grads: dict[str, np.ndarray] | None) -> np.ndarray:
        """``dL/dx`` from ``dL/dy`` for ``y = tanh(x)``, from the saved output ``y``.

        Shown in chapter 04.
        """
        return dy * (1.0 - y * y)


def softplus(x: np.ndarray) -> np.ndarray:
    """``log(1 + exp(x))``, computed without overflow: ``max(x, 0) + log1p(exp(-|x|))``."""
    return np.maximum(x, 0.0) + np.log1p(np.exp(-np.abs(x)))


def sigmoid(x: np.ndarray) -> np.ndarray:
    """``1 / (1 + exp(-x))``, the derivative of :func:`softplus`, without overflow."""
    e = np.exp(-np.abs(x))
    return np.where(x >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


class Softplus(Layer):
    """``y = log(1 + exp(x))``, a smooth ReLU that is always positive; ``dy/dx = sigmoid(x)``."""

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, Any]:
        return softplus(x), x

    def backward(self, x: np.ndarray, dy: np.ndarray, grads: dict[str, np.ndarray] | None) -> np.ndarray:
        return dy * sigmoid(x)


class LayerNorm(Layer):
    """Normalise each row to mean 0, variance 1, then scale and shift: ``y = gain * x_hat + bias``.

    ``x_hat = (x - mean) / sqrt(var + eps)`` over the features of one sample.  Gain and bias
    are learned but never perturbed by parameter noise (``perturb = False``): the
    normalisation is what makes one noise scale ``sigma`` mean the same in every layer.
    """

    perturb = False

    def __init__(self, n: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.n, self.eps = n, eps
        self.n_in = self.n_out = n
        self.shapes = {"gain": (n,), "bias": (n,)}

    def init(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        return {"gain": np.ones(self.n), "bias": np.zeros(self.n)}

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, Any]:
        mean_of = fill(self.n, 1.0 / self.n, x.dtype)  # row means as matrix-vector products: x @ (1/n, ..., 1/n)
        centred = x - (x @ mean_of)[..., None]
        var = (centred * centred) @ mean_of
        inv_std = (1.0 / np.sqrt(var + self.eps))[..., None]
        x_hat = centred
        x_hat *= inv_std  # in place: centred is not needed again
        y = x_hat * self.params["gain"][..., None, :]
        y += self.params["bias"][..., None, :]
        return y, (x_hat, inv_std)

    def backward(self, saved: Any, dy: np.ndarray, grads: dict[str, np.ndarray] | None) -> np.ndarray:
        """``dL/dx`` from ``dL/dy`` through the normalisation; ``dL/dgain`` and ``dL/dbias`` into ``grads``.

        Shown in chapter 04.
        """
        x_hat, inv_std = saved
        gain = self.params["gain"]
        dy_x_hat = dy * x_hat
        if grads is not None:
            column_sum = ones(dy.shape[-2], dy.dtype)  # sums over the batch, as vector-matrix products
            np.matmul(column_sum, dy_x_hat, out=grads["gain"])
            np.matmul(column_sum, dy, out=grads["bias"])
        # with d_hat = dL/dx_hat = dy * gain, per row:
        # dL/dx = (d_hat - mean(d_hat) - x_hat * mean(d_hat * x_hat)) / std
        gain_mean = gain[..., :, None] * (1.0 / self.n)  # mean(d_hat) = dy @ (gain / n), and so on
        mean_d = dy @ gain_mean
        mean_dx = dy_x_hat @ gain_mean
        dx = dy * gain[..., None, :]
        dx -= mean_d
        dy_x_hat = np.multiply(x_hat, mean_dx, out=dy_x_hat)  # reuse the buffer
        dx -= dy_x_hat
        dx *= inv_std
        return dx


def make_activation(name: str) -> Layer:
    """A fresh activation layer by name: ``"relu"``, ``"tanh"`` or ``"softplus"``."""
    layers = {"relu": ReLU, "tanh": Tanh, "softplus": Softplus}
    if name not in layers:
        raise ValueError(f"unknown activation {name!r}; choose one of {ACTIVATIONS}")
    return layers[name]()


# --- networks ------------------------------------------------------------------------
class Network:
    """A chain of layers whose parameters share one flat array ``theta``.

    Parameters
    ----------
    layers : the layers, applied in order.
    rng : generator for the initial weights; or a list of ``K`` generators for a *stack* of
        ``K`` independent networks (one per agent, see below).
    dtype : float dtype of parameters and computation (float64 for gradient checks,
        float32 for speed).

    A stack of ``K`` networks (``rng`` a list) holds ``theta`` of shape ``(K, size)``, row ``k``
    initialised by ``rng[k]`` exactly as a single network would be; it maps inputs of shape
    ``(K, batch, n_in)`` to ``(K, batch, n_out)``, network ``k`` acting on slice ``k``.  The
    layers' code is the same: ``x @ W`` with ``W`` of shape ``(K, n_in, n_out)`` is ``K``
    matrix products in one call.  This is how ``K`` seeds train in one process (chapter 08).
    """

    def __init__(
        self, layers: Sequence[Layer], rng: np.random.Generator | Sequence[np.random.Generator], dtype: Any = np.float64
    ) -> None:
        rngs = list(rng) if isinstance(rng, (list, tuple)) else [rng]
        if not rngs or not all(isinstance(r, np.random.Generator) for r in rngs):
            raise TypeError(
                "rng must be a numpy.random.Generator (np.random.default_rng(seed)) or a non-empty list of them, "
                f"got {type(rng)}"
            )
        self.agents: int | None = len(rngs) if isinstance(rng, (list, tuple)) else None
        """``K`` for a stack of ``K`` networks, None for one network."""
        self.layers = list(layers)
        if not any(hasattr(layer, "n_in") for layer in self.layers):
            raise ValueError("a network needs at least one layer with a size (Linear or LayerNorm)")
        self.n_in: int = next(layer.n_in for layer in self.layers if hasattr(layer, "n_in"))
        self.n_out: int = next(layer.n_out for layer in reversed(self.layers) if hasattr(layer, "n_out"))
        self.dtype = np.dtype(dtype)
        if self.dtype.kind != "f":
            raise ValueError(f"dtype must be a float type, got {self.dtype}")
        self.slices: list[dict[str, slice]] = []
        offset = 0
        for layer in self.layers:
            spans = {}
            for name, shape in layer.shapes.items():
                size = int(np.prod(shape))
                spans[name] = slice(offset, offset + size)
                offset += size
            self.slices.append(spans)
        self.size = offset
        theta = np.empty((len(rngs), offset), dtype=self.dtype)
        for row, r in zip(theta, rngs, strict=True):
            for layer, spans in zip(self.layers, self.slices, strict=True):
                for name, value in layer.init(r).items():
                    row[spans[name]] = value.ravel()
        self.theta = theta if self.agents else theta[0]
        self.perturbable = np.zeros(offset, dtype=bool)
        """Mask of the parameters parameter-space noise perturbs (all but LayerNorm's)."""
        for layer, spans in zip(self.layers, self.slices, strict=True):
            for span in spans.values():
                self.perturbable[span] = layer.perturb

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of ``theta``: ``(size,)``, or ``(K, size)`` for a stack."""
        return (self.size,) if self.agents is None else (self.agents, self.size)

    @property
    def theta(self) -> np.ndarray:
        """All parameters, flat.  Assigning an array re-points every layer's views to it."""
        return self._theta

    @theta.setter
    def theta(self, value: np.ndarray) -> None:
        if not isinstance(value, np.ndarray) or value.shape != self.shape or value.dtype != self.dtype:
            raise ValueError(
                f"theta must be a {self.dtype} array of shape {self.shape}, got "
                f"{getattr(value, 'dtype', type(value).__name__)} {getattr(value, 'shape', '')}"
            )
        self._theta = value
        for layer, views in zip(self.layers, self.views(value), strict=True):
            layer.params = views

    def __getstate__(self) -> dict[str, Any]:
        """What a copy or a pickle takes: all but the layers' views into ``theta`` and into a gradient buffer.

        Copied, a view would be an array of its own, no longer part of the copy's ``theta``: the copy
        would act with frozen weights.  :meth:`__setstate__` points the copy's layers at its ``theta``.
        """
        state = {k: v for k, v in self.__dict__.items() if k not in ("_out", "_out_views")}
        state["layers"] = [copy.copy(layer) for layer in self.layers]
        for layer in state["layers"]:
            layer.params = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.theta = self._theta  # every layer's views into the copy's own flat array

    def views(self, flat: np.ndarray) -> list[dict[str, np.ndarray]]:
        """Per-layer views of a flat array laid out like ``theta`` (e.g. a gradient)."""
        lead = flat.shape[:-1]
        return [
            {name: flat[..., span].reshape(*lead, *layer.shapes[name]) for name, span in spans.items()}
            for layer, spans in zip(self.layers, self.slices, strict=True)
        ]

    def _check_input(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=self.dtype)
        if self.agents is None and (x.ndim != 2 or x.shape[1] != self.n_in):
            raise ValueError(f"input must have shape (batch, {self.n_in}), got {x.shape}")
        if self.agents is not None and (x.ndim != 3 or x.shape[0] != self.agents or x.shape[2] != self.n_in):
            raise ValueError(
                f"input of a stack of networks must have shape ({self.agents}, batch, {self.n_in}), got {x.shape}"
            )
        return x

    def forward(self, x: np.ndarray, keep: bool = False) -> np.ndarray | tuple[np.ndarray, list]:
        """``y = f(x; theta)`` for a batch ``x`` of shape (batch, n_in) (a stack: (K, batch, n_in)).

        With ``keep=True`` returns ``(y, tape)``; pass the tape to :meth:`backward`.
        """
        x = self._check_input(x)
        tape = []
        for layer in self.layers:
            x, saved = layer.forward(x)
            tape.append(saved)
        return (x, tape) if keep else x

    def backward(
        self, tape: list, dy: np.ndarray, out: np.ndarray | None = None, params: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Backpropagation: from ``dL/dy`` to ``(dL/dx, dL/dtheta)`` (the chain rule, layer by layer).

        ``dL/dtheta`` is flat like ``theta``, written into ``out`` if given (a reusable buffer;
        every entry is overwritten).  ``params=False`` skips the parameter gradients and returns
        ``(dL/dx, None)`` -- all DDPG's actor update needs from the critic is ``dQ/da``.

        Shown in chapter 04.
        """
        if len(tape) != len(self.layers):
            raise ValueError("the tape does not belong to this network: call forward(x, keep=True) first")
        dtheta = None
        if params:
            dtheta = np.empty(self.shape, dtype=self.dtype) if out is None else out
            if dtheta.shape != self.shape or dtheta.dtype != self.dtype:
                raise ValueError(f"out must be a {self.dtype} array of shape {self.shape}")
        if not params:
            grads = [None] * len(self.layers)
        elif out is not None and out is getattr(self, "_out", None):
            grads = self._out_views  # the same buffer as last time: reuse its views
        else:
            grads = self.views(dtheta)
            if out is not None:
                self._out, self._out_views = out, grads
        d = np.asarray(dy, dtype=self.dtype)
        for layer, saved, g in zip(reversed(self.layers), reversed(tape), reversed(grads), strict=True):
            d = layer.backward(saved, d, g)
        return d, dtheta

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.forward(x)

    def copy(self) -> Network:
        """An independent copy (same architecture, its own ``theta``): e.g. a target network."""
        return copy.deepcopy(self)  # its layers' views point at its own flat array (__setstate__)

    def select(self, agents: int | Sequence[int]) -> Network:
        """From a stack: network ``k`` on its own (``agents`` an int) or a smaller stack (a list); a copy."""
        if self.agents is None:
            raise ValueError("select() picks networks from a stack; this is a single network")
        clone = copy.deepcopy(self)  # without a gradient buffer (of the old shape): __getstate__
        clone.agents = None if isinstance(agents, (int, np.integer)) else len(agents)
        clone.theta = self.theta[agents].copy()
        return clone


class MLP(Network):
    """A multilayer perceptron from a list of sizes, e.g. ``MLP([7, 200, 200, 2], rng=rng)``.

    Each hidden layer is ``Linear -> [LayerNorm] -> activation``; the last is ``Linear``,
    followed by ``output_activation`` if given (``"tanh"`` for a deterministic actor).

    Parameters
    ----------
    sizes : input size, hidden sizes..., output size.
    rng : generator for the initial weights (a list of ``K``: a stack of ``K`` networks, see :class:`Network`).
    activation : hidden activation, ``"relu"`` (default), ``"tanh"`` or ``"softplus"``.
    output_activation : ``None`` (linear output) or an activation name.
    layer_norm : LayerNorm after each hidden Linear (the paper's Fig. 7 networks).
    final_init : if given, the last Linear is initialised ``U(-final_init, final_init)``.
    dtype : float64 (default) or float32.
    """

    def __init__(
        self,
        sizes: Sequence[int],
        rng: np.random.Generator | Sequence[np.random.Generator],
        activation: str = "relu",
        output_activation: str | None = None,
        layer_norm: bool = False,
        final_init: float | None = None,
        dtype: Any = np.float64,
    ) -> None:
        sizes = [int(s) for s in sizes]
        if len(sizes) < 2 or min(sizes) < 1:
            raise ValueError(f"sizes must list at least an input and an output size, all >= 1, got {sizes}")
        self.sizes = sizes
        layers: list[Layer] = []
        for n_in, n_out in zip(sizes[:-2], sizes[1:-1], strict=True):
            layers.append(Linear(n_in, n_out))
            if layer_norm:
                layers.append(LayerNorm(n_out))
            layers.append(make_activation(activation))
        layers.append(Linear(sizes[-2], sizes[-1], init_scale=final_init))
        if output_activation is not None:
            layers.append(make_activation(output_activation))
        super().__init__(layers, rng, dtype)


def soft_update(theta_target: np.ndarray, theta: np.ndarray, tau: float) -> None:
    """Eq. 6: ``theta' <- tau * theta + (1 - tau) * theta'``, in place, one vector operation."""
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau must be in [0, 1], got {tau}")
    theta_target *= 1.0 - tau  # Eq. 6
    theta_target += tau * theta  # Eq. 6
