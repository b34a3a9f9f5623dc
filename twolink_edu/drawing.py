"""Pure drawing functions for the arm and its target (matplotlib, headless-safe).

Every picture of the arm in the book -- static figures, ``env.render()``, episode
animations and the interactive explorer -- is drawn by :func:`draw_scene`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from twolink_edu.config import LINK_WIDTH
from twolink_edu.envs.task import ReachTask
from twolink_edu.kinematics import forward_kinematics

ARM_COLOR = "#1f4e79"
TARGET_COLOR = "#e07b39"


def _link_polygon(p0: np.ndarray, p1: np.ndarray, width: float) -> np.ndarray:
    """Corners of a rectangle of the given width around the segment p0 -> p1."""
    u = (p1 - p0) / max(float(np.hypot(*(p1 - p0))), 1e-12)
    n = np.array([-u[1], u[0]]) * width / 2.0
    return np.array([p0 + n, p1 + n, p1 - n, p0 - n])


def draw_arm(
    ax: Axes,
    q: Sequence[float],
    task: ReachTask | None = None,
    *,
    color: str = ARM_COLOR,
    alpha: float = 1.0,
    width: float = LINK_WIDTH,
    label: str | None = None,
) -> None:
    """Draw the two links (``width`` thick, in arm units) and the joints at pose ``q``."""
    task = task or ReachTask()
    p_elbow, p_tip = forward_kinematics(np.asarray(q, dtype=float), task.l1, task.l2)
    base = np.zeros(2)
    for p0, p1 in ((base, p_elbow), (p_elbow, p_tip)):
        ax.add_patch(Polygon(_link_polygon(p0, p1, width), closed=True, color=color, alpha=alpha, label=label))
        label = None
    for p in (base, p_elbow):
        ax.add_patch(Circle(p, width, color="black", alpha=alpha, zorder=3))
    ax.add_patch(Circle(p_tip, width * 0.6, color="crimson", alpha=alpha, zorder=3))


def draw_target(ax: Axes, g: Sequence[float], task: ReachTask | None = None, *, inside: bool = False) -> None:
    """Draw the square target of side ``task.target_size`` centred at ``g``."""
    task = task or ReachTask()
    h = task.target_size / 2.0
    color = "#3a9b3a" if inside else TARGET_COLOR
    ax.add_patch(Rectangle((g[0] - h, g[1] - h), 2 * h, 2 * h, color=color, alpha=0.8, zorder=1))


def draw_scene(
    ax: Axes,
    q: Sequence[float],
    g: Sequence[float] | None,
    task: ReachTask | None = None,
    *,
    title: str | None = None,
    workspace: bool = True,
) -> None:
    """Draw the workspace boundary, the target (green when the tip is inside) and the arm."""
    task = task or ReachTask()
    lim = task.reach * 1.1
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    if workspace:
        ax.add_patch(Circle((0, 0), task.reach, fill=False, ls="--", color="grey", lw=0.8))
    if g is not None:
        p_tip = forward_kinematics(np.asarray(q, dtype=float), task.l1, task.l2)[1]
        draw_target(ax, g, task, inside=bool(task.is_inside(p_tip, np.asarray(g, dtype=float))))
    draw_arm(ax, q, task)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title)


def render_rgb(q: Sequence[float], g: Sequence[float], task: ReachTask | None = None, size: int = 400) -> np.ndarray:
    """An RGB image (``size x size x 3``, uint8) of the scene, drawn off-screen."""
    fig = Figure(figsize=(4, 4), dpi=size / 4)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    draw_scene(ax, q, g, task, workspace=True)
    ax.set_axis_off()
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def draw_space(ax: Axes, space, g: Sequence[float], task: ReachTask | None = None, *, title: str | None = None) -> None:
    """Draw what is in a pymunk space -- its segment shapes where the bodies are now, its pivots -- and the target.

    Drawn from the shapes themselves (not from joint angles), so it shows the physical arm as
    simulated.  (``pymunk.matplotlib_util.DrawOptions`` does the same but is deprecated in pymunk 7.4.)
    """
    import pymunk

    task = task or ReachTask()
    draw_target(ax, g, task)
    for shape in space.shapes:
        if isinstance(shape, pymunk.Segment):
            p0, p1 = (np.array(shape.body.local_to_world(p)) for p in (shape.a, shape.b))
            ax.add_patch(Polygon(_link_polygon(p0, p1, 2 * shape.radius), closed=True, color=ARM_COLOR))
    for joint in space.constraints:
        if isinstance(joint, pymunk.PivotJoint):
            ax.add_patch(Circle(joint.a.local_to_world(joint.anchor_a), LINK_WIDTH, color="black", zorder=3))
    r = task.reach * 1.1
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect("equal")
    if title:
        ax.set_title(title)


def render_space_rgb(space, g: Sequence[float], task: ReachTask | None = None, size: int = 400) -> np.ndarray:
    """An RGB frame (``size`` x ``size`` x 3, uint8) of a pymunk space, for ``env.render()``."""
    fig = Figure(figsize=(size / 100, size / 100), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    draw_space(ax, space, g, task)
    ax.set_axis_off()
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def animate_episode(
    qs: np.ndarray,
    targets: np.ndarray,
    task: ReachTask | None = None,
    *,
    rewards: np.ndarray | None = None,
    interval_ms: int = 40,
    figsize: tuple[float, float] = (4.0, 4.0),
) -> FuncAnimation:
    """Animate a recorded episode (``qs`` and ``targets`` of shape (T, 2)).

    Use ``animate_episode(...).to_jshtml()`` in a notebook: the result survives static HTML.
    """
    qs, targets = np.asarray(qs), np.asarray(targets)
    if qs.shape != targets.shape or qs.ndim != 2 or qs.shape[1] != 2:
        raise ValueError(f"qs and targets must both have shape (T, 2), got {qs.shape} and {targets.shape}")
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    cumulative = None if rewards is None else np.concatenate([[0.0], np.cumsum(rewards)])

    def frame(k: int) -> None:
        ax.clear()
        title = f"step {k}" + ("" if cumulative is None else f"   return {cumulative[min(k, len(cumulative) - 1)]:.1f}")
        draw_scene(ax, qs[k], targets[k], task, title=title)

    return FuncAnimation(fig, frame, frames=len(qs), interval=interval_ms)


def explorer(task: ReachTask | None = None):
    """An ipywidgets explorer: joint-angle and target sliders, the scene, the state and reward.

    Built on :func:`draw_scene` and the task's own rules, so what it shows is what the
    environment computes.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    task = task or ReachTask()

    def show(q1: float, q2: float, gx: float, gy: float) -> None:
        q, g = np.array([q1, q2]), np.array([gx, gy])
        p_elbow, p_tip = forward_kinematics(q, task.l1, task.l2)
        inside = task.is_inside(p_tip, g)
        obs = task.observe(p_elbow, p_tip, g, inside)
        d = float(np.hypot(*(p_tip - g)))
        r = task.reward(d, inside, False)
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        draw_scene(ax, q, g, task, title=f"d = {d:.1f}   r (one step, hold not done) = {r:.3f}")
        plt.show()
        print("state:", np.array2string(obs, precision=3))

    angle = dict(min=-np.pi, max=np.pi, step=0.01, continuous_update=True)
    coord = dict(min=-task.target_range, max=task.target_range, step=1.0)
    return widgets.interactive(
        show,
        q1=widgets.FloatSlider(value=0.5, description="q1 (rad)", **angle),
        q2=widgets.FloatSlider(value=1.0, description="q2 (rad)", **angle),
        gx=widgets.FloatSlider(value=100.0, description="target x", **coord),
        gy=widgets.FloatSlider(value=100.0, description="target y", **coord),
    )


def physics_explorer():
    """An ipywidgets explorer for the physical arm: gravity, torque limit and start angles.

    Each change runs one episode of the IK controller on ``ReachPhysics-v0`` with a fixed
    target and draws the tip's path beside the final pose, drawn from the pymunk space.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    from twolink_edu.control import IKController, decode_state
    from twolink_edu.envs.physics import ReachPhysicsEnv
    from twolink_edu.evaluation import rollout

    def show(gravity: float, log10_torque: float, q1: float, q2: float) -> None:
        env = ReachPhysicsEnv(gravity=gravity, max_torque=10.0**log10_torque)
        episode = rollout(env, IKController(env.task), options={"q": (q1, q2), "target": (60.0, 60.0)})
        tips = np.array([decode_state(o, env.task)[1] for o in episode.obs])
        fig, ax = plt.subplots(figsize=(4.5, 4.5))
        outcome = "success" if episode.success else "no success"
        draw_space(
            ax, env.space, env.target, env.task, title=f"{episode.length} steps, {outcome}, return {episode.ret:.1f}"
        )
        ax.plot(*tips.T, color="crimson", lw=0.8)
        plt.show()

    angle = dict(min=-np.pi, max=np.pi, step=0.05)
    return widgets.interactive(
        show,
        gravity=widgets.FloatSlider(value=981.0, min=0.0, max=2000.0, step=10.0, description="gravity"),
        log10_torque=widgets.FloatSlider(value=5.5, min=4.0, max=7.0, step=0.05, description="log10 torque"),
        q1=widgets.FloatSlider(value=-1.5, description="start q1", **angle),
        q2=widgets.FloatSlider(value=0.5, description="start q2", **angle),
    )
