"""What the pictures share: grains drawn to scale (or enlarged to stay visible), titles
that fit, and a colour per grain type."""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from matplotlib.collections import EllipseCollection
from matplotlib.figure import Figure
from numpy.typing import NDArray


def disks(
    ax: Any,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    d: float | NDArray[np.float64],
    color: Any = "tab:brown",
    min_px: float = 1.6,
    length: float | NDArray[np.float64] | None = None,
    angles: NDArray[np.float64] | None = None,
) -> bool:
    """Disks of diameter ``d`` in data units (or, with ``length``, ellipses ``length``
    x ``d`` turned by ``angles`` radians: rice), drawn at least ``min_px`` pixels wide
    so that grains stay visible on a whole-chute view. ``d``, ``length`` and ``color``
    may be given per grain (a mixture). Returns True when enlarged."""
    fig = ax.figure
    fig.canvas.draw()  # fix the axes' data-to-pixel scale
    px_per_m = abs(ax.transData.transform((1.0, 0.0))[0] - ax.transData.transform((0.0, 0.0))[0])
    least = min_px / px_per_m if px_per_m > 0 else 0.0
    dd = np.broadcast_to(np.asarray(d, dtype=np.float64), x.shape)
    size = np.maximum(dd, least)
    long = np.maximum(np.broadcast_to(length, x.shape), least) if length is not None else size
    turn = np.degrees(angles) if angles is not None and length is not None else np.zeros(x.size)
    ax.add_collection(
        EllipseCollection(
            long,
            size,
            turn,
            units="xy",
            offsets=np.column_stack([x, y]),
            offset_transform=ax.transData,
            facecolors=color,
            edgecolors="none",
        )
    )
    return bool(np.any(size > dd))


_COLOUR_WORDS = {"k": "black", "tab:red": "red", "tab:blue": "blue", "tab:green": "green"}


def fit_title(title: str, inches: float) -> str:
    """A title broken into lines that fit a figure ``inches`` wide at 10 points (about
    13 characters an inch), so that one or two chutes do not clip it."""
    return "\n".join(textwrap.wrap(title, width=max(20, int(13 * inches))))


def type_colours(fig: Figure, types: list[str]) -> NDArray[Any]:
    """Each grain's colour by its type's name, with the key in the figure's corner."""
    names = list(dict.fromkeys(types))
    palette = ["k", "tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple"]
    by_name = {n: palette[i % len(palette)] for i, n in enumerate(names)}
    fig.text(
        0.99,
        0.005,
        "  ".join(f"{n}: {_COLOUR_WORDS.get(by_name[n], by_name[n])}" for n in names),
        fontsize=8,
        ha="right",
    )
    return np.array([by_name[n] for n in types], dtype=object)
