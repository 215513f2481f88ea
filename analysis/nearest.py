"""The nearest-neighbour statistic c of thesis App. C (REFERENCE.md (C.1)).

c = 2 sqrt(N_A) (r - 1 / (2 sqrt(N_A))), with N_A the number of points per
unit area of the image window and r the mean nearest-neighbour distance: the
Clark-Evans ratio R = 2 sqrt(N_A) r minus one. Poisson: c = 0; square
lattice: c = 1; clustered: c < 0. This is the thesis's naive form, without an
edge correction.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from .patterns import Window, as_points


class NearestNeighbour(NamedTuple):
    """The statistic of one image."""

    n: int
    intensity: float
    """Points per unit area of the window, N_A."""
    mean_distance: float
    """Mean nearest-neighbour distance r."""
    c: float
    """(C.1): Clark-Evans R - 1."""


def nearest_neighbour(points: ArrayLike, window: Window) -> NearestNeighbour:
    """Naive nearest-neighbour statistic of ``points`` (shape (n, 2)) in ``window``.

    Examples
    --------
    A 10 x 10 square lattice in the unit square it tiles: r = 1/sqrt(N_A), c = 1.

    >>> g = (np.arange(10) + 0.5) / 10
    >>> pts = np.column_stack([np.repeat(g, 10), np.tile(g, 10)])
    >>> round(nearest_neighbour(pts, Window(0, 1, 0, 1)).c, 12)
    1.0
    """
    p, w = as_points(points, window)
    dist, _ = cKDTree(p).query(p, k=2)
    r = float(np.mean(dist[:, 1]))
    lam = p.shape[0] / w.area
    # thesis (C.1)
    c = 2.0 * np.sqrt(lam) * (r - 1.0 / (2.0 * np.sqrt(lam)))
    return NearestNeighbour(p.shape[0], lam, r, float(c))
