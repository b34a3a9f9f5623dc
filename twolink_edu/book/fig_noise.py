"""Fig. 2 (chapter 09): exploring with noise on the actions or on the actor's weights, from a trained actor."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from twolink_edu.book.canvas import new_figure
from twolink_edu.control import decode_state
from twolink_edu.drawing import draw_scene
from twolink_edu.envs.kinematic import ReachEnv
from twolink_edu.plots import count_ticks, curve_style

TRAINED_ACTOR = "fig7_parameter-noise_seed0"
"""The committed run whose final actor Fig. 2 perturbs by default (trained 2000 episodes with parameter noise)."""


def figure_2(agent=None, sigma: float = 0.3, runs: int = 6, seed: int = 0, results_dir=None) -> Figure:
    """Fig. 2: action-space noise (left) vs parameter-space noise (right), from a trained actor.

    The same actor and start; left, Gaussian noise of std ``sigma`` on every action; right,
    ``runs`` perturbed actors whose ``sigma_theta`` was adapted so that their actions differ
    from the actor's by ``d = sigma`` (Eq. 13, the paper's delta = sigma); the distance measured
    for fresh perturbations is in the title.  Without an ``agent``, the final actor of the
    committed run :data:`TRAINED_ACTOR` (in ``results_dir``, the committed runs by default).
    """
    from twolink_edu.noise import AdaptiveParamNoise, policy_distance
    from twolink_edu.runs import RESULTS_DIR, load

    source = "the DDPG actor given"
    if agent is None:
        agent = load((results_dir or RESULTS_DIR) / f"{TRAINED_ACTOR}.json").agent()
        source = f"the final actor of the committed run {TRAINED_ACTOR}"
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
    measured = []
    for _ in range(20):  # what the adapted sigma_theta gives, on fresh perturbations
        noise.perturb(net.theta, net.perturbable, rng, probe.theta)
        measured.append(policy_distance(net.forward(states), probe.forward(states)))
    fig = new_figure((9.0, 4.6))
    titles = (
        f"action noise, $\\sigma$ = {sigma}",
        f"parameter noise, $\\sigma_\\theta$ = {noise.sigma:.3f}\n"
        f"measured d = {np.mean(measured):.2f} (target {sigma})",
    )
    for k, title in enumerate(titles):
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
    fig.suptitle(
        f"Fig. 2: exploring with noise on the actions (left) or on the actor's weights (right)\n"
        f"{runs} runs of 60 steps each from one start, with {source}",
        fontsize=10,
    )
    return fig


def draw_sigma_paths(ax, runs: list, last: int | None = None) -> None:
    """Each seed's weight-noise σ (bold), measured d(π, π̃) (faint) and target δ (dotted) per episode, log scale."""
    for k, r in enumerate(runs):
        h = r.history
        episodes = np.arange(1, len(h["sigma"][:last]) + 1)  # counted from 1, as the other figures count them
        style = curve_style(k)
        ax.semilogy(episodes, h["sigma"][:last], **style, lw=1.2, label=f"σ, seed {r.meta['seed']}")
        ax.semilogy(episodes, h["distance"][:last], **style, lw=0.6, alpha=0.5)
    delta = runs[0].history["delta"][:last]
    ax.semilogy(np.arange(1, len(delta) + 1), delta, "k:", lw=1.5, label="δ")
    ax.set_xlabel("episode")
    count_ticks(ax.xaxis)
    ax.set_ylabel("σ (bold), d(π, π̃) (faint), δ (dotted)")


def sigma_paths(curves: dict[str, list]) -> Figure:
    """σ, d and δ over the whole run for each curve's seeds (stored parameter-noise runs, by curve), two rows from 4.

    One legend below the panels (the seeds' colours are the same in each), outside the data.
    """
    cols = len(curves) if len(curves) <= 3 else -(-len(curves) // 2)
    rows = -(-len(curves) // cols)
    fig = new_figure((3.4 * cols, 0.6 + 2.9 * rows))
    axes = fig.subplots(rows, cols, sharey=True, squeeze=False).ravel()
    for ax, (curve, runs) in zip(axes, curves.items(), strict=False):
        draw_sigma_paths(ax, runs)
        ax.set_title(f"{curve} ({len(runs)} seeds)", fontsize=9)
    for ax in axes[len(curves) :]:
        ax.remove()
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 2 * cols), fontsize=9)
    return fig
