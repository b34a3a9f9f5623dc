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


def _arrow(ax, a, b, color="0.2", ls="-") -> None:
    """An arrow from point ``a`` to point ``b`` exactly (edge to edge: callers give the boxes' edges)."""
    ax.annotate("", b, a, arrowprops=dict(arrowstyle="->", color=color, lw=1.3, ls=ls, shrinkA=0, shrinkB=0))


def figure_1() -> Figure:
    """Fig. 1: the flow of DDPG -- actor, critic, their target copies, replay memory and the environment.

    Steps (1)-(9) as numbered in the paper's section 3.1; every arrow runs from box edge to box edge.
    """
    fig = new_figure((9.0, 5.2))
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 6.2)
    top, bottom, left, mid, right = 4.9, 1.6, 1.3, 5.0, 8.6
    w, h = 2.3, 1.0  # box size; the edges below are 0.1 outside the rounded boxes
    ex, ey = w / 2 + 0.1, h / 2 + 0.1
    _box(ax, (left, top), "environment\n(two-link arm)", "#e8f4e8", w=w, h=h)
    _box(ax, (left, bottom), "replay memory D\n(s, a, r, s′, done)", "#fdf0e0", w=w, h=h)
    _box(ax, (mid, top), "actor $\\mu(s\\,|\\,\\theta^\\mu)$, online\n(8) Adam step on $\\theta^\\mu$", w=w, h=h)
    _box(ax, (right, top), "actor $\\mu'(s\\,|\\,\\theta^{\\mu'})$\ntarget", "#eeeeee", w=w, h=h)
    _box(ax, (mid, bottom), "critic $Q(s, a\\,|\\,\\theta^Q)$, online\n(6) Adam step on $\\theta^Q$", w=w, h=h)
    _box(ax, (right, bottom), "critic $Q'(s, a\\,|\\,\\theta^{Q'})$\ntarget", "#eeeeee", w=w, h=h)
    text = dict(fontsize=8, color="0.2")
    _arrow(ax, (mid - ex, top + 0.2), (left + ex, top + 0.2))  # (1) the action
    ax.text((left + mid) / 2, top + ey + 0.05, "(1) a = μ(s) + N (Eq. 1)", ha="center", va="bottom", **text)
    _arrow(ax, (left + ex, top - 0.2), (mid - ex, top - 0.2))  # the state, to the actor
    ax.text((left + mid) / 2, top - 0.3, "state s", ha="center", va="top", **text)
    _arrow(ax, (left, top - ey), (left, bottom + ey))  # (2)-(3) into the replay memory
    ax.text(
        left + 0.12,
        (top + bottom) / 2,
        "(2) r and s′ come back\n(3) store the transition",
        ha="left",
        va="center",
        **text,
    )
    _arrow(ax, (left + ex, bottom), (mid - ex, bottom))  # (5) a minibatch
    ax.text((left + mid) / 2, bottom - ey - 0.05, "(5) minibatch of N", ha="center", va="top", **text)
    _arrow(ax, (right, top - ey), (right, bottom + ey))  # mu'(s') into the target critic
    ax.text(right + 0.12, (top + bottom) / 2, "μ′(s′)", ha="left", va="center", **text)
    _arrow(ax, (right - ex, bottom - 0.2), (mid + ex, bottom - 0.2))  # (5) the target y
    ax.text(
        (mid + right) / 2, bottom - ey - 0.05, "(5) y = r + γ Q′(s′, μ′(s′))\n(Eq. 4)", ha="center", va="top", **text
    )
    _arrow(ax, (mid, bottom + ey), (mid, top - ey))  # (7) the actor's gradient
    ax.text(
        mid + 0.12, (top + bottom) / 2 + 0.35, "(7) $\\nabla_a Q$ at a = μ(s)\n(Eq. 5)", ha="left", va="center", **text
    )
    blue = dict(fontsize=8, color="tab:blue")
    for y in (top, bottom + 0.2):  # (4) the target copies, (9) their soft updates
        _arrow(ax, (mid + ex, y), (right - ex, y), color="tab:blue", ls="--")
    ax.text(
        mid + 1.3,
        (top + bottom) / 2 - 0.5,
        "(4) targets start as copies\n(9) then follow, Eq. 6:\nθ′ ← τθ + (1 − τ)θ′",
        ha="left",
        va="center",
        **blue,
    )
    ax.set_title("Fig. 1: the DDPG algorithm (steps (1)-(9) as numbered in the paper's §3.1)")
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
    ax.text(4.95, 2.6, "action a\n(joint rates)", ha="center", va="bottom", fontsize=9)
    ax.annotate("", learner + [1.6, -0.45], env + [-1.7, -0.45], arrowprops=dict(arrowstyle="->", lw=1.4))
    ax.text(4.95, 1.4, "state s (7 values)\nreward r (Eqs. 14-16)", ha="center", va="top", fontsize=9)
    ax.text(2.2, 0.75, "learns θ from the transitions (s, a, r, s')", ha="center", fontsize=8, style="italic")
    ax.text(7.8, 0.75, "one step: apply a, return s' and r", ha="center", fontsize=8, style="italic")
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
