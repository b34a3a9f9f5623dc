"""The book's interactive explorers (ipywidgets): move a value, watch what it changes.

Each explorer draws a matplotlib figure into an image widget: the picture is part of the widget's
own state, so it is there the moment the widget appears (an output area filled by ``plt.show()``
can stay blank in JupyterLab until a slider moves) and a saved notebook keeps its first frame.

* :func:`explorer` -- the arm's pose and the target: the state and one step's reward (chapter 01);
* :func:`physics_explorer` -- gravity, torque limit and start: one IK episode on the pymunk arm (03);
* :func:`discount_explorer` -- gamma: the discounted return a critic learns, on a trained episode (05);
* :func:`soft_update_explorer` -- tau: how a target network trails its online network (Eq. 6, 05);
* :func:`clip_explorer` -- epsilon: PPO's clipped objective (Eq. 12, 07);
* :func:`param_noise_explorer` -- sigma and delta: a trained actor perturbed, and the adapted sigma (Eq. 13, 09);
* :func:`window_explorer` -- the moving-average window of Fig. 6 (08);
* :func:`ik_explorer_3d` -- a point in space: the spatial arm's four inverse-kinematics solutions (11).
"""

from __future__ import annotations

import io
from collections.abc import Callable

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twolink_edu.drawing import draw_scene, draw_scene_3d, draw_space
from twolink_edu.figure import alt_text, new_figure
from twolink_edu.kinematics import forward_kinematics
from twolink_edu.plots import count_ticks
from twolink_edu.task import ReachTask

LABEL_STYLE = {"description_width": "120px"}
"""Room for every slider's label (a label cut short says nothing)."""


def png(fig: Figure) -> bytes:
    """A figure as PNG bytes (what an explorer's image widget shows)."""
    buffer = io.BytesIO()
    FigureCanvasAgg(fig).print_png(buffer)
    return buffer.getvalue()


def figure_explorer(draw: Callable[..., tuple[Figure, str]], **sliders):
    """Sliders above a picture: ``draw(**values)`` gives ``(figure, text)``, redrawn whenever a slider moves.

    The first frame is drawn at once, into the widget's state.  ``text`` goes under the picture; the picture's words
    (:func:`~twolink_edu.figure.alt_text`) are its tooltip, which the web edition makes the frame's ``alt``.
    """
    import ipywidgets as widgets

    image, text = widgets.Image(format="png"), widgets.HTML()

    def update(_change=None) -> None:
        fig, caption = draw(**{name: slider.value for name, slider in sliders.items()})
        image.value, text.value = png(fig), f"<pre>{caption}</pre>" if caption else ""
        image.tooltip = alt_text(fig)

    for slider in sliders.values():
        slider.style = LABEL_STYLE
        slider.observe(update, names="value")
    update()
    return widgets.VBox([*sliders.values(), image, text])


def _slider(value: float, lo: float, hi: float, step: float, label: str, live: bool = True, fmt: str = ".2f"):
    import ipywidgets as widgets

    return widgets.FloatSlider(
        value=value, min=lo, max=hi, step=step, description=label, continuous_update=live, readout_format=fmt
    )


def explorer(task: ReachTask | None = None):
    """The arm's joint angles and the target: the scene, the state and one step's reward (chapter 01).

    Built on :func:`draw_scene` and the task's own rules, so what it shows is what the
    environment computes.
    """
    task = task or ReachTask()

    def draw(q1: float, q2: float, gx: float, gy: float) -> tuple[Figure, str]:
        q, g = np.array([q1, q2]), np.array([gx, gy])
        p_elbow, p_tip = forward_kinematics(q, task.l1, task.l2)
        inside = task.is_inside(p_tip, g)
        obs = task.observe(p_elbow, p_tip, g, inside)
        d = float(np.hypot(*(p_tip - g)))
        r = task.reward(d, inside, False)
        fig = new_figure((4.5, 4.5))
        title = f"d = {d:.1f} (the tip's distance to the target)\none step's r = {r:.3f} (the hold not yet done)"
        draw_scene(fig.add_subplot(), q, g, task, title=title)
        return fig, "state: " + np.array2string(obs, precision=3)

    r = task.target_box
    return figure_explorer(
        draw,
        q1=_slider(0.5, -np.pi, np.pi, 0.01, "q1 (rad)"),
        q2=_slider(1.0, -np.pi, np.pi, 0.01, "q2 (rad)"),
        gx=_slider(100.0, -r, r, 1.0, "target x", fmt=".0f"),
        gy=_slider(100.0, -r, r, 1.0, "target y", fmt=".0f"),
    )


def physics_explorer():
    """Gravity, the torque limit and the start angles of the physical arm (chapter 03).

    Each change runs one episode of the IK controller on ``ReachPhysics-v0`` with a fixed target
    and draws the tip's path beside the final pose, drawn from the pymunk space.  An episode takes
    a moment, so the sliders act when released.
    """
    from twolink_edu.control import IKController, decode_state
    from twolink_edu.envs.physics import ReachPhysicsEnv
    from twolink_edu.evaluation import rollout

    def draw(gravity: float, log10_torque: float, q1: float, q2: float) -> tuple[Figure, str]:
        env = ReachPhysicsEnv(gravity=gravity, max_torque=10.0**log10_torque)
        episode = rollout(env, IKController(env.task), options={"q": (q1, q2), "target": (60.0, 60.0)})
        tips = np.array([decode_state(o, env.task)[1] for o in episode.obs])
        fig = new_figure((4.5, 4.5))
        ax = fig.add_subplot()
        outcome = "success" if episode.success else "no success"
        draw_space(
            ax, env.space, env.target, env.task, title=f"{episode.length} steps, {outcome}, return {episode.ret:.1f}"
        )
        ax.plot(*tips.T, color="crimson", lw=0.8, label="the tip's path")
        fig.legend(loc="outside lower center", fontsize=8)  # wherever the path goes, not over it
        return fig, ""

    return figure_explorer(
        draw,
        gravity=_slider(981.0, 0.0, 2000.0, 1.0, "gravity (units/s²)", live=False, fmt=".0f"),
        log10_torque=_slider(5.5, 4.0, 7.0, 0.05, "log10 torque limit", live=False),
        q1=_slider(-1.5, -np.pi, np.pi, 0.05, "start q1 (rad)", live=False),
        q2=_slider(0.5, -np.pi, np.pi, 0.05, "start q2 (rad)", live=False),
    )


def discount_explorer(rewards: np.ndarray, gamma: float = 0.9):
    """``gamma``: the discounted return ``G_t`` that follows each step of one episode (chapter 05).

    ``G_t = sum_k gamma^k r_{t+k}`` is what DDPG's critic learns to predict; a larger gamma looks
    further ahead and adds up to larger values (about ``1 / (1 - gamma)`` per unit reward held).
    """
    from twolink_edu.algos.onpolicy import n_step_returns

    rewards = np.asarray(rewards, dtype=float)

    def draw(gamma: float) -> tuple[Figure, str]:
        never = np.zeros(len(rewards), dtype=bool)  # one whole episode: nothing to bootstrap from
        G = n_step_returns(rewards, never, never, np.zeros(len(rewards)), gamma)  # G_t = r_t + gamma G_{t+1}
        fig = new_figure((6.0, 3.2))
        ax = fig.add_subplot()
        ax.plot(G, label=f"$G_t$ with $\\gamma$ = {gamma:.3f}")
        ax.plot(np.cumsum(rewards[::-1])[::-1], "k:", lw=1, label="undiscounted return to go")
        ax.set_xlabel("step of the episode")
        count_ticks(ax.xaxis)  # short episodes
        ax.set_ylabel("return from step t on")
        ax.legend(fontsize=8)
        return fig, f"horizon 1/(1 - gamma) = {1 / (1 - gamma):.0f} steps; G_0 = {G[0]:.2f}"

    return figure_explorer(draw, gamma=_slider(gamma, 0.5, 0.995, 0.005, "gamma", fmt=".3f"))


def soft_update_explorer(tau: float = 0.01):
    """``tau``: a target parameter following its online parameter by Eq. 6 after a jump (chapter 05)."""
    from twolink_edu.nn import soft_update

    def draw(tau: float) -> tuple[Figure, str]:
        steps = 500
        online = np.where(np.arange(steps) < 50, 0.0, 1.0)  # the online parameter jumps at update 50
        target, path = np.zeros(1), []
        for value in online:
            soft_update(target, np.array([value]), tau)  # the soft update of chapter 05
            path.append(target[0])
        fig = new_figure((6.0, 3.0))
        ax = fig.add_subplot()
        ax.plot(online, "k:", label="online parameter θ")
        ax.plot(path, label=f"target θ' (τ = {tau:.3f})")
        ax.axvline(50 + 1 / tau, color="grey", lw=0.6, label="1/τ updates after the jump")
        ax.set_xlabel("learning step")
        ax.set_ylabel("parameter value")
        ax.set_xlim(0, steps)
        ax.legend(fontsize=8, loc="lower right")
        return (
            fig,
            f"after 1/tau = {1 / tau:.0f} updates the target has covered {1 - (1 - tau) ** (1 / tau):.0%} of the jump",
        )

    return figure_explorer(draw, tau=_slider(tau, 0.002, 1.0, 0.002, "tau", fmt=".3f"))


def clip_explorer(eps: float = 0.2):
    """``epsilon``: PPO's clipped surrogate ``min(r A, clip(r, 1 - eps, 1 + eps) A)`` for A = +1 and -1 (chapter 07)."""
    from twolink_edu.algos.ppo import clipped_surrogate

    r = np.linspace(0.3, 1.7, 281)

    def draw(eps: float) -> tuple[Figure, str]:
        fig = new_figure((8.0, 3.0))
        for k, A in enumerate((1.0, -1.0)):
            ax = fig.add_subplot(1, 2, k + 1)
            column = np.log(r)[:, None]  # one sample per row: the loss of each ratio on its own
            objective = -clipped_surrogate(column, np.zeros_like(column), np.full_like(column, A), eps)[0]
            ax.plot(r, objective, label="clipped (Eq. 12)")
            ax.plot(r, r * A, "k:", lw=1, label="unclipped r A")
            ax.axvspan(1 - eps, 1 + eps, color="grey", alpha=0.15, lw=0)
            ax.set_xlabel("probability ratio r = π / π_old")
            ax.set_ylabel("objective per sample")
            ax.set_title(f"advantage A = {A:+.0f}")
            ax.legend(fontsize=8)
        return fig, f"grey: the ratios within 1 ± {eps:.2f}, where the gradient is the plain policy gradient"

    return figure_explorer(draw, eps=_slider(eps, 0.01, 0.6, 0.01, "epsilon"))


def param_noise_explorer(actor, states: np.ndarray, rng_seed: int = 0):
    """``sigma`` and ``delta`` for a trained actor: Eq. 13's distance, and where adaptation takes sigma (chapter 09).

    Left: the distance ``d`` between the actor and actors perturbed with weight noise ``sigma``
    (fresh draws), measured on ``states``.  Right: 300 adaptations of sigma towards ``delta``
    from sigma's slider value (alpha = 1.01), as the training loop does it every 100 steps.
    """
    from twolink_edu.noise import AdaptiveParamNoise, policy_distance

    probe, u = actor.copy(), actor.forward(states)

    def distance(sigma: float, rng: np.random.Generator) -> float:
        AdaptiveParamNoise(sigma).perturb(actor.theta, actor.perturbable, rng, probe.theta)
        return policy_distance(u, probe.forward(states))

    def draw(sigma: float, delta: float) -> tuple[Figure, str]:
        rng = np.random.default_rng(rng_seed)
        sigmas = np.geomspace(1e-3, 1.0, 25)
        fig = new_figure((9.0, 3.2))
        ax_d, ax_s = fig.subplots(1, 2)
        ax_d.loglog(sigmas, [distance(s, rng) for s in sigmas], ".-", label="d(π, π̃) for weight noise σ")
        ax_d.axvline(sigma, color="C1", label=f"σ = {sigma:.3g}")
        ax_d.axhline(delta, color="k", ls=":", label=f"δ = {delta:.2f}")
        ax_d.set_xlabel("weight noise σ")
        ax_d.set_ylabel("distance d, Eq. 13 (action units)")
        ax_d.legend(fontsize=8)
        noise, path = AdaptiveParamNoise(sigma), []
        for _ in range(300):
            noise.adapt(distance(noise.sigma, rng), delta)
            path.append(noise.sigma)
        ax_s.semilogy(path)
        ax_s.set_xlabel("adaptation (one every 100 env steps)")
        ax_s.set_ylabel("σ")
        ax_s.set_title(f"σ adapting towards d = δ = {delta:.2f}, from {sigma:.3g}")
        return (
            fig,
            f"at sigma = {sigma:.3g}: d = {distance(sigma, rng):.3f}; after 300 adaptations sigma = {path[-1]:.3g}",
        )

    return figure_explorer(
        draw,
        sigma=_slider(0.1, 0.001, 1.0, 0.001, "σ (weight noise)", live=False, fmt=".3f"),
        delta=_slider(0.2, 0.01, 1.0, 0.01, "δ (target distance)", live=False),
    )


def window_explorer(figure: str = "fig6", window: int = 100):
    """The moving-average window of Fig. 6 or 7 from the committed runs (chapter 08): smoothing hides, and reveals."""
    import ipywidgets as widgets

    from twolink_edu.book.fig_results import figure_6, figure_7

    make = {"fig6": figure_6, "fig7": figure_7}[figure]

    def draw(window: int) -> tuple[Figure, str]:
        return make(window=window), ""

    slider = widgets.IntSlider(value=window, min=1, max=400, step=1, description="window (episodes)")
    slider.continuous_update = False
    return figure_explorer(draw, window=slider)


def ik_branches_3d(p, task: ReachTask | None = None) -> tuple[Figure, str]:
    """The spatial arm's four inverse-kinematics solutions for the point ``p``, drawn side by side (chapter 11), with
    how far forward kinematics puts each tip from ``p`` and the Jacobian's determinant (zero at a singularity)."""
    from twolink_edu.kinematics3d import BRANCHES, forward_kinematics_3d, inverse_kinematics_3d, jacobian_3d

    task = task or ReachTask(dims=3)
    p = np.asarray(p, dtype=float)
    fig = new_figure((7.5, 7.5))
    if np.linalg.norm(p) > task.reach:
        fig.suptitle(f"|p| = {np.linalg.norm(p):.0f} > {task.reach:.0f}: out of reach, no solution")
        return fig, ""
    lines = []
    for k, (branch, q) in enumerate(zip(BRANCHES, inverse_kinematics_3d(p, task.l1, task.l2), strict=True)):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        draw_scene_3d(ax, q, p, task)
        ax.set_title(f"{branch}\nq = ({q[0]:.2f}, {q[1]:.2f}, {q[2]:.2f})", fontsize=9)
        error = np.abs(forward_kinematics_3d(q, task.l1, task.l2)[1] - p).max()
        det = np.linalg.det(jacobian_3d(q, task.l1, task.l2))
        lines.append(f"{branch:18s} tip off the point by {error:.1e}   det J = {det:10.1f}")
    return fig, "\n".join(lines)


def ik_explorer_3d(task: ReachTask | None = None):
    """A target point for the spatial arm: its four inverse-kinematics solutions (:func:`ik_branches_3d`)."""
    task = task or ReachTask(dims=3)
    r = task.reach
    return figure_explorer(
        lambda x, y, z: ik_branches_3d((x, y, z), task),
        x=_slider(100.0, -r, r, 1.0, "target x", fmt=".0f"),
        y=_slider(60.0, -r, r, 1.0, "target y", fmt=".0f"),
        z=_slider(40.0, -r, r, 1.0, "target z", fmt=".0f"),
    )
