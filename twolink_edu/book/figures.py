"""The paper's figures and Table 1, and the chapters' own, by name (what ``twolink-edu reproduce`` draws).

Every function returns a new :class:`matplotlib.figure.Figure` (no pyplot state), which a
notebook displays as is; :func:`~twolink_edu.book.canvas.save_figure` writes PNG and PDF files.
"""

from __future__ import annotations

from collections.abc import Callable

from matplotlib.figure import Figure

from twolink_edu.book.canvas import save_figure
from twolink_edu.book.catalogue import DRAWN, FROM_RUNS, drawing
from twolink_edu.book.fig_arm import alpha_erratum_3d, figure_4, figure_5, table_1
from twolink_edu.book.fig_diagrams import figure_1, figure_3, parallel_designs
from twolink_edu.book.fig_noise import figure_2
from twolink_edu.book.fig_physics import WEAK_TORQUE, physics_comparison, torque_threshold
from twolink_edu.book.fig_results import (
    figure_6,
    figure_6_3d,
    figure_7,
    figure_7_3d,
    figure_7_ablations,
    figure_applicability,
    figure_sound,
)

FIGURES: dict[str, Callable[[], Figure]] = {name: drawing(target) for name, target in DRAWN.items()}
"""Everything ``twolink-edu reproduce`` draws without training, by name."""

EXPERIMENT_FIGURES: dict[str, Callable[..., Figure]] = {name: drawing(target) for name, target in FROM_RUNS.items()}
"""The figures drawn from stored experiment runs (``figure(results_dir=...)``), by experiment name."""

__all__ = ["EXPERIMENT_FIGURES", "FIGURES", "WEAK_TORQUE", "alpha_erratum_3d", "figure_1", "figure_2", "figure_3",
           "figure_4", "figure_5", "figure_6", "figure_6_3d", "figure_7", "figure_7_3d", "figure_7_ablations",
           "figure_applicability", "figure_sound",
           "parallel_designs", "physics_comparison", "save_figure", "table_1", "torque_threshold"]  # fmt: skip
