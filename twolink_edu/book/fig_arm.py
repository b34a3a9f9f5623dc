"""The arm's figures (chapters 01-02): Table 1, Fig. 4 and its 3-D erratum, Fig. 5."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from twolink_edu.book.canvas import new_figure
from twolink_edu.control import IKController
from twolink_edu.drawing import X_LABEL, Y_LABEL, draw_arm, draw_scene
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.evaluation import rollout
from twolink_edu.kinematics import TABLE_1_PAPER, TABLE_1_PLANAR, dh_chain, forward_kinematics
from twolink_edu.task import ReachTask


def _fmt_angle(alpha: float) -> str:
    return "π/2" if np.isclose(alpha, np.pi / 2) else f"{alpha:g}"


def table_1() -> Figure:
    """Table 1 (DH parameters) as printed, beside the corrected planar table."""
    fig = new_figure((7.5, 2.0))
    for ax, table, title in (
        (fig.add_subplot(1, 2, 1), TABLE_1_PAPER, "Table 1 as printed (spatial arm)"),
        (fig.add_subplot(1, 2, 2), TABLE_1_PLANAR, "corrected: the planar arm simulated"),
    ):
        ax.set_axis_off()
        rows = [["θ", "θ₁", "θ₂"], ["d", *(f"{r.d:g}" for r in table)], ["a", *(f"{r.a:g}" for r in table)]]
        rows.append(["α", *(_fmt_angle(r.alpha) for r in table)])
        t = ax.table(cellText=rows, colLabels=["parameter", "link 1", "link 2"], loc="center", cellLoc="center")
        t.scale(1, 1.4)
        ax.set_title(title, fontsize=10)
    return fig


def figure_4(q: tuple[float, float] = (0.5, 1.1)) -> Figure:
    """Fig. 4: the two-link manipulator model, with its joint angles and link lengths."""
    task = ReachTask()
    fig = new_figure((5.0, 4.6))
    ax = fig.add_subplot()
    frames = dh_chain(np.asarray(q), TABLE_1_PLANAR)
    p = [f[:2, 3] for f in frames]
    draw_arm(ax, q, task)
    for k, frame in enumerate(frames):  # each DH frame's x (red, solid) and y (blue, dashed) axis: not by colour alone
        o = frame[:2, 3]
        for axis, color, ls in ((0, "tab:red", "-"), (1, "tab:blue", "--")):
            ax.annotate("", o + 35 * frame[:2, axis], o, arrowprops=dict(arrowstyle="->", color=color, lw=1.2, ls=ls))
        ax.text(*(o + np.array([6, -16])), f"$O_{k}$", fontsize=10)
    ax.plot([0, 60], [0, 0], ls=":", color="grey")
    u1 = p[1] - p[0]
    ax.plot(*np.transpose([p[1], p[1] + 0.6 * u1]), ls=":", color="grey")
    for centre, start, sweep, name in (
        (p[0], 0.0, q[0], "$q_1$"),
        (p[1], q[0], q[1], "$q_2$"),
    ):
        t = np.linspace(start, start + sweep, 30)
        r = 28
        ax.plot(centre[0] + r * np.cos(t), centre[1] + r * np.sin(t), color="black", lw=1)
        mid = start + sweep / 2
        ax.text(centre[0] + 1.35 * r * np.cos(mid), centre[1] + 1.35 * r * np.sin(mid), name, fontsize=12)
    for a, b, name in ((p[0], p[1], "$l_1 = 100$"), (p[1], p[2], "$l_2 = 100$")):
        m, d = (a + b) / 2, b - a
        n = np.array([-d[1], d[0]]) / np.hypot(*d)
        ax.text(*(m + 14 * n), name, ha="center", va="center", fontsize=10)
    ax.set_xlim(-60, 160)
    ax.set_ylim(-40, 210)
    ax.set_aspect("equal")
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    ax.plot([], [], color="tab:red", label="x axis of frame $O_k$")
    ax.plot([], [], color="tab:blue", ls="--", label="y axis of frame $O_k$")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("Fig. 4: two-link arm, standard DH frames (α₁ = α₂ = 0)", pad=10)
    return fig


def alpha_erratum_3d(q: tuple[float, float] = (0.5, 1.1)) -> Figure:
    """Why Table 1's α₁ = π/2 is an erratum: the same joint angles on both tables, in 3-D.

    Beside the two arms, the dashed curves are the tip's path as q₂ turns a full circle:
    in the plane z = 0 for the planar table, in a vertical plane for the printed one.
    """
    fig = new_figure((6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    sweep = np.linspace(-np.pi, np.pi, 121)
    tables = (
        (TABLE_1_PAPER, "tab:red", "α₁ = π/2 (as printed)", 6),
        (TABLE_1_PLANAR, "tab:blue", "α₁ = 0 (planar)", 2.5),
    )
    for table, color, name, lw in tables:  # link 1 is the same on both: the planar one drawn thinner, on top
        pts = np.array([f[:3, 3] for f in dh_chain(np.asarray(q), table)])
        ax.plot(*pts.T, "-o", color=color, lw=lw, label=f"{name}: base, elbow, tip")
        tips = np.array([dh_chain(np.array([q[0], q2]), table)[-1][:3, 3] for q2 in sweep])
        ax.plot(*tips.T, ls="--", lw=1, color=color)
    ax.set_xlabel("x (length units)")
    ax.set_ylabel("y (length units)")
    ax.set_zlabel("z (length units)")
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-200, 200)
    ax.view_init(elev=18, azim=-15)  # oblique to the printed arm's vertical plane (its normal is at azimuth q1 - 90°)
    ax.legend(loc="upper left")
    ax.set_title(f"q = ({q[0]}, {q[1]}): with α₁ = π/2 the tip leaves the plane z = 0")
    return fig


def figure_5(seed: int = 3) -> Figure:
    """Fig. 5: the simulation environment -- an episode of the IK controller, start to success."""
    env = ReachEnv()
    episode = rollout(env, IKController(env.task), seed=seed)
    fig = new_figure((10.0, 3.9))
    shown = [0, min(8, episode.length), episode.length]
    for k, step in enumerate(shown):
        ax = fig.add_subplot(1, len(shown), k + 1)
        draw_scene(ax, episode.q[step], episode.target[step], env.task, title=f"step {step}")
        if k == 0:
            p_tips = forward_kinematics(episode.q, env.task.l1, env.task.l2)[1]
            ax.plot(*p_tips.T, color="crimson", lw=0.8, alpha=0.6, label="left: the tip's path over the whole episode")
    fig.legend(loc="outside lower center", fontsize=8)  # in the panel it covered the reach's circle
    fig.suptitle(
        f"Fig. 5: the environment (IK controller, seed {seed}, return {episode.ret:.1f})\n"
        "target square orange while the tip is outside it, green inside; dashed circle: the reach l1 + l2",
        fontsize=10,
    )
    return fig
