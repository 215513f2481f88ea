"""Collateral ejection: good grains blown out with a defect by the air jets.

An ejector array spans the exit: valves ``valve_pitch_m`` wide side by side
from ``x = 0``. For a defect at line-scan position ``(x, y)`` (``y = v t``)
the ``valves_per_defect`` valves nearest its centre open for ``open_time_s``
centred on its passage, shifted by a normal timing error of standard
deviation ``jitter_s``: the jet footprint is the rectangle of those valves
across by ``v * open_time_s`` along. A good grain is hit when its outline
(a disk of the grain radius, or each grain's own rounded rectangle when
``outlines`` are given) meets the footprint - not only its centre.

Each grain in turn is taken as the defect, so the figures are expectations
over defects rather than one random draw:

- ``mean_hits``: good grains hit per defect;
- ``p_no_collateral``: the fraction of defects that hit no good grain;
- ``yield_loss``: good grains ejected / good grains when each grain is a
  defect independently with probability ``defect_fraction``: a grain that
  ``m`` defects' footprints would reach is lost with probability
  ``1 - (1 - f)^m``;
- ``removal_efficiency``: the share of defects whose own outline the footprint covers
  to at least ``removal_threshold`` of its area (:mod:`analysis.removal`), with its
  standard error: the other side of yield loss;
- ``ratio_to_random``: ``mean_hits`` over its value for a random (Poisson) feed of the
  same density in the same window, computed in closed form from the
  footprints' dilated areas: 1 random, > 1 clustered (more collateral).
  For elongated grains the null keeps each grain's shape and angle and puts
  it at a uniform random place, ``null_trials`` times (Monte Carlo, with its
  standard error ``null_se``): unclipped by the window its mean is the
  Minkowski area ``A(K) + a w_y(K) + b w_x(K) + a b`` of an ``a x b``
  footprint and the grain ``K`` (widths ``w`` across and along), over the window area.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from .patterns import Window, as_points
from .removal import covered_fraction
from .shapes import PlacedOutlines, cores, polygon_distance
from .values import check_number, is_number, whole_rule


@dataclass(frozen=True, kw_only=True)
class EjectorArray:
    """The air-jet array (metres, seconds)."""

    valve_pitch_m: float = 0.005
    """The distance between neighbouring valves across the exit (m)."""
    valves_per_defect: int = 1
    """Valves fired per defect, centred on it."""
    open_time_s: float = 0.002
    """How long a valve stays open (s): the footprint is the scan speed times this long."""
    jitter_s: float = 1e-4
    """The standard deviation of the valves' timing error (s)."""
    defect_fraction: float = 0.02
    """The share of grains that are defects."""
    removal_threshold: float = 0.5
    """A defect counts as removed when its footprint covers at least this share of its
    outline's area."""

    def __post_init__(self) -> None:
        # the least a valve's pitch (10 um) and open time (1 us) can be: smaller ones
        # make footprint counts beyond any integer
        for name, least in (("valve_pitch_m", 1e-5), ("open_time_s", 1e-6)):
            check_number(f"ejector.{name}", getattr(self, name), lo=least, hi=1.0)
        check_number("ejector.jitter_s", self.jitter_s, lo=0, hi=1.0, unit="seconds")
        rule = whole_rule(self.valves_per_defect, lo=1, hi=1000)
        if rule is not None:
            raise ValueError(
                f"ejector.valves_per_defect = {self.valves_per_defect!r} is not allowed: {rule}"
            )
        check_number("ejector.removal_threshold", self.removal_threshold, lo=1e-3, hi=1.0)
        f = self.defect_fraction
        if not (is_number(f) and 0 < f < 1):
            raise ValueError(f"ejector.defect_fraction = {f!r} is not allowed: between 0 and 1")


#: Blocks of the batch-means standard error of the hits per defect.
SE_BLOCKS = 20


def batch_means_se(values: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Standard error of ``values.mean()`` from ``SE_BLOCKS`` blocks of defects
    consecutive along the feed (equal counts): neighbours' hits are correlated (a pair
    that touches is counted from both ends), so the naive ``sd / sqrt(n)`` reads about
    1.5 times too small even on a Poisson feed; block means are nearly independent.

    Parameters
    ----------
    values : numpy.ndarray
        One value per defect.
    y : numpy.ndarray
        The defects' positions along the feed, which order the blocks.

    Returns
    -------
    float
        The standard error of the mean of ``values``.
    """
    n = len(values)
    if n < 2 * SE_BLOCKS:
        return float(values.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    order = np.argsort(y, kind="stable")
    blocks = np.array([b.mean() for b in np.array_split(values[order], SE_BLOCKS)])
    return float(blocks.std(ddof=1) / math.sqrt(SE_BLOCKS))


class Collateral(NamedTuple):
    """Collateral ejection of one feed: defects, good grains hit per defect and its
    standard error, the share of defects with no collateral, and a random feed's hits."""

    defects: int
    mean_hits: float
    hits_se: float
    p_no_collateral: float
    yield_loss: float
    null_mean_hits: float
    null_se: float
    """Standard error of ``null_mean_hits`` (0: the exact closed form for disks)."""
    ratio_to_random: float
    footprint_m: tuple[float, float]
    """Footprint across and along (metres), before clipping at the walls."""
    removal_efficiency: float = math.nan
    """The share of defects removed: their own footprint covers at least
    ``removal_threshold`` of their outline (:mod:`analysis.removal`)."""
    removal_se: float = math.nan
    """Standard error of ``removal_efficiency`` (batch means along the feed)."""


def footprints(
    points: NDArray[np.float64],
    window: Window,
    ejector: EjectorArray,
    scan_speed_m_s: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Jet rectangles ``x0, x1, y0, y1`` (shape (n, 4)), one per grain taken as defect.

    Parameters
    ----------
    points : numpy.ndarray
        The defects' centres, shape (n, 2).
    window : Window
        The line-scan frame (the valves span it across).
    ejector : EjectorArray
        The valves.
    scan_speed_m_s : float
        The grains' speed through the scan line.
    rng : numpy.random.Generator
        The timing jitter's draws.

    Returns
    -------
    numpy.ndarray
        Shape (n, 4), the footprints.
    """
    p = ejector.valve_pitch_m
    k = ejector.valves_per_defect
    n_valves = max(k, int(math.ceil(window.width / p - 1e-9)))
    start = np.clip(np.round(points[:, 0] / p - 0.5 * k), 0, n_valves - k)
    x0 = np.maximum(start * p, window.x0)
    x1 = np.minimum((start + k) * p, window.x1)
    half = 0.5 * scan_speed_m_s * ejector.open_time_s
    shift = (
        scan_speed_m_s * rng.normal(0.0, ejector.jitter_s, len(points))
        if (ejector.jitter_s > 0)
        else np.zeros(len(points))
    )
    yc = points[:, 1] + shift
    return np.column_stack([x0, x1, yc - half, yc + half])


def _quarter_disk_in_rect(
    r: float, ex: NDArray[np.float64], ey: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Area of the quarter disk of radius r (centre at the origin) inside [0, ex] x [0, ey]."""

    def prim(u: NDArray[np.float64]) -> NDArray[np.float64]:  # integral of sqrt(r^2 - u^2)
        u = np.clip(u, 0.0, r)
        return 0.5 * (u * np.sqrt(np.maximum(r * r - u * u, 0.0)) + r * r * np.arcsin(u / r))

    us = np.sqrt(np.maximum(r * r - ey * ey, 0.0))  # where the circle crosses y = ey
    flat = np.minimum(ex, us) * ey
    return flat + np.where(ex > us, prim(ex) - prim(us), 0.0)


def dilated_area(rects: NDArray[np.float64], r: float, window: Window) -> NDArray[np.float64]:
    """Exact area of each rectangle grown by a disk of radius ``r``, inside ``window``:
    the region where a grain centre puts its outline into the footprint.

    Parameters
    ----------
    rects : numpy.ndarray
        Rectangles, shape (n, 4): ``x0, x1, y0, y1``.
    r : float
        The disk's radius.
    window : Window
        The frame the area is counted in.

    Returns
    -------
    numpy.ndarray
        Shape (n,), each grown rectangle's area inside ``window``.
    """
    x0 = np.maximum(rects[:, 0], window.x0)
    x1 = np.minimum(rects[:, 1], window.x1)
    y0 = np.maximum(rects[:, 2], window.y0)
    y1 = np.minimum(rects[:, 3], window.y1)
    ox0, ox1 = np.maximum(x0 - r, window.x0), np.minimum(x1 + r, window.x1)
    oy0, oy1 = np.maximum(y0 - r, window.y0), np.minimum(y1 + r, window.y1)
    area = np.clip(ox1 - ox0, 0, None) * np.clip(oy1 - oy0, 0, None)
    if r == 0:
        return area
    # each corner square, clipped to the window, minus the quarter disk in it
    for ex, ey in (
        (x0 - ox0, y0 - oy0),
        (x0 - ox0, oy1 - y1),
        (ox1 - x1, y0 - oy0),
        (ox1 - x1, oy1 - y1),
    ):
        area -= ex * ey - _quarter_disk_in_rect(r, ex, ey)
    return area


def collateral(
    points: ArrayLike,
    window: Window,
    radius_m: float,
    ejector: EjectorArray,
    scan_speed_m_s: float,
    rng: np.random.Generator | int | None = None,
    *,
    outlines: PlacedOutlines | None = None,
    null_trials: int = 10,
) -> Collateral:
    """Collateral-ejection figures of a line-scan point pattern (see the module doc).

    ``points`` of shape (n, 2): grain centres ``x`` across, ``y = v t`` along.
    ``outlines``: the grains as rounded rectangles centred on ``points`` (then
    ``radius_m`` is unused and the random-feed null is drawn ``null_trials`` times).

    Examples
    --------
    Two touching grains end to end along the feed: each blows out the other.

    Parameters
    ----------
    points : array_like
        Grain centres, shape (n, 2), metres.
    window : Window
        The line-scan frame.
    radius_m : float
        The disks' radius (unused with ``outlines``).
    ejector : EjectorArray
        The valves: pitch, opening time, timing jitter, removal threshold.
    scan_speed_m_s : float
        The grains' speed through the scan line, which turns times into lengths.
    rng : numpy.random.Generator, int or None
        The timing jitter's random draws, or their seed.
    outlines : PlacedOutlines or None
        Rice outlines at the points; None for disks.
    null_trials : int
        Random feeds drawn for the null of rice.

    Returns
    -------
    Collateral
        The defects, good grains hit per defect with its standard error, the share of
        defects with no collateral, the yield loss, a random feed's hits and the ratio
        to them, the footprint, and the removal efficiency.

    >>> w = Window(0, 0.01, 0, 0.1)
    >>> e = EjectorArray(valve_pitch_m=0.01, open_time_s=1e-3, jitter_s=0.0)
    >>> collateral([[0.005, 0.05], [0.005, 0.051]], w, 5e-4, e, 4.0).mean_hits
    1.0
    """
    pts, w = as_points(points, window)
    if not (radius_m >= 0 and math.isfinite(radius_m)):
        raise ValueError(f"grain radius {radius_m!r} must be a finite number >= 0")
    if not scan_speed_m_s > 0:
        raise ValueError(f"scan speed {scan_speed_m_s!r} m/s must be > 0")
    gen = np.random.default_rng(rng)
    n = len(pts)
    rects = footprints(pts, w, ejector, scan_speed_m_s, gen)
    null_se = 0.0
    if outlines is None:
        i, j = _disk_hits(rects, pts, radius_m)
        null = (n - 1) / w.area * dilated_area(rects, radius_m, w)
    else:
        if outlines.x.size != n or not (
            np.array_equal(outlines.x, pts[:, 0]) and np.array_equal(outlines.y, pts[:, 1])
        ):
            raise ValueError("outlines must be centred on the points, one per point")
        if isinstance(null_trials, bool) or not isinstance(null_trials, int) or null_trials < 2:
            raise ValueError(f"null_trials = {null_trials!r} is not allowed: a whole number >= 2")
        i, j = _outline_hits(rects, outlines)
        # the null: each grain at a uniform random place, shape and angle kept
        per_trial = []
        for _ in range(null_trials):
            at = gen.uniform((w.x0, w.y0), (w.x1, w.y1), size=(n, 2))
            ri, _rj = _outline_hits(rects, outlines._replace(x=at[:, 0], y=at[:, 1]), own=False)
            per_trial.append(np.bincount(ri, minlength=n) * ((n - 1) / n))
        trial_means = np.mean(per_trial, axis=1)
        null = np.mean(per_trial, axis=0)
        null_se = float(trial_means.std(ddof=1) / math.sqrt(null_trials))
    covered = covered_fraction(rects, pts, radius_m, outlines)
    removed = (covered >= ejector.removal_threshold - 1e-12).astype(np.float64)
    hits = np.bincount(i, minlength=n).astype(np.float64)
    reached = np.bincount(j, minlength=n)
    f = ejector.defect_fraction
    null_mean = float(np.mean(null))
    return Collateral(
        defects=n,
        mean_hits=float(hits.mean()),
        hits_se=batch_means_se(hits, pts[:, 1]),
        p_no_collateral=float(np.mean(hits == 0)),
        yield_loss=float(np.mean(1.0 - (1.0 - f) ** reached)),
        null_mean_hits=null_mean,
        null_se=null_se,
        ratio_to_random=float(hits.mean() / null_mean) if null_mean > 0 else float("nan"),
        footprint_m=(
            ejector.valves_per_defect * ejector.valve_pitch_m,
            scan_speed_m_s * ejector.open_time_s,
        ),
        removal_efficiency=float(removed.mean()) if n else math.nan,
        removal_se=batch_means_se(removed, pts[:, 1]) if n else math.nan,
    )


def _candidates(
    rects: NDArray[np.float64], pts: NDArray[np.float64], reach_m: float, own: bool = True
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pairs (footprint i, grain j) whose centres are within ``reach_m`` plus the
    footprint's half-diagonal; with ``own`` the defect's own grain (j == i) is left out."""
    n = len(rects)
    centres = np.column_stack(
        [0.5 * (rects[:, 0] + rects[:, 1]), 0.5 * (rects[:, 2] + rects[:, 3])]
    )
    reach = 0.5 * np.hypot(rects[:, 1] - rects[:, 0], rects[:, 3] - rects[:, 2]) + reach_m
    tree = cKDTree(pts)
    cand = tree.query_ball_point(centres, reach * (1 + 1e-12) + 1e-15)
    sizes = np.fromiter((len(c) for c in cand), dtype=np.int64, count=n)
    i = np.repeat(np.arange(n), sizes)
    j = np.fromiter((v for c in cand for v in c), dtype=np.int64, count=int(sizes.sum()))
    if own:
        keep = i != j
        i, j = i[keep], j[keep]
    return i, j


def _disk_hits(
    rects: NDArray[np.float64], pts: NDArray[np.float64], radius_m: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pairs (footprint i, grain j != i) where disk j meets footprint i."""
    i, j = _candidates(rects, pts, radius_m)
    dx = np.maximum.reduce([rects[i, 0] - pts[j, 0], np.zeros(i.size), pts[j, 0] - rects[i, 1]])
    dy = np.maximum.reduce([rects[i, 2] - pts[j, 1], np.zeros(i.size), pts[j, 1] - rects[i, 3]])
    hit = dx * dx + dy * dy <= radius_m * radius_m
    return i[hit], j[hit]


def _outline_hits(
    rects: NDArray[np.float64], g: PlacedOutlines, own: bool = True
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Pairs (footprint i, grain j) where grain j's outline meets footprint i."""
    pts = np.column_stack([g.x, g.y])
    i, j = _candidates(rects, pts, float(np.max(0.5 * np.hypot(g.length, g.width))), own)
    quads = np.stack(
        [rects[i][:, [0, 2]], rects[i][:, [1, 2]], rects[i][:, [1, 3]], rects[i][:, [0, 3]]],
        axis=1,
    )
    hit = polygon_distance(cores(g)[j], quads) <= g.radius[j]
    return i[hit], j[hit]


__all__ = [
    "Collateral",
    "EjectorArray",
    "batch_means_se",
    "collateral",
    "dilated_area",
    "footprints",
]
