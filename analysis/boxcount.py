"""Box counts and the discriminant of thesis App. C (docs/theory.md §4.2, (C.4)-(C.7)).

A grid of boxes over an image; s is the standard deviation of the counts per
box (C.4, with N - 1). Over D images (trials) the signal m is the mean of the
s_i (C.5) and the noise their spread (C.6, 1/D as in the thesis, or 1/(D - 1)
with ``ddof=1``). The discriminant between feeds A and B is
d = (m_A - m_B) / (noise_A + noise_B) (C.7): large and negative means A is the
more uniform feed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .patterns import Window, as_points, check_window


class BoxTiling(NamedTuple):
    """Boxes tiling a window exactly: ``nx`` across, ``ny`` along."""

    nx: int
    ny: int


class Signal(NamedTuple):
    """Signal and noise of the box-count standard deviation over D images."""

    m: float
    noise: float
    d_images: int


def tiling_for(window: Window, box_m: float) -> BoxTiling:
    """The grid of boxes closest to ``box_m`` on a side that tiles ``window``.

    Parameters
    ----------
    window : Window
        The image.
    box_m : float
        The wanted side of a box (m).

    Returns
    -------
    BoxTiling
        Whole numbers of boxes across and along.
    """
    w = check_window(window)
    if not box_m > 0:
        raise ValueError(f"box size {box_m!r} must be > 0")
    if box_m > w.width or box_m > w.height:
        raise ValueError(f"box size {box_m} is larger than the window ({w.width:g} x {w.height:g})")
    return BoxTiling(max(1, int(round(w.width / box_m))), max(1, int(round(w.height / box_m))))


def box_counts(points: ArrayLike, window: Window, grid: BoxTiling) -> NDArray[np.int64]:
    """Counts per box, shape (ny, nx); a point on an inner edge goes to the upper box.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Grain centres in ``window``.
    window : Window
        The image.
    grid : BoxTiling
        The boxes, from :func:`tiling_for`.

    Returns
    -------
    ndarray of int64, shape (ny, nx)
        The number of points in each box.
    """
    p, w = as_points(points, window, min_points=0)
    if grid.nx < 1 or grid.ny < 1 or grid.nx * grid.ny < 2:
        raise ValueError(f"grid {tuple(grid)} must have at least two boxes")
    # integer binning with bincount: an order of magnitude faster than histogram2d
    ix = np.minimum(((p[:, 0] - w.x0) * (grid.nx / w.width)).astype(np.int64), grid.nx - 1)
    iy = np.minimum(((p[:, 1] - w.y0) * (grid.ny / w.height)).astype(np.int64), grid.ny - 1)
    flat = np.bincount(iy * grid.nx + ix, minlength=grid.nx * grid.ny)
    return flat.reshape(grid.ny, grid.nx).astype(np.int64, copy=False)


def box_sd(counts: ArrayLike) -> float:
    """(C.4): the standard deviation of the counts, with N - 1.

    Parameters
    ----------
    counts : array_like
        Box counts of one image, any shape.

    Returns
    -------
    float
        Their sample standard deviation.
    """
    x = np.asarray(counts, dtype=np.float64).ravel()
    if x.size < 2:
        raise ValueError(f"need at least two boxes; got {x.size}")
    return float(np.std(x, ddof=1))


def signal(s_values: Sequence[float] | ArrayLike, *, ddof: int = 0) -> Signal:
    """(C.5)-(C.6): mean and spread of per-image s; ``ddof=0`` is the thesis's 1/D.

    Parameters
    ----------
    s_values : sequence of float
        The box-count standard deviation of each image.
    ddof : int
        0 for the thesis's ``1/D``; 1 for the sample spread.

    Returns
    -------
    Signal
        The mean ``m``, the spread ``noise`` and the number of images.
    """
    s = np.asarray(s_values, dtype=np.float64).ravel()
    if s.size < 1 + ddof or not np.all(np.isfinite(s)):
        raise ValueError(f"need at least {1 + ddof} finite per-image values; got {s.tolist()}")
    return Signal(float(np.mean(s)), float(np.std(s, ddof=ddof)), int(s.size))


def discriminant(a: Signal, b: Signal) -> float:
    """(C.7): d = (m_A - m_B) / (noise_A + noise_B); negative: A more uniform.

    Parameters
    ----------
    a, b : Signal
        The box-count signals of two feeds (:func:`signal`).

    Returns
    -------
    float
        The discriminant ``d``: beyond about 1 in size the two feeds differ.
    """
    noise = a.noise + b.noise
    if noise == 0:
        return 0.0 if a.m == b.m else float(np.copysign(np.inf, a.m - b.m))
    return (a.m - b.m) / noise


__all__ = [
    "BoxTiling",
    "Signal",
    "box_counts",
    "box_sd",
    "discriminant",
    "signal",
    "tiling_for",
]
