"""Plots of training runs: learning curves with the paper's 100-episode smoothing, and success rates."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twolink_edu.algos.common import History


def learning_curves(
    runs: Mapping[str, History],
    window: int = 100,
    ceiling: float | None = None,
    floor: float | None = None,
    title: str = "",
) -> Figure:
    """Episode return (faint: each episode; bold: the ``window``-episode moving mean) and the success rate.

    ``ceiling`` and ``floor`` draw reference lines (e.g. the IK controller's and random actions'
    mean return on the evaluation set).
    """
    fig = Figure(figsize=(10.0, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax_r, ax_s = fig.subplots(1, 2)
    for k, (name, history) in enumerate(runs.items()):
        color = f"C{k}"
        episodes = np.arange(1, len(history) + 1)
        ax_r.plot(episodes, history["return"], color=color, alpha=0.15, lw=0.6)
        ax_r.plot(episodes, history.moving_mean("return", window), color=color, lw=1.8, label=name)
        ax_s.plot(episodes, 100 * history.moving_mean("success", window), color=color, lw=1.8, label=name)
    for value, name, style in ((ceiling, "IK controller", "--"), (floor, "random actions", ":")):
        if value is not None:
            ax_r.axhline(value, color="k", ls=style, lw=1, label=name)
    ax_r.set_xlabel("episode")
    ax_r.set_ylabel(f"return ({window}-episode mean)")
    ax_s.set_xlabel("episode")
    ax_s.set_ylabel(f"success rate, % ({window}-episode mean)")
    ax_s.set_ylim(-2, 102)
    ax_r.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return fig
