"""The paper's figures and Table 1, drawn in code (one function each), and saving them.

The book's chapters call these functions; ``twolink-edu reproduce`` calls them too and
writes PNG and PDF files.  Every function returns a new :class:`matplotlib.figure.Figure`
(no pyplot state), which a notebook displays as is.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twolink_edu.config import GRAVITY, LINK_MASS
from twolink_edu.control import IKController, decode_state
from twolink_edu.drawing import draw_arm, draw_scene, draw_target
from twolink_edu.envs.base import ArmEnv
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.envs.physics import ReachPhysicsEnv
from twolink_edu.envs.task import ReachTask
from twolink_edu.evaluation import evaluate, rollout
from twolink_edu.kinematics import TABLE_1_PAPER, TABLE_1_PLANAR, dh_chain, forward_kinematics


def _figure(figsize: tuple[float, float]) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _fmt_angle(alpha: float) -> str:
    return "π/2" if np.isclose(alpha, np.pi / 2) else f"{alpha:g}"


def table_1() -> Figure:
    """Table 1 (DH parameters) as printed, beside the corrected planar table."""
    fig = _figure((7.5, 2.0))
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
    fig = _figure((5.0, 4.6))
    ax = fig.add_subplot()
    frames = dh_chain(np.asarray(q), TABLE_1_PLANAR)
    p = [f[:2, 3] for f in frames]
    draw_arm(ax, q, task)
    for k, frame in enumerate(frames):  # each DH frame's x (red) and y (green) axis
        o = frame[:2, 3]
        for axis, color in ((0, "tab:red"), (1, "tab:green")):
            ax.annotate("", o + 35 * frame[:2, axis], o, arrowprops=dict(arrowstyle="->", color=color, lw=1.2))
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
    ax.set_ylim(-40, 200)
    ax.set_aspect("equal")
    ax.set_title("Fig. 4: two-link arm, standard DH frames (α₁ = α₂ = 0)")
    return fig


def alpha_erratum_3d(q: tuple[float, float] = (0.5, 1.1)) -> Figure:
    """Why Table 1's α₁ = π/2 is an erratum: the same joint angles on both tables, in 3-D.

    Beside the two arms, the dashed curves are the tip's path as q₂ turns a full circle:
    in the plane z = 0 for the planar table, in a vertical plane for the printed one.
    """
    fig = _figure((6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    sweep = np.linspace(-np.pi, np.pi, 121)
    for table, color, name in ((TABLE_1_PLANAR, "tab:blue", "α₁ = 0 (planar)"), (TABLE_1_PAPER, "tab:red", "α₁ = π/2")):
        pts = np.array([f[:3, 3] for f in dh_chain(np.asarray(q), table)])
        ax.plot(*pts.T, "-o", color=color, lw=3, label=name)
        tips = np.array([dh_chain(np.array([q[0], q2]), table)[-1][:3, 3] for q2 in sweep])
        ax.plot(*tips.T, ls="--", lw=1, color=color)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-200, 200)
    ax.view_init(elev=25, azim=-60)
    ax.legend(loc="upper left")
    ax.set_title(f"q = ({q[0]}, {q[1]}): with α₁ = π/2 the tip leaves the plane z = 0")
    return fig


def figure_5(seed: int = 3) -> Figure:
    """Fig. 5: the simulation environment -- an episode of the IK controller, start to success."""
    env = ReachEnv()
    episode = rollout(env, IKController(env.task), seed=seed)
    fig = _figure((10.0, 3.6))
    shown = [0, min(8, episode.length), episode.length]
    for k, step in enumerate(shown):
        ax = fig.add_subplot(1, len(shown), k + 1)
        draw_scene(ax, episode.q[step], episode.target[step], env.task, title=f"step {step}")
        if k == 0:
            p_tips = forward_kinematics(episode.q, env.task.l1, env.task.l2)[1]
            ax.plot(*p_tips.T, color="crimson", lw=0.8, alpha=0.6)
    fig.suptitle(f"Fig. 5: the environment (IK controller, seed {seed}, return {episode.ret:.1f})")
    return fig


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
    fig = _figure((8.5, 4.6))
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


def figure_2(agent=None, sigma: float = 0.3, episodes: int = 15, runs: int = 6, seed: int = 0) -> Figure:
    """Fig. 2: action-space noise (left) vs parameter-space noise (right), from real policies.

    The same actor and start; left, Gaussian noise of std ``sigma`` on every action; right,
    ``runs`` perturbed actors whose ``sigma_theta`` was adapted so that their actions differ
    from the actor's by ``d = sigma`` (Eq. 13, the paper's delta = sigma).  Without an
    ``agent``, a DDPG agent is trained for ``episodes`` episodes first.
    """
    from twolink_edu.algos import ddpg
    from twolink_edu.noise import AdaptiveParamNoise, policy_distance

    if agent is None:
        agent = ddpg.train("twolink_edu/Reach-v0", ddpg.Config(), seed=seed, episodes=episodes)
    env = ReachEnv()
    start = {"q": (2.0, -1.0), "target": (70.0, -40.0)}
    rng = np.random.default_rng(seed)
    states = np.array([env.reset(seed=i)[0] for i in range(256)])
    net = agent.actor.net
    # find sigma_theta with d(pi, pi~) = sigma by the adaptation rule itself, run to convergence
    noise, probe = AdaptiveParamNoise(0.05, alpha=1.05), net.copy()
    for _ in range(300):
        noise.perturb(net.theta, net.perturbable, rng, probe.theta)
        noise.adapt(policy_distance(net.forward(states), probe.forward(states)), sigma)
    fig = _figure((9.0, 4.4))
    for k, title in enumerate(
        (f"action noise, σ = {sigma}", f"parameter noise, σ_θ = {noise.sigma:.3f} (d ≈ {sigma})")
    ):
        ax = fig.add_subplot(1, 2, k + 1)
        draw_scene(ax, start["q"], start["target"], env.task, title=title)
        for _run in range(runs):
            obs, _ = env.reset(seed=0, options=start)
            if k == 1:
                noise.perturb(net.theta, net.perturbable, rng, probe.theta)
            tips = [decode_state(obs, env.task)[1]]
            for _ in range(60):
                if k == 0:
                    a = agent.act(obs) + sigma * rng.standard_normal(2)
                else:
                    a = probe.forward(obs[None])[0]
                obs, _, terminated, truncated, _ = env.step(np.clip(a, -1, 1))
                tips.append(decode_state(obs, env.task)[1])
            ax.plot(*np.array(tips).T, lw=1, alpha=0.8)
    fig.suptitle("Fig. 2: exploring with noise on the actions (left) or on the actor's weights (right)")
    return fig


def parallel_designs(n_workers: int = 3) -> Figure:
    """Chapters 06-07: how A3C and DPPO use their workers -- asynchronous pushes vs synchronous rounds."""
    fig = _figure((10.0, 4.2))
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


def figure_3() -> Figure:
    """Fig. 3: the system -- a learner and the simulated arm exchanging actions, states and rewards."""
    fig = _figure((7.5, 3.2))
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


PAPER_SEEDS, PAPER_EPISODES = 5, 2000
"""The budget of the committed runs: a figure drawn from fewer seeds or episodes says so in its title."""


def _experiment_figure(figure: str, title: str, results_dir: Path | None, x: str, **select: int | None) -> Figure:
    from twolink_edu.experiments import RESULTS_DIR, stored_runs
    from twolink_edu.plots import band_curves

    runs = stored_runs(figure, results_dir or RESULTS_DIR, **select)
    n_seeds = min(len(rs) for rs in runs.values())
    n_episodes = min(r.meta["episodes"] for rs in runs.values() for r in rs)
    if n_seeds < PAPER_SEEDS or n_episodes < PAPER_EPISODES:
        title = f"SMALL RUN ({n_seeds} seed(s) x {n_episodes} episodes): not the paper's scale\n{title}"
    histories = {curve: [r.history for r in rs] for curve, rs in runs.items()}
    episodes = min(len(h) for hs in histories.values() for h in hs)
    ik = evaluate(IKController(), "twolink_edu/Reach-v0").mean_return
    return band_curves(histories, window=min(100, max(1, episodes // 5)), x=x, ceiling=ik, title=title)


def figure_6(results_dir: Path | None = None, x: str = "episode", **select: int | None) -> Figure:
    """Fig. 6: DDPG, A3C and DPPO, from the stored runs (seed mean and bootstrap 95% band).

    ``select``: ``seeds=`` and ``episodes=`` of :func:`~twolink_edu.experiments.stored_runs`.
    """
    return _experiment_figure("fig6", "Fig. 6: DDPG, A3C and DPPO on the reaching task", results_dir, x, **select)


def figure_7(results_dir: Path | None = None, x: str = "episode", **select: int | None) -> Figure:
    """Fig. 7: DDPG with action noise and with parameter noise, from the stored runs (as :func:`figure_6`)."""
    return _experiment_figure(
        "fig7", "Fig. 7: DDPG with action noise and with parameter noise", results_dir, x, **select
    )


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
    fig = _figure((10.0, 3.8))
    ax_q, ax_tip = fig.subplots(1, 2)
    rng = np.random.default_rng(seed)
    commands = np.clip(np.cumsum(rng.normal(0.0, 0.4, size=(steps, 2)), axis=0), -1.0, 1.0)
    start = {"q": (0.3, 1.2), "target": (-60.0, 80.0)}
    styles = ({"color": "0.6", "lw": 5}, {"color": "tab:blue", "lw": 1.5}, {"color": "tab:red", "lw": 1.5})
    for (name, make), style in zip(_arms_compared().items(), styles, strict=True):
        env = make()
        env.reset(seed=seed, options=start)
        qs = np.unwrap(np.array([env.q] + [env.step(a)[4]["q"] for a in commands]), axis=0)
        ax_q.plot(qs[:, 0], **style, label=name)
        ax_q.plot(qs[:, 1], **style, ls="--")
        episode = rollout(env, IKController(env.task), seed=seed, options=start)
        tips = np.array([decode_state(o, env.task)[1] for o in episode.obs])
        ax_tip.plot(*tips.T, **style, label=f"{name}: return {episode.ret:.1f}")
    ax_q.set_xlabel("step")
    ax_q.set_ylabel("joint angle (rad), unwrapped")
    ax_q.set_title("the same commands on three arms (solid q1, dashed q2)")
    ax_q.legend(fontsize=7)
    draw_target(ax_tip, start["target"])
    ax_tip.set_aspect("equal")
    ax_tip.set_xlim(-210, 210)
    ax_tip.set_ylim(-210, 210)
    ax_tip.set_title("IK controller: the tip's path")
    ax_tip.legend(fontsize=7, loc="lower right")
    return fig


def torque_threshold(torques: np.ndarray | None = None) -> Figure:
    """Chapter 03: how far the stretched arm sags in 1 s under gravity, against the motors' torque limit."""
    torques = np.geomspace(3e4, 1e6, 25) if torques is None else np.asarray(torques)
    task = ReachTask()
    m1 = m2 = LINK_MASS
    tau_hold = GRAVITY * (m1 * task.l1 / 2 + m2 * (task.l1 + task.l2 / 2))  # torque at the base, arm horizontal
    drops = []
    for tau in torques:
        env = ReachPhysicsEnv(gravity=GRAVITY, max_torque=float(tau))
        env.reset(seed=0, options={"q": (0.0, 0.0), "target": (100.0, 50.0)})
        y0 = env.arms.positions()[1][0, 1]
        for _ in range(round(1.0 / env.arms.step_time)):
            env.step(np.zeros(2))
        drops.append(y0 - env.arms.positions()[1][0, 1])
    fig = _figure((5.5, 3.6))
    ax = fig.add_subplot()
    ax.semilogx(torques, drops, "o-")
    ax.axvline(tau_hold, color="k", ls=":", label=f"g (m₁ l₁/2 + m₂ (l₁ + l₂/2)) = {tau_hold:.3g}")
    ax.set_xlabel("motor torque limit (max_force)")
    ax.set_ylabel("tip drop after 1 s")
    ax.set_title("the stretched arm under gravity, zero command")
    ax.legend(fontsize=8)
    return fig


FIGURES: dict[str, Callable[[], Figure]] = {
    "fig1": figure_1,
    "fig2": figure_2,
    "fig3": figure_3,
    "table1": table_1,
    "fig4": figure_4,
    "fig4_alpha3d": alpha_erratum_3d,
    "fig5": figure_5,
    "ch03_physics": physics_comparison,
    "ch03_torque": torque_threshold,
    "ch06_parallel": parallel_designs,
}
"""Everything ``twolink-edu reproduce`` draws without training, by name."""

EXPERIMENT_FIGURES: dict[str, Callable[..., Figure]] = {"fig6": figure_6, "fig7": figure_7}
"""The figures drawn from stored experiment runs (``figure(results_dir=...)``)."""


def save_figure(fig: Figure, name: str, out_dir: str | Path, formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """Write ``fig`` as ``out_dir/name.<fmt>`` for each format, atomically (temp file, then rename)."""
    from twolink_edu.files import atomic_write

    return [
        atomic_write(Path(out_dir) / f"{name}.{fmt}", lambda f, fmt=fmt: fig.savefig(f, format=fmt, dpi=150))
        for fmt in formats
    ]
