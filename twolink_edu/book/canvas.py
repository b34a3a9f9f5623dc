"""A new figure without pyplot's global state, and saving one atomically."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from twolink_edu.files import atomic_write


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A :class:`~matplotlib.figure.Figure` of ``figsize`` inches, laid out by matplotlib, that a notebook shows."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, name: str, out_dir: str | Path, formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """Write ``fig`` as ``out_dir/name.<fmt>`` for each format, atomically (temp file, then rename)."""
    return [
        atomic_write(Path(out_dir) / f"{name}.{fmt}", lambda f, fmt=fmt: fig.savefig(f, format=fmt, dpi=150))
        for fmt in formats
    ]
