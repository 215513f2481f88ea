"""Measures for elongated grains: gaps between outlines, not centres.

A grain is a rounded rectangle: a core rectangle ``length - 2 r`` by ``width - 2 r``
centred at ``(x, y)`` with its long axis at ``angle`` radians, dilated by ``r``. A disk
is the degenerate case ``length = width = 2 r`` (its core is a point), so the same
code serves both.

- :func:`surface_gaps`: the outline-to-outline gap of given pairs (negative: overlap,
  reported as ``-2 r``-bounded penetration of the cores' distance 0);
- :func:`nearest_by_surface`: each grain's nearest neighbour by that gap;
- :func:`touching_clusters` and :func:`cluster_size_counts`: connected groups of
  grains closer than a gap threshold, and how many groups there are of each size;
- :func:`outline_hits`: which grains' outlines meet an axis-aligned rectangle (an air
  jet's footprint), not merely which centres fall in it.

The distance between two convex polygons that do not intersect is the least
vertex-to-edge distance either way; intersection is tested on the separating axes
of the two rectangles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


class PlacedOutlines(NamedTuple):
    """Rounded rectangles (metres, radians); per-grain arrays or scalars broadcast."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    angle: NDArray[np.float64]
    length: NDArray[np.float64]
    width: NDArray[np.float64]
    radius: NDArray[np.float64]


def placed_outlines(
    x: ArrayLike,
    y: ArrayLike,
    angle: ArrayLike = 0.0,
    *,
    length: ArrayLike,
    width: ArrayLike,
    radius: ArrayLike,
) -> PlacedOutlines:
    """Checked :class:`PlacedOutlines`; disks: ``length = width = 2 radius``.

    Parameters
    ----------
    x, y : array_like
        The centres.
    angle : array_like
        The angles of the long axis, radians.
    length, width, radius : array_like
        The outlines' length, width and corner radius (one for all, or one each).

    Returns
    -------
    PlacedOutlines
        The outlines.

    Raises
    ------
    ValueError
        Values not finite, or not ``0 <= 2 radius <= width <= length``.
    """
    xa = np.asarray(x, dtype=np.float64).ravel()
    n = xa.size
    out = [xa] + [
        np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)).astype(np.float64)
        for v in (y, angle, length, width, radius)
    ]
    names = ("x", "y", "angle", "length", "width", "radius")
    for name, v in zip(names, out, strict=True):
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise ValueError(f"grains.{name} must be {n} finite numbers")
    g = PlacedOutlines(*out)
    if np.any(g.width > g.length) or np.any(g.radius < 0) or np.any(2 * g.radius > g.width):
        raise ValueError("grains need 0 <= 2 radius <= width <= length")
    return g


def cores(g: PlacedOutlines) -> NDArray[np.float64]:
    """Core rectangles, shape (n, 4, 2): corners counter-clockwise.

    Parameters
    ----------
    g : PlacedOutlines
        The outlines.

    Returns
    -------
    numpy.ndarray
        Shape (n, 4, 2), the corners.
    """
    a = 0.5 * g.length - g.radius
    b = 0.5 * g.width - g.radius
    c, s = np.cos(g.angle), np.sin(g.angle)
    local = np.stack(
        [
            np.stack([-a, -b], -1),
            np.stack([a, -b], -1),
            np.stack([a, b], -1),
            np.stack([-a, b], -1),
        ],
        axis=1,
    )  # (n, 4, 2)
    rx = local[..., 0] * c[:, None] - local[..., 1] * s[:, None] + g.x[:, None]
    ry = local[..., 0] * s[:, None] + local[..., 1] * c[:, None] + g.y[:, None]
    return np.stack([rx, ry], axis=-1)


def _point_segment(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distances from points ``p`` to segments ``a``-``b`` (broadcast over leading axes);
    a zero-length segment is its point."""
    p, a, b = np.broadcast_arrays(p, a, b)
    ab = b - a
    ap = p - a
    den = np.sum(ab * ab, axis=-1)
    t = np.clip(
        np.divide(np.sum(ap * ab, axis=-1), den, out=np.zeros_like(den), where=den > 0), 0, 1
    )
    d = ap - t[..., None] * ab
    return np.hypot(d[..., 0], d[..., 1])


def _overlap(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether convex quadrilaterals ``p[k]`` and ``q[k]`` (each (m, 4, 2)) intersect:
    no separating axis among the edge normals of both and the line of their centres
    (which separates the degenerate cores of disks, points, and of capsules, segments;
    an extra axis can only find a true separation)."""
    sep = np.zeros(p.shape[0], dtype=bool)
    axes = [
        np.stack(
            [-(poly[:, (k + 1) % 4] - poly[:, k])[:, 1], (poly[:, (k + 1) % 4] - poly[:, k])[:, 0]],
            -1,
        )
        for poly in (p, q)
        for k in range(4)
    ]
    axes.append(p.mean(axis=1) - q.mean(axis=1))
    for axis in axes:
        degenerate = np.hypot(axis[:, 0], axis[:, 1]) == 0
        pp = np.einsum("mvi,mi->mv", p, axis)
        qq = np.einsum("mvi,mi->mv", q, axis)
        gap = (pp.max(1) < qq.min(1)) | (qq.max(1) < pp.min(1))
        sep |= gap & ~degenerate
    return ~sep


def polygon_distance(p: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distances between convex quadrilaterals ``p[k]`` and ``q[k]`` (0 where they meet).

    Parameters
    ----------
    p, q : numpy.ndarray
        Convex quadrilaterals, shape (n, 4, 2).

    Returns
    -------
    numpy.ndarray
        Shape (n,), their distances.
    """
    pa, pb = p, np.roll(p, -1, axis=1)
    qa, qb = q, np.roll(q, -1, axis=1)
    d1 = _point_segment(p[:, :, None, :], qa[:, None, :, :], qb[:, None, :, :]).min(axis=(1, 2))
    d2 = _point_segment(q[:, :, None, :], pa[:, None, :, :], pb[:, None, :, :]).min(axis=(1, 2))
    d = np.minimum(d1, d2)
    return np.where(_overlap(p, q), 0.0, d)


def surface_gaps(g: PlacedOutlines, i: ArrayLike, j: ArrayLike) -> NDArray[np.float64]:
    """Outline-to-outline gaps of pairs ``(i[k], j[k])``: the cores' distance minus both
    radii (negative where the outlines overlap).

    Parameters
    ----------
    g : PlacedOutlines
        The outlines.
    i, j : array_like
        The pairs' indices.

    Returns
    -------
    numpy.ndarray
        The gap of each pair.
    """
    ia, ja = np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)
    c = cores(g)
    return polygon_distance(c[ia], c[ja]) - g.radius[ia] - g.radius[ja]


def _candidate_pairs(g: PlacedOutlines, max_gap: float) -> NDArray[np.int64]:
    reach = float(np.max(g.length)) + max_gap  # two half-lengths and the gap
    tree = cKDTree(np.column_stack([g.x, g.y]))
    return tree.query_pairs(reach, output_type="ndarray").astype(np.int64)


def nearest_by_surface(
    g: PlacedOutlines, max_gap: float
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Each grain's nearest neighbour by surface gap among those within ``max_gap``
    (index -1 and gap inf where there is none).

    Parameters
    ----------
    g : PlacedOutlines
        The outlines.
    max_gap : float
        The greatest gap searched.

    Returns
    -------
    tuple of numpy.ndarray
        Each grain's nearest neighbour's index and the gap to it.
    """
    n = g.x.size
    best = np.full(n, np.inf)
    who = np.full(n, -1, dtype=np.int64)
    pairs = _candidate_pairs(g, max_gap)
    if len(pairs):
        gap = surface_gaps(g, pairs[:, 0], pairs[:, 1])
        keep = gap <= max_gap
        for a, b in ((0, 1), (1, 0)):
            src, dst, gg = pairs[keep, a], pairs[keep, b], gap[keep]
            order = np.lexsort((gg, src))  # per source, the smallest gap first
            first = np.unique(src[order], return_index=True)[1]
            s, d, v = src[order][first], dst[order][first], gg[order][first]
            better = v < best[s]
            best[s[better]], who[s[better]] = v[better], d[better]
    return who, best


def touching_clusters(g: PlacedOutlines, gap_m: float) -> NDArray[np.int64]:
    """Cluster label of each grain: connected components of the pairs whose outlines are
    less than ``gap_m`` apart (a grain alone is its own cluster).

    Parameters
    ----------
    g : PlacedOutlines
        The outlines.
    gap_m : float
        The greatest gap at which two grains touch.

    Returns
    -------
    numpy.ndarray
        Each grain's label.
    """
    if not gap_m >= 0:
        raise ValueError(f"gap threshold {gap_m!r} must be >= 0")
    n = g.x.size
    pairs = _candidate_pairs(g, gap_m)
    if len(pairs):
        close = surface_gaps(g, pairs[:, 0], pairs[:, 1]) < gap_m
        pairs = pairs[close]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def cluster_size_counts(labels: ArrayLike) -> NDArray[np.int64]:
    """``counts[s]``: how many clusters have exactly ``s`` grains (``counts[0] = 0``).

    Parameters
    ----------
    labels : array_like
        Each grain's cluster label.

    Returns
    -------
    numpy.ndarray
        ``counts``, indexed by cluster size.
    """
    sizes = np.bincount(np.asarray(labels, dtype=np.int64))
    return np.bincount(sizes[sizes > 0])


def outline_hits(
    g: PlacedOutlines, x0: float, x1: float, y0: float, y1: float
) -> NDArray[np.bool_]:
    """PlacedOutlines whose outline meets the rectangle [x0, x1] x [y0, y1] (an air jet's
    footprint): the core's distance to it at most the grain's radius.

    Parameters
    ----------
    g : PlacedOutlines
        The outlines.
    x0, x1, y0, y1 : float
        The rectangle.

    Returns
    -------
    numpy.ndarray
        Shape (n,), whether each outline meets it.
    """
    rect = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    c = cores(g)
    d = polygon_distance(c, np.broadcast_to(rect, c.shape))
    return d <= g.radius


__all__ = [
    "PlacedOutlines",
    "cluster_size_counts",
    "cores",
    "nearest_by_surface",
    "outline_hits",
    "placed_outlines",
    "polygon_distance",
    "surface_gaps",
    "touching_clusters",
]
