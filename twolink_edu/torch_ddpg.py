"""The DDPG update of :mod:`twolink_edu.algos.ddpg`, ported to PyTorch (appendix A1).

:class:`TorchDDPG` copies a NumPy agent's actor, critic and targets into PyTorch modules
(:func:`~twolink_edu.torch_twin.torch_twin`) and performs the same learning step with
autograd and ``torch.optim.Adam``: Bellman target (Eq. 4), critic step, actor step through
``Q(s, mu(s))`` (Eq. 5), soft updates (Eq. 6).  Given the same weights and the same batch it
gives the same numbers as the NumPy agent -- to rounding in float64 (a test) -- so the two can
be timed side by side (``benchmarks/ddpg_torch_speed.py``); :func:`~twolink_edu.torch_twin.flat_params` reads
the PyTorch weights back in the NumPy layout.
"""

from __future__ import annotations

import numpy as np

from twolink_edu.algos.ddpg import DDPG
from twolink_edu.torch_twin import torch_twin


class TorchDDPG:
    """The learning step of a :class:`~twolink_edu.algos.ddpg.DDPG` agent, in PyTorch."""

    def __init__(self, agent: DDPG) -> None:
        import torch

        self.torch = torch
        cfg = agent.cfg
        self.actor, self.critic = torch_twin(agent.actor.net), torch_twin(agent.critic)
        self.actor_target, self.critic_target = torch_twin(agent.actor_target), torch_twin(agent.critic_target)
        dtype = next(self.actor.parameters()).dtype
        self.centre = torch.tensor(agent.bounds.centre, dtype=dtype)
        self.half = torch.tensor(agent.bounds.half, dtype=dtype)
        self.opt_actor = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr_actor)
        self.opt_critic = torch.optim.Adam(self.critic.parameters(), lr=cfg.lr_critic)
        self.gamma, self.tau, self.dtype = cfg.gamma, cfg.tau, dtype

    def learn(self, batch: dict[str, np.ndarray]) -> float:
        """One DDPG update on ``batch`` (the arrays a replay buffer samples); returns the critic loss.

        Shown in chapter A1.
        """
        torch = self.torch
        s, a, r, s2, term = (
            torch.as_tensor(batch[k], dtype=self.dtype) for k in ("obs", "act", "rew", "next_obs", "terminated")
        )
        with torch.no_grad():  # Eq. 4: the target is held fixed
            a2 = self.centre + self.half * self.actor_target(s2)
            y = r[:, None] + self.gamma * (1.0 - term[:, None]) * self.critic_target(torch.cat([s2, a2], 1))
        loss = ((self.critic(torch.cat([s, a], 1)) - y) ** 2).mean()
        self.opt_critic.zero_grad()
        loss.backward()
        self.opt_critic.step()
        actor_loss = -self.critic(torch.cat([s, self.centre + self.half * self.actor(s)], 1)).mean()  # Eq. 5
        self.opt_actor.zero_grad()
        actor_loss.backward()
        self.opt_actor.step()
        with torch.no_grad():  # Eq. 6
            for target, online in ((self.critic_target, self.critic), (self.actor_target, self.actor)):
                for p_t, p in zip(target.parameters(), online.parameters(), strict=True):
                    p_t.mul_(1.0 - self.tau).add_(self.tau * p)
        return float(loss.item())
