"""Exploration noise for DDPG (chapters 05 and 09): in the action space, and in the parameter space.

Action noise (Eq. 1, ``a_t = mu(s_t) + N_t``), in units of the action box's half-width:

* :class:`GaussianNoise` -- independent ``N(0, sigma^2)`` each step, ``sigma`` decaying with
  every learning step from ``sigma_start`` to ``sigma_end`` (the lineage's schedule);
* :class:`OUNoise` -- the Ornstein-Uhlenbeck process of the original DDPG paper, temporally
  correlated, reset at each episode.

Parameter noise (paper §4, Plappert et al. 2018), :class:`AdaptiveParamNoise`: perturb the
actor's weights, ``theta~ = theta + N(0, sigma^2 I)`` (LayerNorm gains and biases excluded),
act with the perturbed actor for a whole episode, and adapt ``sigma`` so that the perturbed
policy's actions differ from the unperturbed ones by about ``delta`` (Eq. 13).
"""

from __future__ import annotations

import copy

import numpy as np

from twolink_edu import plugins


class GaussianNoise:
    """``N(0, sigma^2)`` per action dimension; ``sigma <- max(sigma_end, sigma * decay)`` per learning step."""

    def __init__(self, sigma_start: float, sigma_end: float, decay: float) -> None:
        if not (0 <= sigma_end <= sigma_start and 0 < decay <= 1):
            raise ValueError(
                f"need 0 <= sigma_end <= sigma_start and 0 < decay <= 1, got {sigma_start}, {sigma_end}, {decay}"
            )
        self.sigma, self.sigma_end, self.decay = float(sigma_start), float(sigma_end), float(decay)

    def reset(self) -> None:
        """Nothing to reset between episodes: the draws are independent."""

    def sample(self, act_dim: int, rng: np.random.Generator) -> np.ndarray:
        return self.sigma * rng.standard_normal(act_dim)

    def decay_step(self) -> None:
        self.sigma = max(self.sigma_end, self.sigma * self.decay)

    def select(self, agents) -> GaussianNoise:
        """A copy, for agents taken out of a stack (one schedule serves every agent of a stack)."""
        return copy.copy(self)

    def state(self) -> dict[str, float]:
        return {"sigma": self.sigma}

    def load(self, state: dict) -> None:
        self.sigma = float(state["sigma"])


class OUNoise:
    """Ornstein-Uhlenbeck noise: ``x <- x - theta x dt + sigma sqrt(dt) N(0, 1)``, ``x = 0`` at each episode start."""

    def __init__(self, act_dim: int, theta: float = 0.15, sigma: float = 0.2, dt: float = 1e-2) -> None:
        if not (theta >= 0 and sigma >= 0 and dt > 0):
            raise ValueError(f"OU noise needs theta >= 0, sigma >= 0, dt > 0, got {theta}, {sigma}, {dt}")
        self.theta, self.sigma, self.dt = theta, sigma, dt
        self.x = np.zeros(act_dim)

    def reset(self) -> None:
        self.x[:] = 0.0

    def sample(self, act_dim: int, rng: np.random.Generator) -> np.ndarray:
        self.x += -self.theta * self.x * self.dt + self.sigma * np.sqrt(self.dt) * rng.standard_normal(act_dim)
        return self.x.copy()

    def decay_step(self) -> None:
        """OU noise does not decay."""

    def state(self) -> dict:
        return {"x": self.x.tolist()}

    def load(self, state: dict) -> None:
        self.x[:] = state["x"]


def policy_distance(u: np.ndarray, u_tilde: np.ndarray) -> float:
    """Eq. 13 (corrected): ``d(pi, pi~) = sqrt(mean over the batch and the action dims of (pi(s) - pi~(s))^2)``.

    The paper prints the square outside the expectation (a typo): the mean of the squared
    difference, under the root, is what makes ``d`` comparable with an action-noise ``sigma``.
    """
    d = np.sqrt(np.mean((u - u_tilde) ** 2, axis=(-2, -1)))  # Eq. 13
    return float(d) if d.ndim == 0 else d  # a stack of agents (K, batch, k): one distance per agent


class AdaptiveParamNoise:
    """The adaptive scale ``sigma`` of parameter-space noise, and the perturbation itself.

    ``adapt(d, delta)``: if ``d <= delta`` then ``sigma <- alpha sigma`` (perturb more), else
    ``sigma <- sigma / alpha`` (paper §4, ``alpha = 1.01``).  ``delta = sigma`` of the action
    noise the parameter noise replaces makes the two explore equally in the action space:
    for Gaussian action noise, ``E[(pi~ - pi)^2] = sigma^2``.
    """

    def __init__(self, sigma_init: float = 0.1, alpha: float = 1.01) -> None:
        if not (sigma_init > 0 and alpha > 1):
            raise ValueError(f"parameter noise needs sigma_init > 0 and alpha > 1, got {sigma_init}, {alpha}")
        self.sigma, self.alpha = float(sigma_init), float(alpha)

    def perturb(self, theta: np.ndarray, mask: np.ndarray, rng: np.random.Generator, out: np.ndarray) -> None:
        """``out = theta + N(0, sigma^2)`` where ``mask`` (the perturbable weights), ``theta`` elsewhere.

        Shown in chapter 09.
        """
        out[...] = theta
        out[mask] += (self.sigma * rng.standard_normal(int(mask.sum()))).astype(out.dtype)

    def adapt(self, distance: float, delta: float) -> None:
        """One adaptation of ``sigma`` from the measured distance ``d(pi, pi~)``.

        Shown in chapter 09.
        """
        self.sigma = self.sigma * self.alpha if distance <= delta else self.sigma / self.alpha

    def state(self) -> dict[str, float]:
        return {"sigma": self.sigma}

    def load(self, state: dict) -> None:
        self.sigma = float(state["sigma"])


# --- how a DDPG agent explores: one interface, one class per kind ------------------------------------------------
class Exploration:
    """How a DDPG agent, or each agent ``k`` of a stack, explores (chapters 05 and 09): the hooks the agent calls.

    ``additive`` kinds add ``sample(k, rng)`` to the actor's action (Eq. 1); the others act through
    :meth:`actor` (the perturbed actor of parameter noise).  Per-agent state is reset by index
    (:meth:`begin_episode`), stored by index (:meth:`state`, :meth:`load`) and taken along by
    :meth:`select`.  A new kind is one subclass and one line of :data:`EXPLORATION`.
    """

    additive = False
    adaptive = False  # parameter noise: the agent measures d(pi, pi~) and adapts sigma (Eq. 13)
    STATE: dict[str, str] | None = None
    """What :meth:`state` gives, as a saved agent's file is checked (:func:`twolink_edu.algos.saving.check_values`)."""

    def __init__(self, cfg, agents: int, act_dim: int, schedule: GaussianNoise) -> None:
        self.agents, self.act_dim, self.schedule = agents, act_dim, schedule

    def begin_episode(self, agent, k: int) -> None:
        """Agent ``k`` starts an episode."""

    def actor(self, agent):
        """The network whose action the behaviour policy takes (``mu`` itself, unless perturbed)."""
        return agent.actor.net

    def sample(self, k: int, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def sigmas(self) -> list[float]:
        """The exploration scale of each agent now (in units of the action half-range)."""
        return [0.0] * self.agents

    def select(self, agents: int | list[int]) -> Exploration:
        """The exploration of agent ``k`` (an int) or of the agents listed: copies of their per-agent state."""
        clone = copy.copy(self)
        clone.agents = 1 if isinstance(agents, (int, np.integer)) else len(agents)
        return clone

    @staticmethod
    def picked(agents: int | list[int]) -> list[int]:
        """The agents :meth:`select` takes, as a list."""
        return [int(agents)] if isinstance(agents, (int, np.integer)) else [int(k) for k in agents]

    def state(self, k: int) -> dict | None:
        return None

    def load(self, k: int, state: dict | None) -> None:
        """Restore agent ``k``'s state from :meth:`state`."""


class GaussianExploration(Exploration):
    """``N(0, sigma^2)`` added to the action, ``sigma`` on the agent's decaying schedule (Eq. 1)."""

    additive = True

    def sample(self, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.schedule.sample(self.act_dim, rng)

    def sigmas(self) -> list[float]:
        return [self.schedule.sigma] * self.agents


class PerAgentExploration(Exploration):
    """Exploration that keeps a state object per agent (``each[k]``, made by :meth:`new`, with ``state``/``load``):
    copied out by :meth:`select`, stored and restored by index."""

    def __init__(self, cfg, agents: int, act_dim: int, schedule: GaussianNoise) -> None:
        super().__init__(cfg, agents, act_dim, schedule)
        self.each = [self.new(cfg) for _ in range(agents)]

    def new(self, cfg):
        """A fresh agent's state object."""
        raise NotImplementedError

    def select(self, agents: int | list[int]) -> Exploration:
        clone = super().select(agents)
        clone.each = [copy.deepcopy(self.each[k]) for k in self.picked(agents)]
        return clone

    def state(self, k: int) -> dict:
        return self.each[k].state()

    def load(self, k: int, state: dict | None) -> None:
        self.each[k].load(state)


class OUExploration(PerAgentExploration):
    """An Ornstein-Uhlenbeck process per agent added to the action, reset at each of its episodes."""

    additive = True
    STATE = {"x": "actions"}

    def new(self, cfg) -> OUNoise:
        return OUNoise(self.act_dim, cfg.ou_theta, cfg.ou_sigma)

    def begin_episode(self, agent, k: int) -> None:
        self.each[k].reset()

    def sample(self, k: int, rng: np.random.Generator) -> np.ndarray:
        return self.each[k].sample(self.act_dim, rng)

    def sigmas(self) -> list[float]:
        return [p.sigma for p in self.each]


class ParamExploration(PerAgentExploration):
    """Parameter-space noise (§4): each agent acts with its perturbed actor, drawn anew at each of its episodes."""

    adaptive = True
    STATE = {"sigma": "positive"}

    def new(self, cfg) -> AdaptiveParamNoise:
        return AdaptiveParamNoise(cfg.param_sigma_init, cfg.param_alpha)

    @property
    def scales(self) -> list[AdaptiveParamNoise]:
        """Each agent's parameter-noise std and its adaptation (Eq. 13)."""
        return self.each

    def begin_episode(self, agent, k: int) -> None:
        """Agent ``k``'s perturbed actor for this episode: ``theta~ = theta + N(0, sigma_k^2)`` (perturbable weights).

        Shown in chapter 09.
        """
        net = agent.actor.net
        self.scales[k].perturb(
            agent.stack.rows(net.theta)[k],
            net.perturbable,
            agent.rng_noise[k],
            agent.stack.rows(agent.perturbed.theta)[k],
        )

    def actor(self, agent):
        return agent.perturbed

    def sigmas(self) -> list[float]:
        return [s.sigma for s in self.scales]


EXPLORATION: dict[str, type[Exploration]] = {
    "gaussian": GaussianExploration,
    "ou": OUExploration,
    "param": ParamExploration,
    "none": Exploration,
}
"""``Config.noise`` -> how the agent explores: the package's kinds (a new one: :func:`register_exploration`)."""


def register_exploration(name: str, kind: type[Exploration]) -> None:
    """Make ``kind`` (an :class:`Exploration` subclass) what ``Config(noise=name)`` explores with; a package of its
    own declares it by an entry point instead (:mod:`twolink_edu.plugins`), so that every process knows it."""
    if not (isinstance(kind, type) and issubclass(kind, Exploration)):
        raise ValueError(f"an exploration kind is a subclass of twolink_edu.noise.Exploration, got {kind!r}")
    if not (isinstance(name, str) and name) or EXPLORATION.get(name, kind) is not kind:
        raise ValueError(f"{name!r} names an exploration kind already (or is no name): choose another")
    EXPLORATION[name] = kind


def exploration_kind(name: str) -> type[Exploration]:
    """The exploration kind ``Config.noise`` names: the package's, registered, or declared by an entry point."""
    kind = EXPLORATION.get(name)
    if kind is None:
        kind = plugins.load_declared("exploration", name)
        if kind is not None:
            register_exploration(name, kind)
    if kind is None:
        known = (*EXPLORATION, *(n for n in plugins.declared("exploration") if n not in EXPLORATION))
        raise ValueError(f"Config.noise must be one of {known}, got {name!r}")
    return kind
