"""Null models for finite grains: random placements that respect the grains' size.

A random (Poisson) feed of points is the null of the thesis's measures, but
real grains cannot overlap: a random non-overlapping feed has its nearest
neighbours pushed out to at least one diameter, so c rises above 0 with the
area coverage, and box counts at boxes of a few diameters are more even than
Poisson (Morisita's index below 1). :func:`hard_core_null` simulates random
non-overlapping placements of the same number of grains in the same window
(random sequential adsorption of disks of the grains' diameter) and reports
a statistic's mean and spread over them, so an observed value can be read
against what finite grains give by chance.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .patterns import Window, as_points, check_window
from .shapes import PlacedOutlines, cores, polygon_distance

#: Random sequential adsorption jams near 55% coverage in 2-D; beyond this it is refused.
MAX_COVERAGE = 0.45


def hard_core_pattern(
    n: int, window: Window, diameter: float, rng: np.random.Generator | int | None = None
) -> NDArray[np.float64]:
    """``n`` disk centres placed uniformly at random, no two closer than ``diameter``.

    Random sequential adsorption: each proposal is uniform in the window and
    kept if it overlaps no kept disk (checked on a grid of cells one diameter
    wide, so the cost is O(n)).

    Examples
    --------

    Parameters
    ----------
    n : int
        How many disks.
    window : Window
        Where to place them.
    diameter : float
        Their diameter.
    rng : numpy.random.Generator, int or None
        The draws, or their seed.

    Returns
    -------
    numpy.ndarray
        The centres, shape (n, 2).

    Raises
    ------
    ValueError
        ``n`` or ``diameter`` out of range, or the disks could not all be placed.

    >>> p = hard_core_pattern(200, Window(0, 0.1, 0, 0.1), 0.002, rng=1)
    >>> from scipy.spatial.distance import pdist
    >>> bool(pdist(p).min() >= 0.002)
    True
    """
    w = check_window(window)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise ValueError(f"n = {n!r} is not allowed: a whole number >= 0")
    if not (diameter > 0 and math.isfinite(diameter)):
        raise ValueError(f"diameter = {diameter!r} is not allowed: > 0 (metres)")
    coverage = n * math.pi * diameter**2 / 4 / w.area
    if coverage > MAX_COVERAGE:
        raise ValueError(
            f"{n} disks of {diameter} m cover {coverage:.0%} of the window: random "
            f"sequential adsorption cannot place them (at most {MAX_COVERAGE:.0%})"
        )
    gen = np.random.default_rng(rng)
    cells: dict[tuple[int, int], list[int]] = {}
    pts = np.empty((n, 2))
    d2 = diameter * diameter
    placed = tries = 0
    limit = 1000 * max(n, 1)
    while placed < n:
        batch = gen.uniform((w.x0, w.y0), (w.x1, w.y1), size=(max(16, n - placed), 2))
        for x, y in batch:
            tries += 1
            if tries > limit:
                raise ValueError(f"could not place {n} disks in {limit} tries")
            i, j = int((x - w.x0) // diameter), int((y - w.y0) // diameter)
            ok = True
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    for k in cells.get((i + di, j + dj), ()):
                        if (pts[k, 0] - x) ** 2 + (pts[k, 1] - y) ** 2 < d2:
                            ok = False
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                pts[placed] = (x, y)
                cells.setdefault((i, j), []).append(placed)
                placed += 1
                if placed == n:
                    break
    return pts


def _area(g: PlacedOutlines) -> NDArray[np.float64]:
    """Area of each rounded rectangle."""
    r = g.radius
    return g.length * g.width - (4.0 - math.pi) * r * r


def hard_core_grains(
    template: PlacedOutlines, window: Window, rng: np.random.Generator | int | None = None
) -> PlacedOutlines:
    """The template's grains (sizes, shapes and angles kept) at random places, no two
    outlines overlapping: random sequential adsorption in a random order.

    Each proposal is uniform in the window. Neighbours come from a grid of cells
    one grain length wide; a neighbour closer than the two half-widths overlaps,
    one further than the two half-diagonals cannot, and only the pairs between
    are measured exactly (:func:`analysis.shapes.polygon_distance`). For disks
    this is :func:`hard_core_pattern` with each grain's own diameter.

    Examples
    --------

    Parameters
    ----------
    template : PlacedOutlines
        The grains to place (their positions are ignored).
    window : Window
        Where to place them.
    rng : numpy.random.Generator, int or None
        The draws, or their seed.

    Returns
    -------
    PlacedOutlines
        The grains at their new places.

    Raises
    ------
    ValueError
        The grains cover too much of the window, or could not all be placed.

    >>> from analysis.shapes import placed_outlines, surface_gaps
    >>> t = placed_outlines(np.zeros(150), 0, 0.3, length=0.006, width=0.0025, radius=5e-4)
    >>> g = hard_core_grains(t, Window(0, 0.1, 0, 0.1), rng=1)
    >>> i, j = np.triu_indices(150, 1)
    >>> bool(surface_gaps(g, i, j).min() >= 0)
    True
    """
    w = check_window(window)
    n = template.x.size
    coverage = float(_area(template).sum()) / w.area
    if coverage > MAX_COVERAGE:
        raise ValueError(
            f"{n} grains cover {coverage:.0%} of the window: random sequential "
            f"adsorption cannot place them (at most {MAX_COVERAGE:.0%})"
        )
    gen = np.random.default_rng(rng)
    g = template._replace(x=np.zeros(n), y=np.zeros(n))
    shape = cores(g)  # core corners about each grain's own centre
    inner = 0.5 * g.width
    reach = 0.5 * np.hypot(g.length, g.width)
    cell = 2.0 * float(reach.max()) if n else 1.0
    cells: dict[tuple[int, int], list[int]] = {}
    xy = np.zeros((n, 2))
    tries, limit = 0, 1000 * max(n, 1)
    for k in gen.permutation(n):
        while True:
            tries += 1
            if tries > limit:
                raise ValueError(f"could not place {n} grains in {limit} tries")
            x, y = gen.uniform((w.x0, w.y0), (w.x1, w.y1))
            i, j = int((x - w.x0) // cell), int((y - w.y0) // cell)
            near = [
                m for di in (-1, 0, 1) for dj in (-1, 0, 1) for m in cells.get((i + di, j + dj), ())
            ]
            if near:
                nb = np.asarray(near)
                d = np.hypot(xy[nb, 0] - x, xy[nb, 1] - y)
                if np.any(d < inner[k] + inner[nb]):
                    continue
                amb = nb[d < reach[k] + reach[nb]]
                if amb.size:
                    mine = np.broadcast_to(shape[k] + (x, y), (amb.size, 4, 2))
                    theirs = shape[amb] + xy[amb][:, None, :]
                    gap = polygon_distance(mine, theirs) - g.radius[k] - g.radius[amb]
                    if np.any(gap < 0):
                        continue
            xy[k] = (x, y)
            cells.setdefault((i, j), []).append(int(k))
            break
    return g._replace(x=xy[:, 0].copy(), y=xy[:, 1].copy())


class NullSummary(NamedTuple):
    """A statistic against its hard-core null."""

    observed: float
    null_mean: float
    null_sd: float
    z: float
    """(observed - null_mean) / null_sd."""
    trials: int


def hard_core_nulls(
    points: ArrayLike,
    window: Window,
    diameter: float | PlacedOutlines,
    statistics: dict[str, Callable[[NDArray[np.float64], Window], float]],
    trials: int = 50,
    rng: np.random.Generator | int | None = 0,
) -> dict[str, NullSummary]:
    """Several statistics of ``points`` against the same random non-overlapping
    placements of as many (see :func:`hard_core_null`), keyed as ``statistics``.
    A statistic that is nan on any placement has a nan null (not a mean of the
    placements where it happens to be defined, which would be a different null).

    Parameters
    ----------
    points : array_like
        The observed centres, shape (n, 2).
    window : Window
        The rectangle they lie in.
    diameter : float or PlacedOutlines
        The disks' diameter, or the grains.
    statistics : dict
        Name to ``(points, window) -> float``.
    trials : int
        Random placements.
    rng : numpy.random.Generator, int or None
        The draws, or their seed.

    Returns
    -------
    dict
        Name to :class:`NullSummary`.
    """
    p, w = as_points(points, window)
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 2:
        raise ValueError(f"trials = {trials!r} is not allowed: a whole number >= 2")
    if isinstance(diameter, PlacedOutlines) and diameter.x.size != p.shape[0]:
        raise ValueError(f"{diameter.x.size} grains given for {p.shape[0]} points")
    gen = np.random.default_rng(rng)

    def pattern() -> NDArray[np.float64]:
        if isinstance(diameter, PlacedOutlines):
            g = hard_core_grains(diameter, w, gen)
            return np.column_stack([g.x, g.y])
        return hard_core_pattern(p.shape[0], w, diameter, gen)

    vals = np.array(
        [[f(q, w) for f in statistics.values()] for q in (pattern() for _ in range(trials))]
    )
    out = {}
    for k, (name, f) in enumerate(statistics.items()):
        v = vals[:, k]
        obs = float(f(p, w))
        mean, sd = float(v.mean()), float(v.std(ddof=1))
        out[name] = NullSummary(obs, mean, sd, (obs - mean) / sd if sd > 0 else math.nan, trials)
    return out


def hard_core_null(
    points: ArrayLike,
    window: Window,
    diameter: float | PlacedOutlines,
    statistic: Callable[[NDArray[np.float64], Window], float],
    trials: int = 50,
    rng: np.random.Generator | int | None = 0,
) -> NullSummary:
    """``statistic`` of ``points`` against random non-overlapping placements of as many.

    ``diameter``: disks of one diameter, or the grains themselves (their shapes,
    sizes and angles, in the order of ``points``) placed by :func:`hard_core_grains`;
    the statistic sees the centres.

    Examples
    --------

    Parameters
    ----------
    points : array_like
        The observed centres, shape (n, 2).
    window : Window
        The rectangle they lie in.
    diameter : float or PlacedOutlines
        The disks' diameter, or the grains.
    statistic : callable
        ``(points, window) -> float``.
    trials : int
        Random placements.
    rng : numpy.random.Generator, int or None
        The draws, or their seed.

    Returns
    -------
    NullSummary
        The observed value, the placements' mean and standard deviation, the z-score and
        the number of placements.

    >>> from analysis.nearest import kaplan_meier
    >>> w = Window(0, 0.05, 0, 0.05)
    >>> obs = hard_core_pattern(300, w, 0.002, rng=5)
    >>> s = hard_core_null(obs, w, 0.002, lambda p, w: kaplan_meier(p, w).c, trials=30)
    >>> s.null_mean > 0.1 and abs(s.z) < 4
    True
    """
    return hard_core_nulls(points, window, diameter, {"s": statistic}, trials, rng)["s"]


__all__ = [
    "NullSummary",
    "hard_core_grains",
    "hard_core_null",
    "hard_core_nulls",
    "hard_core_pattern",
]
