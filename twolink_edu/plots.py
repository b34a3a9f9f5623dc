"""Plots of training runs: learning curves with the paper's 100-episode smoothing, and success rates."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from twolink_edu.algos.common import History
from twolink_edu.figure import new_figure
from twolink_edu.stats import t_band


def learning_curves(
    runs: Mapping[str, History],
    window: int = 100,
    ceiling: float | None = None,
    floor: float | None = None,
    title: str = "",
    ceiling_success: float | None = None,
) -> Figure:
    """Episode return (faint: each episode; bold: the ``window``-episode moving mean) and the success rate.

    ``ceiling`` and ``floor`` draw reference lines (e.g. the IK controller's and random actions'
    mean return on the evaluation set), ``ceiling_success`` one on the success panel (a percentage).
    The moving means start at episode ``window``, where a full window exists (earlier ones would
    average a few episodes and spike).
    """
    fig = new_figure((10.0, 4.1))  # the legend below
    ax_r, ax_s = fig.subplots(1, 2, sharex=True)  # one episode range in both panels
    for k, (name, history) in enumerate(runs.items()):
        style = curve_style(k)
        episodes = np.arange(1, len(history) + 1)
        full = slice(min(window, len(history)) - 1, None)
        ax_r.plot(episodes, history["return"], color=style["color"], alpha=0.15, lw=0.6)
        ax_r.plot(episodes[full], history.moving_mean("return", window)[full], **style, lw=1.8, label=name)
        ax_s.plot(episodes[full], 100 * history.moving_mean("success", window)[full], **style, lw=1.8, label=name)
    ax_r.plot([], [], color="0.6", lw=0.6, label="faint: each episode's return")  # the legend's entry for them
    return _finish(fig, ax_r, ax_s, window, "episode", title, ceiling, floor, ceiling_success)


LINE_STYLES = ("-", "--", "-.", (0, (3, 1, 1, 1, 1, 1)), (0, (6, 2)), (0, (1, 2)))
"""The line style of the k-th curve beside its colour: curves are told apart without colour too."""


def curve_style(k: int) -> dict:
    """The colour and line style of the ``k``-th curve of a figure (matplotlib's colour cycle, :data:`LINE_STYLES`)."""
    return {"color": f"C{k % 10}", "ls": LINE_STYLES[k % len(LINE_STYLES)]}


def count_ticks(axis) -> None:
    """Whole-number ticks on an axis that counts (episodes, steps, seconds in whole units): no 2.5 episodes, and
    steps of 1, 2 or 5 times a power of ten, not 0, 8, 16."""
    axis.set_major_locator(MaxNLocator(nbins="auto", steps=[1, 2, 5, 10], integer=True))


def _finish(fig, ax_r, ax_s, window, xlabel, title, ceiling=None, floor=None, ceiling_success=None) -> Figure:
    """Reference lines, axis labels and title shared by the two-panel (return, success) figures.

    One legend for both panels, below them: the curves are the same on each, and a legend inside
    a panel hides the curves that end up where it sits.
    """
    for value, name, style in ((ceiling, "IK controller", "--"), (floor, "random actions", ":")):
        if value is not None:
            ax_r.axhline(value, color="k", ls=style, lw=1, label=name)
    if ceiling_success is not None:
        ax_s.axhline(ceiling_success, color="k", ls="--", lw=1, label="IK controller")
    for ax in (ax_r, ax_s):
        ax.set_xlabel(xlabel)
        count_ticks(ax.xaxis)  # episodes (and whole seconds) have no halves
    ax_r.set_ylabel(f"return ({window}-episode mean)")
    ax_s.set_ylabel(f"success rate, % ({window}-episode mean)")
    ax_s.set_ylim(-2, 102)
    fig.what_to_see = (
        "how soon each curve rises and where it levels off, in return (left) and success (right)"
        + ("; the reference lines are what a controller or random actions get" if ceiling or floor else "")
        + "."
    )
    entries: dict[str, object] = {}  # label -> handle, each once (the IK controller's line is on both panels)
    for ax in (ax_r, ax_s):
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            entries.setdefault(label, handle)
    fig.legend(entries.values(), entries.keys(), loc="outside lower center", ncols=min(len(entries), 3), fontsize=9)
    if title:
        fig.suptitle(title)
    return fig


def seed_band(
    histories: list[History], field: str = "return", window: int = 100
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds of the ``window``-episode moving mean, and the 95% t-interval of that mean at each episode.

    Over a handful of seeds a t-interval (Student's t with seeds - 1 degrees of freedom) is the fair
    band; a percentile bootstrap of five values is too narrow.  Runs are cut to the shortest one.
    """
    if not histories:
        raise ValueError("no runs to summarise")
    n = min(len(h) for h in histories)
    rate = (0.0, 1.0) if field == "success" else None  # a success rate's band stays within 0-100 %
    return t_band(np.array([h.moving_mean(field, window)[:n] for h in histories]), bounds=rate)  # (seeds, episodes)


def band_curves(
    runs: Mapping[str, list[History]],
    window: int = 100,
    x: str = "episode",
    ceiling: float | None = None,
    title: str = "",
    ceiling_success: float | None = None,
) -> Figure:
    """Return and success rate per curve: the seed mean of the moving mean, with its 95% t-interval band.

    ``x="episode"`` or ``x="wall_time"`` (the seeds' mean wall-clock time at each episode).  The
    curves start at episode ``window``, the first full window; ``ceiling``/``ceiling_success`` as in
    :func:`learning_curves`.
    """
    if x not in ("episode", "wall_time"):
        raise ValueError(f"x must be 'episode' or 'wall_time', got {x!r}")
    fig = new_figure((10.0, 4.3))  # the legend below
    ax_r, ax_s = fig.subplots(1, 2)
    for k, (name, histories) in enumerate(runs.items()):
        n = min(len(h) for h in histories)
        xs = np.arange(1, n + 1) if x == "episode" else np.mean([h["wall_time"][:n] for h in histories], axis=0)
        full = slice(min(window, n) - 1, None)
        for ax, field, scale in ((ax_r, "return", 1.0), (ax_s, "success", 100.0)):
            mean, lo, hi = (v[full] for v in seed_band(histories, field, window))
            ax.plot(
                xs[full],
                scale * mean,
                **curve_style(k),
                lw=1.6,
                label=f"{name} ({len(histories)} seed{'s' if len(histories) != 1 else ''})",
            )
            ax.fill_between(xs[full], scale * lo, scale * hi, color=f"C{k}", alpha=0.2, lw=0)
    xlabel = "episode" if x == "episode" else "wall-clock seconds (mean over the seeds)"
    return _finish(fig, ax_r, ax_s, window, xlabel, title, ceiling, None, ceiling_success)
