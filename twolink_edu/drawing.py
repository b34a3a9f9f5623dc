"""Pure drawing functions for the arm and its target (matplotlib, headless-safe).

Every picture of the arm in the book -- static figures, ``env.render()``, episode
animations and the interactive explorer -- is drawn by :func:`draw_scene`.
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence

import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon, Rectangle

from twolink_edu.config import LINK_WIDTH
from twolink_edu.figure import new_figure
from twolink_edu.kinematics import forward_kinematics
from twolink_edu.task import ReachTask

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


X_LABEL, Y_LABEL = "x (length units; links of 100)", "y (length units)"
"""The axes of every drawing of the plane: the task has no physical unit, only lengths relative to the links."""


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
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    if title:
        ax.set_title(title)


def draw_scene_3d(ax, q: Sequence[float], g: Sequence[float] | None, task: ReachTask) -> None:
    """Draw the spatial arm (its links, joints and tip) and its target cube (green when the tip is inside) on 3-D
    axes (``projection="3d"``), with the shadow of the arm on the floor of the box and the base's heading (the way
    it faces, ``(cos q1, sin q1)``: a pose and its mirror differ only there)."""
    q = np.asarray(q, dtype=float)
    p_elbow, p_tip = task.forward_kinematics(q)
    chain = np.stack([np.zeros(3), p_elbow, p_tip])
    lim = task.reach * 1.05
    ax.plot(chain[:, 0], chain[:, 1], np.full(3, -lim), color="grey", lw=3, alpha=0.4)  # shadow on the floor
    heading = 0.3 * task.reach * np.array([np.cos(q[0]), np.sin(q[0]), 0.0])
    ax.quiver(0, 0, 0, *heading, color="black", lw=2, arrow_length_ratio=0.35)  # the way the base faces
    ax.plot(chain[:, 0], chain[:, 1], chain[:, 2], color=ARM_COLOR, lw=5, solid_capstyle="round")
    ax.scatter(*chain[:2].T, color="black", s=30, depthshade=False)
    ax.scatter(*p_tip, color="crimson", s=25, depthshade=False)
    if g is not None:
        g = np.asarray(g, dtype=float)
        h = task.target_size / 2.0
        color = "#3a9b3a" if bool(task.is_inside(p_tip, g)) else TARGET_COLOR
        corners = np.array([[i, j, k] for i in (-h, h) for j in (-h, h) for k in (-h, h)]) + g
        for a in range(8):
            for b in range(a + 1, 8):
                if np.sum(corners[a] != corners[b]) == 1:  # the cube's 12 edges join corners one axis apart
                    ax.plot(*corners[[a, b]].T, color=color, lw=1.5)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_box_aspect((1, 1, 1), zoom=0.8)  # room for the axis labels inside the frame
    half = float(f"{lim / 2:.0e}")  # a round number near half the box: no tick at its corners, where labels meet
    ticks = [-half, 0.0, half]
    ax.set_xticks(ticks)
    ax.set_yticks(ticks)
    ax.set_zticks(ticks)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")


def render_rgb(q: Sequence[float], g: Sequence[float], task: ReachTask | None = None, size: int = 400) -> np.ndarray:
    """An RGB image (``size x size x 3``, uint8) of the scene, drawn off-screen (the spatial arm in perspective)."""
    fig = Figure(figsize=(4, 4), dpi=size / 4)
    FigureCanvasAgg(fig)
    if task is not None and task.dims == 3:
        ax = fig.add_axes((0, 0, 1, 1), projection="3d")
        draw_scene_3d(ax, q, g, task)
    else:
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
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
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
    every: int = 1,
    title: str | None = None,
    interval_ms: int = 40,
    figsize: tuple[float, float] = (4.0, 4.0),
) -> FuncAnimation:
    """Animate a recorded episode (``qs`` and ``targets`` of shape (T, 2); on the spatial arm, ``task`` 3-D, (T, 3)),
    every ``every``-th step.

    ``rewards`` (T - 1 of them) add the return so far to each frame; ``title`` goes above it all.
    Use ``animate_episode(...).to_jshtml()`` in a notebook: the result survives static HTML.
    """
    qs, targets = np.asarray(qs), np.asarray(targets)
    spatial = task is not None and task.dims == 3
    n = 3 if spatial else 2
    if qs.shape != targets.shape or qs.ndim != 2 or qs.shape[1] != n:
        raise ValueError(f"qs and targets must both have shape (T, {n}), got {qs.shape} and {targets.shape}")
    if not (isinstance(every, int) and every >= 1):
        raise ValueError(f"every must be a whole number >= 1, got {every!r}")
    task = task or ReachTask()
    fig = new_figure(figsize)
    ax = fig.add_subplot(projection="3d" if spatial else None)
    if title:
        fig.suptitle(title, fontsize=9)
    cumulative = None if rewards is None else np.concatenate([[0.0], np.cumsum(rewards)])
    steps = list(range(0, len(qs), every))
    if steps[-1] != len(qs) - 1:
        steps.append(len(qs) - 1)  # the last frame is always the episode's end

    def frame(k: int) -> None:
        ax.clear()
        label = f"step {k}" + ("" if cumulative is None else f"   return {cumulative[min(k, len(cumulative) - 1)]:.1f}")
        if spatial:
            draw_scene_3d(ax, qs[k], targets[k], task)
            ax.set_title(label)
        else:
            draw_scene(ax, qs[k], targets[k], task, title=label)

    alt = _episode_words(qs, targets, task, cumulative, steps, title)
    return EpisodeAnimation(fig, frame, frames=steps, interval=interval_ms * every, alt=alt)


def _episode_words(qs, targets, task: ReachTask, cumulative, steps: list[int], title: str | None) -> str:
    """An episode's animation in words: what it shows, its frames, where the tip starts and ends against the target."""
    tips = [task.forward_kinematics(q)[1] if task.dims == 3 else forward_kinematics(q, task.l1, task.l2)[1] for q in qs]
    d = [float(np.linalg.norm(tip - g)) for tip, g in zip(tips, targets, strict=True)]
    inside = [bool(task.is_inside(tip, g)) for tip, g in zip(tips, targets, strict=True)]
    words = [
        f"Animation of the {'spatial' if task.dims == 3 else 'two-link'} arm over {len(qs) - 1} steps "
        f"({len(steps)} frames){': ' + ' '.join(title.split()) if title else ''}.",
        f"The tip starts {d[0]:.3g} from the target and ends {d[-1]:.3g} from it, "
        f"{'inside' if inside[-1] else 'outside'} the target; it is inside in {sum(inside)} of the {len(qs)} states.",
    ]
    if cumulative is not None:
        words.append(f"The return at the end is {cumulative[-1]:.1f}.")
    return " ".join(words)


class EpisodeAnimation(FuncAnimation):
    """An animation whose HTML (:meth:`to_jshtml`) a screen reader follows: its frames' image has words (``alt``,
    the text alternative of the whole episode), and its frame slider and repetition choice are named for it."""

    def __init__(self, fig: Figure, func, *, alt: str, **kw) -> None:
        super().__init__(fig, func, **kw)
        self.alt = alt

    def to_jshtml(self, *args, **kw) -> str:
        page = super().to_jshtml(*args, **kw)
        ident = re.search(r'id="_anim_img(\w+)"', page).group(1)
        alt = html.escape(self.alt, quote=True)
        page = page.replace(f'<img id="_anim_img{ident}"', f'<img id="_anim_img{ident}" alt="{alt}"', 1)
        frame = f'aria-label="Frame of the animation {ident[:6]}"'
        page = page.replace(f'<input id="_anim_slider{ident}"', f'<input id="_anim_slider{ident}" {frame}', 1)
        mode = f'aria-label="Repetition mode of the animation {ident[:6]}"'
        return page.replace('aria-label="Repetition mode"', mode)
