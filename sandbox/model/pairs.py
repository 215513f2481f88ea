"""The pairs of points closer than a distance, binned on a grid: the neighbour search
of the adaptive step (:mod:`sandbox.model.step`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

GRID_CELLS_PER_POINT = 16
""":func:`close_pairs` bins the points on a grid unless it would have more than this
many cells per point (a few grains far apart), when a k-d tree finds the pairs."""


def close_pairs(pos: NDArray[np.float64], r: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Every pair ``i < j`` of the points ``pos`` (n, 2) with
    ``dx*dx + dy*dy <= r*r``, as two index arrays (in no particular order).

    The points are binned on a grid of cells a hair wider than ``r``, and each point is
    paired with the later points of its own cell and every point of four of its
    neighbour cells (right, and the three above), so that each pair of neighbour cells
    is looked at once. On the 3500 grains of a full chute, where most cells hold one,
    it takes 0.48 ms against 1.25 ms for ``cKDTree.query_pairs``. A sprawling grid falls
    back on the tree, whose pairs pass the same test."""
    n = len(pos)
    if n < 2:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    x, y = np.ascontiguousarray(pos[:, 0]), np.ascontiguousarray(pos[:, 1])
    # cells a hair wider than r, so that rounding never puts a pair two cells apart
    per_m = 1.0 / (r * (1.0 + 1e-9))
    cx = ((x - x.min()) * per_m).astype(np.int64)
    cy = ((y - y.min()) * per_m).astype(np.int64)
    nx = int(cx.max()) + 3  # an empty column on each side: no wrap at dx = +-1
    ny = int(cy.max()) + 2  # and an empty row on top
    if nx * ny > GRID_CELLS_PER_POINT * n + 4096:
        found = cKDTree(pos).query_pairs(r * (1.0 + 1e-9), output_type="ndarray")
        i, j = found[:, 0].astype(np.intp), found[:, 1].astype(np.intp)
    else:
        key = cy * nx + cx + 1
        order = np.argsort(key)
        first = np.zeros(nx * ny + 1, dtype=np.int64)  # where each cell starts in order
        np.cumsum(np.bincount(key, minlength=nx * ny), out=first[1:])
        near = key[order][None, :] + np.array([0, 1, nx - 1, nx, nx + 1])[:, None]
        lo, hi = first[near], first[near + 1]
        lo[0] = np.arange(1, n + 1)  # own cell: the points after this one
        lo, hi = lo.ravel(), hi.ravel()
        count = hi - lo
        i = np.repeat(np.tile(order, 5), count)
        j = order[np.arange(i.size) + np.repeat(lo - (np.cumsum(count) - count), count)]
    dx, dy = x[j] - x[i], y[j] - y[i]
    keep = dx * dx + dy * dy <= r * r
    i, j = i[keep], j[keep]
    return np.minimum(i, j), np.maximum(i, j)
