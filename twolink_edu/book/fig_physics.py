"""The physical arm's figures (chapter 03): the kinematic and pymunk arms compared, the torque threshold."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from matplotlib.figure import Figure

from twolink_edu.book.canvas import new_figure
from twolink_edu.config import GRAVITY
from twolink_edu.control import IKController, decode_state
from twolink_edu.drawing import X_LABEL, Y_LABEL, draw_target
from twolink_edu.dynamics import gravity_torque
from twolink_edu.envs.base import ArmEnv
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.envs.physics import ReachPhysicsEnv
from twolink_edu.evaluation import rollout
from twolink_edu.plots import count_ticks


def _arms_compared() -> dict[str, Callable[[], ArmEnv]]:
    return {
        "kinematic (Reach-v0)": ReachEnv,
        "physics, defaults": ReachPhysicsEnv,
        f"physics, gravity, torque ≤ {WEAK_TORQUE:.2g}": lambda: ReachPhysicsEnv(
            gravity=GRAVITY, max_torque=WEAK_TORQUE
        ),
    }


WEAK_TORQUE = 1.5e5
"""A torque limit below what holds the stretched arm against gravity (about 2e5, chapter 03)."""


def physics_comparison(seed: int = 0, steps: int = 60) -> Figure:
    """Chapter 03: the same commands on the kinematic and the physical arm; the IK controller on each."""
    fig = new_figure((10.0, 4.2))
    ax_q, ax_tip = fig.subplots(1, 2)
    rng = np.random.default_rng(seed)
    commands = np.clip(np.cumsum(rng.normal(0.0, 0.4, size=(steps, 2)), axis=0), -1.0, 1.0)
    start = {"q": (0.3, 1.2), "target": (-60.0, 80.0)}
    styles = ({"color": "0.6", "lw": 5}, {"color": "tab:blue", "lw": 1.5}, {"color": "tab:red", "lw": 1.5})
    for (name, make), style in zip(_arms_compared().items(), styles, strict=True):
        env = make()
        env.reset(seed=seed, options=start)
        qs = np.unwrap(np.array([env.q] + [env.step(a)[4]["q"] for a in commands]), axis=0)
        ax_q.plot(qs[:, 0], **style)
        ax_q.plot(qs[:, 1], **style, ls="--")
        episode = rollout(env, IKController(env.task), seed=seed, options=start)
        tips = np.array([decode_state(o, env.task)[1] for o in episode.obs])
        ax_tip.plot(*tips.T, **style, label=f"{name}; IK controller's return {episode.ret:.1f}")
    ax_q.set_xlabel("env step (at most 0.1 rad per joint;\n0.05 s of simulated time on the physical arm)")
    count_ticks(ax_q.xaxis)  # no half steps
    ax_q.set_ylabel("joint angle (rad), unwrapped")
    ax_q.set_title("the same commands on three arms (solid q1, dashed q2)")
    draw_target(ax_tip, start["target"])
    ax_tip.set_aspect("equal")
    ax_tip.set_xlim(-210, 210)
    ax_tip.set_ylim(-210, 210)
    ax_tip.set_xlabel(X_LABEL)
    ax_tip.set_ylabel(Y_LABEL)
    ax_tip.set_title("IK controller: the tip's path to the target (square)")
    fig.legend(loc="outside lower center", ncols=2, fontsize=8)  # one legend: the arms look alike on both panels
    return fig


def torque_threshold(torques: np.ndarray | None = None) -> Figure:
    """Chapter 03: how far the stretched arm sags in 1 s under gravity, against the motors' torque limit."""
    torques = np.geomspace(3e4, 1e6, 25) if torques is None else np.asarray(torques)
    tau_hold = gravity_torque(np.zeros(2))[0]  # g_1(q) of the stretched, horizontal arm: the shoulder's load
    drops = []
    for tau in torques:
        env = ReachPhysicsEnv(gravity=GRAVITY, max_torque=float(tau))
        env.reset(seed=0, options={"q": (0.0, 0.0), "target": (100.0, 50.0)})
        y0 = env.arms.positions()[1][0, 1]
        for _ in range(round(1.0 / env.arms.step_time)):
            env.step(np.zeros(2))
        drops.append(y0 - env.arms.positions()[1][0, 1])
    fig = new_figure((5.5, 3.6))
    ax = fig.add_subplot()
    ax.semilogx(torques, drops, "o-")
    ax.axvline(tau_hold, color="k", ls=":", label=f"holding torque $g_1(0, 0)$ = {tau_hold:.3g}")
    ax.set_xlabel("motor torque limit, max_force (mass · length² / s²)")
    ax.set_ylabel("tip drop after 1 s (length units)")
    ax.set_title("the stretched arm under gravity, zero command")
    ax.legend(fontsize=8)
    return fig
