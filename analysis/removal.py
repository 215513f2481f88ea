"""Removal: how much of a defect's own outline its jet footprint covers.

The collateral count (:mod:`analysis.ejection`) says which good grains a defect's jet
footprint reaches; it is one side of an ejector's performance. The other is whether
the defect itself is blown out: a shorter valve opening or a narrower valve always
loses fewer good grains, and removes fewer defects. The rule used here: a defect is
**removed** when the footprint covers at least ``removal_threshold`` of its outline's
area (default one half), with the footprint as the collateral count draws it (the same
valves, open time and timing error). The areas are exact for disks (closed form) and
for rounded rectangles to the precision of their outline polygon
(:data:`ARC_POINTS` points a corner; the area is within ``1e-3`` relative).

- :func:`disk_rect_area`: the area of disks inside rectangles, closed form;
- :func:`outline_polygons` and :func:`clipped_area`: rounded rectangles as convex
  polygons, and the area of each inside a rectangle (clipped on the four sides);
- :func:`covered_fraction`: the share of each grain's outline its own footprint covers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .shapes import PlacedOutlines, cores

ARC_POINTS = 12
"""Points on each rounded corner of a grain's outline polygon."""


def _quarter(r: float, ex: NDArray[np.float64], ey: NDArray[np.float64]) -> NDArray[np.float64]:
    """Area of the quarter disk of radius ``r`` (centre at the origin, first quadrant)
    inside ``[0, ex] x [0, ey]`` (``ex, ey >= 0``)."""

    def prim(u: NDArray[np.float64]) -> NDArray[np.float64]:  # integral of sqrt(r^2 - u^2)
        u = np.clip(u, 0.0, r)
        return 0.5 * (u * np.sqrt(np.maximum(r * r - u * u, 0.0)) + r * r * np.arcsin(u / r))

    ex, ey = np.clip(ex, 0.0, r), np.clip(ey, 0.0, r)
    us = np.sqrt(np.maximum(r * r - ey * ey, 0.0))  # where the circle crosses y = ey
    flat = np.minimum(ex, us) * ey
    return flat + np.where(ex > us, prim(ex) - prim(us), 0.0)


def disk_rect_area(
    centres: NDArray[np.float64], r: float, rects: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Area of each disk (``centres`` (n, 2), radius ``r``) inside its rectangle
    ``x0, x1, y0, y1`` (``rects`` (n, 4)): the sum over the disk's four quadrants of a
    quarter disk inside a rectangle, each by inclusion-exclusion of its corners.

    Parameters
    ----------
    centres : numpy.ndarray
        The disks' centres, shape (n, 2).
    r : float
        Their radius.
    rects : numpy.ndarray
        Rectangles, shape (n, 4): ``x0, x1, y0, y1``.

    Returns
    -------
    numpy.ndarray
        Shape (n,), each disk's area inside its rectangle.

    Examples
    --------
    >>> import math
    >>> a = disk_rect_area(np.array([[0.0, 0.0]]), 1.0, np.array([[-2.0, 2.0, 0.0, 2.0]]))
    >>> bool(abs(a[0] - math.pi / 2) < 1e-12)
    True
    """
    if r <= 0:
        return np.zeros(len(centres))
    total = np.zeros(len(centres))
    for sx in (1.0, -1.0):
        u = np.sort(sx * (rects[:, 0:2] - centres[:, 0:1]), axis=1).clip(0.0, None)
        for sy in (1.0, -1.0):
            v = np.sort(sy * (rects[:, 2:4] - centres[:, 1:2]), axis=1).clip(0.0, None)
            total += (
                _quarter(r, u[:, 1], v[:, 1])
                - _quarter(r, u[:, 0], v[:, 1])
                - _quarter(r, u[:, 1], v[:, 0])
                + _quarter(r, u[:, 0], v[:, 0])
            )
    return total


def outline_polygons(g: PlacedOutlines, arc_points: int = ARC_POINTS) -> NDArray[np.float64]:
    """Each rounded rectangle as a convex polygon inscribed in it, counter-clockwise,
    shape (n, 4 * arc_points, 2): its core's corners, each with its quarter circle.

    Parameters
    ----------
    g : PlacedOutlines
        The outlines at their positions and angles.
    arc_points : int
        Points on each corner's quarter circle.

    Returns
    -------
    numpy.ndarray
        The polygons, shape (n, 4 * arc_points, 2).
    """
    corner = cores(g)  # (n, 4, 2), counter-clockwise from (-a, -b)
    phi = np.linspace(0.0, 0.5 * np.pi, arc_points)
    starts = np.pi + 0.5 * np.pi * np.arange(4)  # (-,-): 180-270 deg, then on
    ang = g.angle[:, None, None] + starts[None, :, None] + phi[None, None, :]  # (n, 4, m)
    r = g.radius[:, None, None]
    x = corner[:, :, 0:1] + r * np.cos(ang)
    y = corner[:, :, 1:2] + r * np.sin(ang)
    return np.stack([x, y], axis=-1).reshape(len(g.x), 4 * arc_points, 2)


def polygon_area(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """Shoelace areas of polygons (n, v, 2), counter-clockwise (repeated points add 0).

    Parameters
    ----------
    poly : numpy.ndarray
        Polygons, shape (n, v, 2).

    Returns
    -------
    numpy.ndarray
        Shape (n,), their areas.
    """
    x, y = poly[..., 0], poly[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)


def _clip(poly: NDArray[np.float64], axis: int, bound: NDArray[np.float64], keep_below: bool):
    """Convex polygons (n, v, 2) cut to ``coord <= bound`` (or ``>=``), one
    Sutherland-Hodgman pass for all of them; an emptied polygon is all zeros."""
    n, v, _ = poly.shape
    s = poly[..., axis] - bound[:, None]
    inside = s <= 0 if keep_below else s >= 0
    nxt = np.roll(poly, -1, axis=1)
    s_next = np.roll(s, -1, axis=1)
    crosses = inside != np.roll(inside, -1, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(crosses, s / (s - s_next), 0.0)
    cut = poly + t[..., None] * (nxt - poly)
    cand = np.stack([poly, cut], axis=2).reshape(n, 2 * v, 2)
    valid = np.stack([inside, crosses], axis=2).reshape(n, 2 * v)
    order = np.argsort(~valid, axis=1, kind="stable")  # kept vertices first, in order
    cand = np.take_along_axis(cand, order[..., None], axis=1)
    count = valid.sum(axis=1)
    width = max(int(count.max(initial=0)), 1)
    cand = cand[:, :width]
    slot = np.minimum(np.arange(width)[None, :], np.maximum(count - 1, 0)[:, None])
    out = np.take_along_axis(cand, slot[..., None], axis=1)  # pad with the last vertex
    out[count == 0] = 0.0
    return out


def clipped_area(poly: NDArray[np.float64], rects: NDArray[np.float64]) -> NDArray[np.float64]:
    """Area of each convex polygon (n, v, 2) inside its rectangle ``x0, x1, y0, y1``.

    Parameters
    ----------
    poly : numpy.ndarray
        Convex polygons, shape (n, v, 2), counter-clockwise.
    rects : numpy.ndarray
        Rectangles, shape (n, 4): ``x0, x1, y0, y1``.

    Returns
    -------
    numpy.ndarray
        Shape (n,), the area of each polygon inside its rectangle.

    Examples
    --------
    >>> square = np.array([[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]])
    >>> float(clipped_area(square, np.array([[1.0, 3.0, -1.0, 0.5]]))[0])
    0.5
    """
    out = _clip(poly, 0, rects[:, 0], keep_below=False)
    out = _clip(out, 0, rects[:, 1], keep_below=True)
    out = _clip(out, 1, rects[:, 2], keep_below=False)
    out = _clip(out, 1, rects[:, 3], keep_below=True)
    return np.maximum(polygon_area(out), 0.0)


def covered_fraction(
    rects: NDArray[np.float64],
    points: NDArray[np.float64],
    radius_m: float,
    outlines: PlacedOutlines | None = None,
) -> NDArray[np.float64]:
    """The share of grain ``i``'s outline area inside footprint ``rects[i]`` (disks of
    ``radius_m`` at ``points``, or the rounded rectangles ``outlines``); a grain of no
    area counts as covered when its centre is inside.

    Parameters
    ----------
    rects : numpy.ndarray
        The footprints, shape (n, 4): ``x0, x1, y0, y1`` in metres.
    points : numpy.ndarray
        The grains' centres, shape (n, 2).
    radius_m : float
        The disks' radius (used without ``outlines``).
    outlines : PlacedOutlines or None
        Rice outlines at the grains' positions and angles; None for disks.

    Returns
    -------
    numpy.ndarray
        Shape (n,), each fraction in [0, 1].
    """
    if outlines is None:
        if radius_m <= 0:
            inside = (
                (rects[:, 0] <= points[:, 0])
                & (points[:, 0] <= rects[:, 1])
                & (rects[:, 2] <= points[:, 1])
                & (points[:, 1] <= rects[:, 3])
            )
            return inside.astype(np.float64)
        disk = np.pi * radius_m * radius_m
        return np.clip(disk_rect_area(points, radius_m, rects) / disk, 0.0, 1.0)
    poly = outline_polygons(outlines)
    return np.clip(clipped_area(poly, rects) / polygon_area(poly), 0.0, 1.0)


__all__ = [
    "ARC_POINTS",
    "clipped_area",
    "covered_fraction",
    "disk_rect_area",
    "outline_polygons",
    "polygon_area",
]
