"""A new figure without pyplot's global state (one that says what it shows: :mod:`twolink_edu.figure`), and saving
one atomically."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from twolink_edu.figure import new_figure
from twolink_edu.files import own_folder, write_owned

__all__ = ["new_figure", "save_figure"]


def save_figure(fig: Figure, name: str, out_dir: str | Path, formats: tuple[str, ...] = ("png", "pdf")) -> list[Path]:
    """Write ``fig`` as ``out_dir/name.<fmt>`` for each format, atomically (temp file, then rename).

    ``out_dir`` is a folder of figures twolink-edu made, or a new or empty one
    (:func:`~twolink_edu.files.own_folder`); a file there is replaced only if an earlier call wrote it and it has
    not changed since (:func:`~twolink_edu.files.write_owned`).
    """
    folder = own_folder(out_dir, "figures")
    return [
        write_owned(folder, f"{name}.{fmt}", lambda f, fmt=fmt: fig.savefig(f, format=fmt, dpi=150)) for fmt in formats
    ]
