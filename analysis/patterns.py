"""Point patterns in rectangular windows: the one input normaliser.

Every statistic takes ``points`` of shape (n, 2) and a :class:`Window`, and
calls :func:`as_points` so that bad input (wrong shape, NaNs, points outside
the window, a zero-area window) fails with a message saying what it got.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Window(NamedTuple):
    """An axis-aligned rectangle ``[x0, x1] x [y0, y1]`` (metres)."""

    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.width * self.height


def check_window(window: Window) -> Window:
    """Return ``window`` as floats, refusing NaN, infinite or empty rectangles.

    Parameters
    ----------
    window : Window
        A rectangle ``x0, x1, y0, y1``.

    Returns
    -------
    Window
        The same, as floats.

    Raises
    ------
    ValueError
        A bound not finite, or ``x1 <= x0`` or ``y1 <= y0``.
    """
    w = Window(*(float(v) for v in window))
    if not all(np.isfinite(w)) or w.width <= 0 or w.height <= 0:
        raise ValueError(f"window {tuple(window)} must be finite with x1 > x0 and y1 > y0")
    return w


def as_points(
    points: ArrayLike, window: Window, *, min_points: int = 2
) -> tuple[NDArray[np.float64], Window]:
    """Validate a point pattern: shape (n, 2), finite, inside ``window``.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Centres ``x, y`` (metres).
    window : Window
        The observation window they must lie in.
    min_points : int
        The fewest points allowed.

    Returns
    -------
    points : ndarray, shape (n, 2)
        The points as float64.
    window : Window
        ``window``, unchanged.

    Raises
    ------
    ValueError
        For a wrong shape, a non-finite value, a point outside the window or too few
        points.
    """
    w = check_window(window)
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2); got shape {p.shape}")
    if p.shape[0] < min_points:
        raise ValueError(f"need at least {min_points} points; got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"points contain {int(np.sum(~np.isfinite(p)))} NaN or infinite values")
    outside = (p[:, 0] < w.x0) | (p[:, 0] > w.x1) | (p[:, 1] < w.y0) | (p[:, 1] > w.y1)
    if outside.any():
        first = p[np.argmax(outside)]
        raise ValueError(
            f"{int(outside.sum())} points lie outside the window {tuple(w)}, e.g. {tuple(first)}"
        )
    return p, w


__all__ = [
    "Window",
    "as_points",
    "check_window",
]
