"""The diagrams (chapters 02, 05-07): Fig. 3 (the system), Fig. 1 (DDPG), how A3C and DPPO use their workers."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from twolink_edu.book.canvas import new_figure


def _box(ax, xy, text, color="#dbe9f6", w=2.2, h=0.9) -> np.ndarray:
    from matplotlib.patches import FancyBboxPatch

    x, y = xy
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.08", fc=color, ec="0.3"))
    ax.text(x, y, text, ha="center", va="center", fontsize=9)
    return np.array(xy, dtype=float)


def _arrow(ax, a, b, text="", color="0.2", offset=(0.0, 0.15)) -> None:
    ax.annotate("", b, a, arrowprops=dict(arrowstyle="->", color=color, lw=1.3, shrinkA=28, shrinkB=28))
    if text:
        m = (np.asarray(a) + np.asarray(b)) / 2 + np.asarray(offset)
        ax.text(*m, text, ha="center", va="center", fontsize=8, color=color)


def figure_1() -> Figure:
    """Fig. 1: the flow of DDPG -- actor, critic, their target copies, replay memory and the environment."""
    fig = new_figure((8.5, 4.6))
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 5.6)
    env = _box(ax, (1.3, 4.6), "environment\n(two-link arm)", "#e8f4e8")
    replay = _box(ax, (1.3, 1.0), "replay memory\n(s, a, r, s′, done)", "#fdf0e0")
    actor = _box(ax, (5.0, 4.6), "actor $\\mu(s\\,|\\,\\theta^\\mu)$\nonline")
    actor_t = _box(ax, (8.6, 4.6), "actor $\\mu'(s\\,|\\,\\theta^{\\mu'})$\ntarget", "#eeeeee")
    critic = _box(ax, (5.0, 1.0), "critic $Q(s, a\\,|\\,\\theta^Q)$\nonline")
    critic_t = _box(ax, (8.6, 1.0), "critic $Q'(s, a\\,|\\,\\theta^{Q'})$\ntarget", "#eeeeee")
    _arrow(ax, actor, env, "(1) a = μ(s) + N  (Eq. 1)")
    _arrow(ax, env, replay, "(2)-(3) store\ntransition", offset=(-0.75, 0.0))
    _arrow(ax, replay, critic, "(5) minibatch of N", offset=(0.0, -0.3))
    _arrow(ax, actor_t, critic_t, "μ′(s′)", offset=(0.45, 0.0))
    _arrow(ax, critic_t, critic, "(5) y = r + γQ′  (Eq. 4)", offset=(0.0, -0.3))
    _arrow(ax, critic, actor, "(7) $\\nabla_a Q$ (Eq. 5)", offset=(0.8, 0.0))
    ax.annotate(
        "", actor_t - [0, 0.5], actor + [0.9, -0.5], arrowprops=dict(arrowstyle="->", ls="--", color="tab:blue")
    )
    ax.annotate(
        "", critic_t + [0, 0.5], critic + [0.9, 0.5], arrowprops=dict(arrowstyle="->", ls="--", color="tab:blue")
    )
    ax.text(
        7.0, 3.3, "(9) soft update, Eq. 6\nθ′ ← τθ + (1 − τ)θ′", ha="center", va="center", fontsize=8, color="tab:blue"
    )
    ax.text(3.1, 2.0, "(6), (8) Adam steps\non $\\theta^Q$ and $\\theta^\\mu$", ha="center", va="center", fontsize=8)
    ax.set_title("Fig. 1: the DDPG algorithm (step numbers as in paper §3.1)")
    return fig


def figure_3() -> Figure:
    """Fig. 3: the system -- a learner and the simulated arm exchanging actions, states and rewards."""
    fig = new_figure((7.5, 3.2))
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 4)
    learner = _box(ax, (2.2, 2.0), "deep RL algorithm\n(DDPG / A3C / DPPO)\nneural networks θ", "#dbe9f6", w=3.2, h=1.6)
    env = _box(
        ax, (7.8, 2.0), "simulation\ntwo-link arm + target\n(Reach-v0 or ReachPhysics-v0)", "#e8f4e8", w=3.4, h=1.6
    )
    ax.annotate("", env + [-1.7, 0.45], learner + [1.6, 0.45], arrowprops=dict(arrowstyle="->", lw=1.4))
    ax.text(5.0, 2.75, "action a (joint rates)", ha="center", fontsize=9)
    ax.annotate("", learner + [1.6, -0.45], env + [-1.7, -0.45], arrowprops=dict(arrowstyle="->", lw=1.4))
    ax.text(5.0, 1.05, "state s (7 values), reward r (Eqs. 14-16)", ha="center", fontsize=9)
    ax.text(
        2.2, 0.35, "updates θ from experience; the reward changes as it learns", ha="center", fontsize=8, style="italic"
    )
    ax.set_title("Fig. 3: structure of the manipulator control system")
    return fig


def parallel_designs(n_workers: int = 3) -> Figure:
    """Chapters 06-07: how A3C and DPPO use their workers -- asynchronous pushes vs synchronous rounds."""
    fig = new_figure((10.0, 4.2))
    for k, (name, learner, up, down, note) in enumerate(
        (
            (
                "A3C: asynchronous",
                "global θ, ω\n+ optimiser state\n(shared memory)",
                "push gradients\n(any time)",
                "pull θ, ω",
                "each worker: n steps, then its own update",
            ),
            (
                "DPPO: synchronous",
                "learner\nθ, ω, Adam",
                "rollouts of\nT steps",
                "new θ\n(shared memory)",
                "all workers collect, then one PPO update",
            ),
        )
    ):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.set_axis_off()
        ax.set_xlim(0, 10)
        ax.set_ylim(0, 6)
        top = _box(ax, (5.0, 4.9), learner, "#dbe9f6", w=3.2, h=1.3)
        for j in range(n_workers):
            x = 1.7 + j * 3.3
            worker = _box(ax, (x, 1.2), f"worker {j}\n(process, own env,\nlocal copy)", "#e8f4e8", w=2.6, h=1.3)
            ax.annotate(
                "",
                top + [(-1.0 + j) * 0.9, -0.7],
                worker + [0.35, 0.7],
                arrowprops=dict(arrowstyle="->", color="tab:red", lw=1.2),
            )
            ax.annotate(
                "",
                worker + [-0.35, 0.7],
                top + [(-1.0 + j) * 0.9 - 0.3, -0.7],
                arrowprops=dict(arrowstyle="->", color="tab:blue", lw=1.2),
            )
        ax.text(8.6, 3.2, up, color="tab:red", fontsize=8, ha="center")
        ax.text(1.3, 3.2, down, color="tab:blue", fontsize=8, ha="center")
        ax.text(5.0, 0.05, note, fontsize=8, ha="center", style="italic")
        ax.set_title(name)
    return fig
