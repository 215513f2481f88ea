"""The nearest-neighbour statistic c of thesis App. C (docs/theory.md §4.1, (C.1)).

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

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Centres in ``window``.
    window : Window
        The observation window.

    Returns
    -------
    NearestNeighbour
        The mean nearest-neighbour distance, its value for a random pattern and ``c``.

    Examples
    --------
    A 10 x 10 square lattice in the unit square it tiles: r = 1/sqrt(N_A), c = 1.

    >>> g = (np.arange(10) + 0.5) / 10
    >>> pts = np.column_stack([np.repeat(g, 10), np.tile(g, 10)])
    >>> round(nearest_neighbour(pts, Window(0, 1, 0, 1)).c, 12)
    1.0
    """
    p, w = as_points(points, window)
    # the query splits over all cores; each point's result is the same either way
    dist, _ = cKDTree(p, balanced_tree=False, compact_nodes=False).query(p, k=2, workers=-1)
    r = float(np.mean(dist[:, 1]))
    lam = p.shape[0] / w.area
    # thesis (C.1)
    c = 2.0 * np.sqrt(lam) * (r - 1.0 / (2.0 * np.sqrt(lam)))
    return NearestNeighbour(p.shape[0], lam, r, float(c))


class CorrectedNearestNeighbour(NamedTuple):
    """The statistic against its edge-corrected expectation under complete randomness."""

    n: int
    mean_distance: float
    expected: float
    """E[r] for a Poisson pattern of the same n in the same window."""
    se: float
    """Standard error of r for that Poisson pattern."""
    c: float
    """r / E[r] - 1: 0 for a random pattern in this window, < 0 clustered."""
    z: float
    """(r - E[r]) / se: approximately standard normal for a random pattern."""


def donnelly(points: ArrayLike, window: Window) -> CorrectedNearestNeighbour:
    """Nearest-neighbour statistic with Donnelly's (1978) edge correction.

    For n Poisson points in a rectangle of area A and perimeter P,
    E[r] = 0.5 sqrt(A/n) + (0.0514 + 0.041/sqrt(n)) P/n and
    Var[r] = 0.0703 A/n^2 + 0.037 P sqrt(A/n^5): the naive c of (C.1) reads
    positive for a random feed because points near the edges lose neighbours
    outside the window. The correction holds for rectangles and n >= 7.

    Examples
    --------

    Parameters
    ----------
    points : array_like
        Points, shape (n, 2).
    window : Window
        The rectangle they lie in.

    Returns
    -------
    CorrectedNearestNeighbour
        The mean nearest-neighbour distance, its edge-corrected expectation and standard
        error for a random pattern, c and its z-score.

    >>> rng = np.random.default_rng(0)
    >>> w = Window(0, 1, 0, 1)
    >>> r = donnelly(rng.uniform(0, 1, (10000, 2)), w)
    >>> abs(r.z) < 4
    True
    """
    p, w = as_points(points, window, min_points=7)
    n = p.shape[0]
    r = nearest_neighbour(p, w).mean_distance  # checks the input again: cheap next to the tree
    area, perim = w.area, 2.0 * (w.width + w.height)
    expected = 0.5 * np.sqrt(area / n) + (0.0514 + 0.041 / np.sqrt(n)) * perim / n
    se = np.sqrt(0.0703 * area / n**2 + 0.037 * perim * np.sqrt(area / n**5))
    return CorrectedNearestNeighbour(
        n, r, float(expected), float(se), float(r / expected - 1.0), float((r - expected) / se)
    )


class EdgeCorrected(NamedTuple):
    """A nearest-neighbour statistic whose edge bias is removed by the data alone."""

    n: int
    used: int
    """Points that enter the estimate (inner points, or uncensored distances)."""
    mean_distance: float
    c: float
    """2 sqrt(N_A) r - 1 as in (C.1), r from the corrected estimate."""
    se: float
    """Standard error of c for a Poisson pattern: 0.5227 / sqrt(used) (Clark-Evans)."""


# Clark & Evans (1954): sd of the mean NN distance of n Poisson points is 0.26136 / sqrt(n lam)
_CE_SD = 2 * 0.26136


def _distances(p: np.ndarray, w: Window) -> tuple[np.ndarray, np.ndarray]:
    dist, _ = cKDTree(p, balanced_tree=False, compact_nodes=False).query(p, k=2, workers=-1)
    edge = np.minimum.reduce([p[:, 0] - w.x0, w.x1 - p[:, 0], p[:, 1] - w.y0, w.y1 - p[:, 1]])
    return dist[:, 1], edge


def guard_corrected(points: ArrayLike, window: Window, guard: float | None = None) -> EdgeCorrected:
    """The border ("guard area", minus-sampling) form of c.

    Only points at least ``guard`` from every edge are reference points; their
    nearest neighbours are searched among all points. The default guard is the
    distance a Poisson point's nearest neighbour exceeds with probability 1e-3,
    ``sqrt(ln 1000 / (pi N_A))``, so an inner point's neighbour is almost never
    outside the window. N_A is the whole window's intensity.

    Examples
    --------

    Parameters
    ----------
    points : array_like
        Points, shape (n, 2).
    window : Window
        The rectangle they lie in.
    guard : float or None
        The guard's width; None for the default.

    Returns
    -------
    EdgeCorrected
        c and its standard error, from the reference points (``used`` of them).

    >>> g = (np.arange(20) + 0.5) / 20
    >>> pts = np.column_stack([np.repeat(g, 20), np.tile(g, 20)])
    >>> round(guard_corrected(pts, Window(0, 1, 0, 1)).c, 12)
    1.0
    """
    p, w = as_points(points, window)
    lam = p.shape[0] / w.area
    g = float(np.sqrt(np.log(1000.0) / (np.pi * lam))) if guard is None else float(guard)
    if not (g >= 0):
        raise ValueError(f"guard = {guard!r} is not allowed: a distance >= 0")
    d, edge = _distances(p, w)
    inner = edge >= g
    m = int(inner.sum())
    if m == 0:
        raise ValueError(
            f"no point lies {g:.3g} or more from the edges of window {tuple(w)}: "
            "the window is too narrow for a guard correction"
        )
    r = float(d[inner].mean())
    c = 2.0 * np.sqrt(lam) * r - 1.0
    return EdgeCorrected(p.shape[0], m, r, float(c), _CE_SD / np.sqrt(m))


def kaplan_meier(points: ArrayLike, window: Window) -> EdgeCorrected:
    """The Kaplan-Meier form of c (Baddeley & Gill 1997).

    Each point's nearest-neighbour distance is observed if it is no larger than
    the point's distance to the edge, and right-censored at that distance
    otherwise; the distribution G of the distance is the Kaplan-Meier estimate
    (``scipy.stats.ecdf`` on ``CensoredData``), and r its mean, the integral of
    1 - G up to the largest observation.

    Examples
    --------

    Parameters
    ----------
    points : array_like
        Points, shape (n, 2).
    window : Window
        The rectangle they lie in.

    Returns
    -------
    EdgeCorrected
        c and its standard error, from the Kaplan-Meier mean distance.

    >>> g = (np.arange(20) + 0.5) / 20
    >>> pts = np.column_stack([np.repeat(g, 20), np.tile(g, 20)])
    >>> round(kaplan_meier(pts, Window(0, 1, 0, 1)).c, 12)
    1.0
    """
    from scipy import stats

    p, w = as_points(points, window)
    lam = p.shape[0] / w.area
    d, edge = _distances(p, w)
    seen = d <= edge
    m = int(seen.sum())
    if m == 0:
        raise ValueError("every nearest-neighbour distance is censored by the window edge")
    data = stats.CensoredData(uncensored=d[seen], right=edge[~seen])
    sf = stats.ecdf(data).sf
    q = np.asarray(sf.quantiles, dtype=float)
    s = np.asarray(sf.probabilities, dtype=float)
    # r = int_0^max S(t) dt for the right-continuous step function S
    knots = np.concatenate([[0.0], q])
    levels = np.concatenate([[1.0], s[:-1]])
    r = float(np.sum(levels * np.diff(knots)))
    c = 2.0 * np.sqrt(lam) * r - 1.0
    return EdgeCorrected(p.shape[0], m, r, float(c), _CE_SD / np.sqrt(m))


__all__ = [
    "CorrectedNearestNeighbour",
    "EdgeCorrected",
    "NearestNeighbour",
    "donnelly",
    "guard_corrected",
    "kaplan_meier",
    "nearest_neighbour",
]
