"""A figure without pyplot's global state that says in words what it shows: its alt text, for a screen reader.

Every figure the package draws is a :class:`WordedFigure` (made by :func:`new_figure`).  A notebook shows it as a
PNG image whose output carries :func:`alt_text` (``{"image/png": {"alt": ...}}``), which the web edition writes
as the image's ``alt``: its title, each panel's axes and their ranges, the curves named in its legends, and what
to look at, when the code that drew it said so (``fig.what_to_see``).
"""

from __future__ import annotations

import io
import re

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

MOST_TEXTS = 8
"""How many of a diagram's words (an axes without data: a table, a sketch) its alt text repeats at most."""


class WordedFigure(Figure):
    """A :class:`~matplotlib.figure.Figure` that a notebook shows with its alt text (:func:`alt_text`)."""

    what_to_see = ""
    """One or two sentences the code that drew the figure sets: what a reader should look at in it."""

    def _repr_mimebundle_(self, include=None, exclude=None) -> tuple[dict, dict]:
        """The PNG a notebook shows (cropped to what is drawn, as matplotlib's inline backend does) and its words."""
        png = io.BytesIO()
        self.savefig(png, format="png", bbox_inches="tight")
        return {"image/png": png.getvalue(), "text/plain": repr(self)}, {"image/png": {"alt": alt_text(self)}}


def show_with_words(shell) -> None:
    """Make an IPython ``shell`` show every matplotlib figure as a :class:`WordedFigure` shows itself (the web
    edition's kernels do: a figure a chapter makes with matplotlib's own ``Figure`` gets its words too)."""
    shell.display_formatter.mimebundle_formatter.for_type(Figure, lambda fig: WordedFigure._repr_mimebundle_(fig))


def new_figure(figsize: tuple[float, float], **kw) -> WordedFigure:
    """A :class:`WordedFigure` of ``figsize`` inches, laid out by matplotlib (``layout="constrained"`` unless ``kw``
    says otherwise), with its own canvas: no pyplot state."""
    fig = WordedFigure(figsize=figsize, **({"layout": "constrained"} | kw))
    FigureCanvasAgg(fig)
    return fig


def _words(text: str) -> str:
    """A label on one line, without TeX's marks (``$``, ``\\,``, the backslash of ``\\mu``)."""
    return " ".join(re.sub(r"\\[,;!]|[$\\{}]", " ", text).split())


def _axis(name: str, label: str, limits: tuple[float, float]) -> str:
    lo, hi = sorted(limits)
    return f"{name} axis{' ' + repr(_words(label)) if label else ''} from {lo:.3g} to {hi:.3g}"


def _panel(ax) -> str:
    """One axes in words: title, axes and ranges, the curves its legend names, or a diagram's first words."""
    title = next((_words(ax.get_title(loc)) for loc in ("center", "left", "right") if ax.get_title(loc)), "")
    head = f"'{title}'" if title else "untitled"
    if ax.tables:
        cells = ax.tables[0].get_celld()
        rows = sorted({r for r, _ in cells})
        text = ["; ".join(_words(cells[r, c].get_text().get_text()) for c in sorted(c for q, c in cells if q == r))
                for r in rows]  # fmt: skip
        return f"{head}: a table of {len(rows) - 1} rows: {' | '.join(text)}"
    if not ax.axison or not ax.has_data():
        texts = [_words(t.get_text()) for t in ax.texts if t.get_text().strip()][:MOST_TEXTS]
        what = "a diagram" if not ax.images else "an image"
        return f"{head}: {what}" + (f" labelled {'; '.join(texts)}" if texts else "")
    axes = [_axis("x", ax.get_xlabel(), ax.get_xlim()), _axis("y", ax.get_ylabel(), ax.get_ylim())]
    if hasattr(ax, "get_zlim"):
        axes.append(_axis("z", ax.get_zlabel(), ax.get_zlim()))
    names = [_words(n) for n in ax.get_legend_handles_labels()[1]]
    curves = f"; curves: {', '.join(dict.fromkeys(names))}" if names else ""
    return f"{head}: {', '.join(axes)}{curves}"


def alt_text(fig: Figure) -> str:
    """What ``fig`` shows, in words: its title, each panel (:func:`_panel`), its own legends, what to see."""
    title = _words(fig._suptitle.get_text()) if fig._suptitle is not None else ""
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]
    parts = [f"Figure{': ' + title if title else ''}, {len(panels)} panel{'s' if len(panels) != 1 else ''}."]
    parts += [f"Panel {k}, {_panel(ax)}." for k, ax in enumerate(panels, 1)]
    legends = [_words(t.get_text()) for legend in fig.legends for t in legend.get_texts()]
    if legends:
        parts.append(f"Legend: {', '.join(dict.fromkeys(legends))}.")
    if getattr(fig, "what_to_see", ""):
        parts.append(f"What to see: {fig.what_to_see}")
    return " ".join(parts)


DEUTERANOPIA = ((0.367322, 0.860646, -0.227968), (0.280085, 0.672501, 0.047413), (-0.011820, 0.042940, 0.968881))
"""Machado, Oliveira and Fernandes (2009): what a deuteranope sees of a colour, as a matrix on linear RGB."""
DISTINCT = 20.0
"""The CIE76 colour difference (ΔE in CIELAB) from which two curves' colours are told apart at a glance."""


def _linear(rgb) -> np.ndarray:
    c = np.asarray(rgb, dtype=float)[..., :3]
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _lab(linear: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of linear RGB."""
    xyz = linear @ np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]).T
    t = xyz / np.array([0.95047, 1.0, 1.08883])
    f = np.where(t > (6 / 29) ** 3, np.cbrt(t), t / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], axis=-1)


def seen_by_deuteranope(rgb) -> np.ndarray:
    """The CIELAB colour a deuteranope (no green cones) sees of sRGB ``rgb`` (values in [0, 1])."""
    return _lab(np.clip(_linear(rgb) @ np.array(DEUTERANOPIA).T, 0.0, 1.0))


def colour_only_pairs(fig: Figure) -> list[tuple[str, str]]:
    """The pairs of named curves in one panel of ``fig`` told apart by colour alone, and by colours a deuteranope
    confuses (:data:`DISTINCT`): same line style, same marker.  A figure readable without colour has none."""
    from matplotlib.colors import to_rgb

    pairs = []
    for ax in fig.axes:
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_") and ln.get_visible()]
        for k, a in enumerate(lines):
            for b in lines[k + 1 :]:
                same_look = (a.get_linestyle(), a.get_marker()) == (b.get_linestyle(), b.get_marker())
                seen = [seen_by_deuteranope(to_rgb(line.get_color())) for line in (a, b)]
                if same_look and float(np.linalg.norm(seen[0] - seen[1])) < DISTINCT:
                    pairs.append((a.get_label(), b.get_label()))
    return pairs
