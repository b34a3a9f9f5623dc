"""The book's figures by name, and the function that draws each, read without importing matplotlib.

``twolink-edu --help`` and the figure names it accepts come from here, so that the command line
starts without loading the figure code; :mod:`~twolink_edu.book.figures` builds its tables from
the same entries.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

DRAWN: dict[str, str] = {
    "fig1": "fig_diagrams:figure_1",
    "fig2": "fig_noise:figure_2",
    "fig3": "fig_diagrams:figure_3",
    "table1": "fig_arm:table_1",
    "fig4": "fig_arm:figure_4",
    "fig4_alpha3d": "fig_arm:alpha_erratum_3d",
    "fig5": "fig_arm:figure_5",
    "ch03_physics": "fig_physics:physics_comparison",
    "ch03_torque": "fig_physics:torque_threshold",
    "ch06_parallel": "fig_diagrams:parallel_designs",
}
"""Everything ``twolink-edu reproduce`` draws without training: name -> ``module:function`` in ``twolink_edu.book``."""

FROM_RUNS: dict[str, str] = {
    "fig6": "fig_results:figure_6",
    "fig7": "fig_results:figure_7",
    "ablation": "fig_results:figure_7_ablations",
    "sound": "fig_results:figure_sound",
    "mismatch": "fig_results:figure_applicability",
    "fig6_3d": "fig_results:figure_6_3d",
    "fig7_3d": "fig_results:figure_7_3d",
}
"""The figures drawn from stored experiment runs (``figure(results_dir=...)``), by experiment name."""


def drawing(target: str) -> Callable:
    """The function a ``module:function`` entry names."""
    module, function = target.split(":")
    return getattr(importlib.import_module(f"twolink_edu.book.{module}"), function)
