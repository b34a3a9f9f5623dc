"""Optimisers on flat parameter arrays (chapter 04): SGD, Adam, RMSProp.

``opt.step(theta, grad)`` updates ``theta`` in place from the gradient of the loss being
*minimised*.  An optimiser's state (moment estimates, step count) is one flat array
``opt.state``; pass ``state=`` a buffer of :meth:`state_size` floats to keep it elsewhere,
e.g. in shared memory, where the A3C workers of chapter 06 share one optimiser.  Give
``dtype=np.float32`` for float32 networks (the step count is then exact to 2**24 steps).
``agents=K`` optimises a stack of ``K`` networks (``theta`` of shape ``(K, size)``, see
:class:`twolink_edu.nn.Network`): row ``k`` of the state is network ``k``'s, all stepped together.

The update rules follow PyTorch's ``torch.optim.SGD``, ``Adam`` and ``RMSprop`` with their
default options, so the tests can compare them step for step.
"""

from __future__ import annotations

import copy

import numpy as np

FLUSH_EVERY = 50
FLUSH_BELOW = 1e-30
"""Every ``FLUSH_EVERY`` steps, moment entries smaller than ``FLUSH_BELOW`` are set to 0.

A weight whose gradient is exactly 0 for a long time (a dead ReLU unit) has its moments
decay geometrically into *subnormal* floats, on which arithmetic is several times slower
(measured: Adam steps 5x slower).  Values below 1e-30 change no update measurably; the
flush keeps float32 moments from ever reaching the subnormal range (below 1.2e-38).
"""


class Optimizer:
    """Common checks and the flat state; subclasses define ``n_slots`` and ``_update``."""

    n_slots = 0  # per-parameter state arrays (moments); one more float holds the step count

    def __init__(
        self, size: int, lr: float, state: np.ndarray | None = None, dtype=np.float64, agents: int | None = None
    ) -> None:
        if not (np.isfinite(lr) and lr > 0):
            raise ValueError(f"learning rate must be a positive number, got {lr!r}")
        if int(size) < 1:
            raise ValueError(f"size must be >= 1, got {size!r}")
        self.size, self.lr = int(size), float(lr)
        self.shape = (self.size,) if agents is None else (int(agents), self.size)
        shape = (*self.shape[:-1], self.state_size(self.size))
        self.dtype = np.dtype(dtype)
        if state is None:
            state = np.zeros(shape, dtype=self.dtype)
        elif not isinstance(state, np.ndarray) or state.shape != shape or state.dtype != self.dtype:
            raise ValueError(f"state must be a {self.dtype} array of shape {shape} (see state_size), got {state!r:.80}")
        self.state = state
        self.slots = self._slots()
        self._scratch = np.empty(self.shape, dtype=self.dtype)  # reused by every step: no allocations

    def _slots(self) -> list[np.ndarray]:
        """The moment arrays: views into ``state``."""
        return [self.state[..., k * self.size : (k + 1) * self.size] for k in range(self.n_slots)]

    def __getstate__(self) -> dict:
        """What a copy or a pickle takes: all but the views into ``state`` (copied, they would be arrays of their
        own), which :meth:`__setstate__` makes again into the copy's state."""
        return {k: v for k, v in self.__dict__.items() if k != "slots"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.slots = self._slots()

    @classmethod
    def state_size(cls, size: int) -> int:
        """Floats of state for ``size`` parameters: the moment arrays and the step count."""
        return cls.n_slots * int(size) + 1

    @property
    def t(self) -> int:
        """Number of steps taken."""
        return int(self.state.flat[-1])

    def select(self, agents: int | list[int]) -> Optimizer:
        """From a stack: the optimiser of network ``k`` alone (an int) or of a smaller stack (a list); a copy."""
        if len(self.shape) == 1:
            raise ValueError("select() picks rows of a stacked optimiser; this one optimises a single network")
        clone = copy.copy(self)
        clone.state = self.state[agents].copy()
        clone.shape = (*clone.state.shape[:-1], self.size)
        clone.slots = clone._slots()
        clone._scratch = np.empty(clone.shape, dtype=self.dtype)
        return clone

    def step(self, theta: np.ndarray, grad: np.ndarray) -> None:
        """One update of ``theta`` (in place) from ``grad = dL/dtheta``."""
        if theta.shape != self.shape or grad.shape != self.shape:
            raise ValueError(f"theta and grad must have shape {self.shape}, got {theta.shape} and {grad.shape}")
        if not np.isfinite(grad).all():
            raise ValueError("the gradient holds NaN or inf: the loss diverged; theta was left unchanged")
        self.state[..., -1] += 1
        self._update(theta, grad, self.t)
        if self.t % FLUSH_EVERY == 0:
            for slot in self.slots:  # keep the moments out of the slow subnormal range
                slot[np.abs(slot) < FLUSH_BELOW] = 0.0

    def _update(self, theta: np.ndarray, grad: np.ndarray, t: int) -> None:
        raise NotImplementedError


class SGD(Optimizer):
    """Plain gradient descent: ``theta <- theta - lr * g``."""

    def _update(self, theta: np.ndarray, grad: np.ndarray, t: int) -> None:
        theta -= self.lr * grad


class Adam(Optimizer):
    """Adam (Kingma and Ba 2015), the optimiser of the paper's Eqs. 6 and 8.

    ``m <- b1 m + (1 - b1) g``, ``v <- b2 v + (1 - b2) g^2``,
    ``theta <- theta - lr * m_hat / (sqrt(v_hat) + eps)`` with the bias corrections
    ``m_hat = m / (1 - b1^t)``, ``v_hat = v / (1 - b2^t)``.
    """

    n_slots = 2

    def __init__(
        self,
        size: int,
        lr: float = 1e-3,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
        state: np.ndarray | None = None,
        dtype=np.float64,
        agents: int | None = None,
    ) -> None:
        super().__init__(size, lr, state, dtype, agents)
        if not all(0.0 <= b < 1.0 for b in betas):
            raise ValueError(f"betas must be in [0, 1), got {betas}")
        self.beta1, self.beta2 = betas
        self.eps = eps

    def _update(self, theta: np.ndarray, grad: np.ndarray, t: int) -> None:
        m, v = self.slots
        buf = self._scratch
        m *= self.beta1
        np.multiply(grad, 1.0 - self.beta1, out=buf)
        m += buf  # m <- b1 m + (1 - b1) g
        v *= self.beta2
        np.multiply(grad, grad, out=buf)
        buf *= 1.0 - self.beta2
        v += buf  # v <- b2 v + (1 - b2) g^2
        np.sqrt(v, out=buf)
        buf *= 1.0 / np.sqrt(1.0 - self.beta2**t)
        buf += self.eps  # sqrt(v_hat) + eps
        np.divide(m, buf, out=buf)
        buf *= self.lr / (1.0 - self.beta1**t)  # lr m_hat / (sqrt(v_hat) + eps)
        theta -= buf


class RMSProp(Optimizer):
    """RMSProp (Tieleman and Hinton 2012), the A3C lineage's optimiser.

    ``v <- alpha v + (1 - alpha) g^2``, ``theta <- theta - lr * g / (sqrt(v) + eps)``.
    (TensorFlow 1's version, used by the lineage, adds ``eps`` inside the root and starts
    ``v`` at 1; this is PyTorch's.)
    """

    n_slots = 1

    def __init__(
        self,
        size: int,
        lr: float = 1e-2,
        alpha: float = 0.99,
        eps: float = 1e-8,
        state: np.ndarray | None = None,
        dtype=np.float64,
        agents: int | None = None,
    ) -> None:
        super().__init__(size, lr, state, dtype, agents)
        if not 0.0 <= alpha < 1.0:
            raise ValueError(f"alpha must be in [0, 1), got {alpha}")
        self.alpha, self.eps = alpha, eps

    def _update(self, theta: np.ndarray, grad: np.ndarray, t: int) -> None:
        (v,) = self.slots
        buf = self._scratch
        v *= self.alpha
        np.multiply(grad, grad, out=buf)
        buf *= 1.0 - self.alpha
        v += buf  # v <- alpha v + (1 - alpha) g^2
        np.sqrt(v, out=buf)
        buf += self.eps
        np.divide(grad, buf, out=buf)
        buf *= self.lr
        theta -= buf  # theta <- theta - lr g / (sqrt(v) + eps)


OPTIMIZERS = {"sgd": SGD, "adam": Adam, "rmsprop": RMSProp}
