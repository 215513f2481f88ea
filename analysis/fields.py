"""Coarse-grained fields across the chute, and the fundamental diagram they trace.

Coarse-graining (as in MercuryDPM's: a kernel of stated width spread over a
grid): grain ``i`` at ``x_i`` with horizontal speed ``u_i`` contributes
``K(x - x_i)`` to the density and ``u_i K(x - x_i)`` to the flux. Here the
fields are cell averages, ``rho_j = (1/dx) int_cell_j sum_i K(x - x_i) dx``,
computed exactly from the kernel's cumulative distribution, so they feed a
finite-volume solver directly. Mass that a kernel would put beyond a wall is
reflected back into the chute (the method of images, once at each wall), and
each grain's weights are then normalised to sum to one, so the field's mass,
``sum rho_j dx``, is the number of grains exactly.

Kernels: ``"gaussian"`` (``width`` = standard deviation) and ``"lucy"``
(compact, ``width`` = support radius; Lucy's quartic,
``K(s) = 5/(4c) (1 + 3|s|/c)(1 - |s|/c)^3``).

Units: density in grains per metre of width, flux in grains per second.

Two measures of how far apart two sets of profiles are (rows: frames): the L1
distance normalised by the mass, and Pearson's correlation of their fluctuations.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal, special
from scipy.optimize import isotonic_regression

Array = NDArray[np.float64]
KERNELS = ("gaussian", "lucy")
"""The smoothing kernels :func:`coarse_grain` takes (module docstring)."""


class Field(NamedTuple):
    """Cell-averaged fields on ``cells`` equal cells of the window."""

    x: Array  # cell centres, shape (cells,)
    density: Array  # grains per metre, shape (cells,)
    flux: Array  # grains per second (density * mean u), shape (cells,)
    dx: float


def _cdf(s: Array, kernel: str) -> Array:
    if kernel == "gaussian":
        return np.asarray(special.ndtr(s), dtype=float)
    a = np.minimum(np.abs(s), 1.0)
    part = 1.25 * (a - 2 * a**3 + 2 * a**4 - 0.6 * a**5)
    return np.asarray(0.5 + np.sign(s) * part, dtype=float)


def coarse_grain(
    x: ArrayLike,
    u: ArrayLike | None = None,
    *,
    window: tuple[float, float],
    cells: int,
    width: float,
    kernel: str = "gaussian",
) -> Field:
    """Density and flux of grains at ``x`` (speeds ``u``) on a grid over ``window``.

    Parameters
    ----------
    x, u : array_like of shape (n,)
        Positions across the chute (metres) and horizontal speeds (m/s).
    window : (left, right)
        The chute between its walls; grains outside are an error.
    cells : int
        Equal cells between the walls.
    width : float
        Kernel width in metres (see the module docstring).
    kernel : str
        One of :data:`KERNELS`.

    Returns
    -------
    Field
        The cells' centres, the density (grains per metre) and the flux (grains per
        second) in each, and the cells' width.

    Raises
    ------
    ValueError
        Shapes that differ, a value out of range, or a grain outside the window.

    Examples
    --------
    >>> f = coarse_grain([0.25, 0.75], [1.0, -1.0], window=(0, 1), cells=4, width=0.05)
    >>> round(float(f.density.sum() * f.dx), 12), abs(round(float(f.flux.sum() * f.dx), 12))
    (2.0, 0.0)
    """
    xs = np.asarray(x, dtype=float).ravel()
    us = np.zeros_like(xs) if u is None else np.asarray(u, dtype=float).ravel()
    left, right = float(window[0]), float(window[1])
    if xs.shape != us.shape:
        raise ValueError(f"x has shape {xs.shape} and u {us.shape}: they must match")
    if not (right > left):
        raise ValueError(f"window = {window!r} is not allowed: right must exceed left")
    if isinstance(cells, bool) or not isinstance(cells, int | np.integer) or cells < 1:
        raise ValueError(f"cells = {cells!r} is not allowed: a whole number >= 1")
    if not (width > 0 and math.isfinite(width)):
        raise ValueError(f"width = {width!r} is not allowed: a kernel width > 0 (metres)")
    if kernel not in KERNELS:
        raise ValueError(f"kernel = {kernel!r} is not allowed: one of {', '.join(KERNELS)}")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(us))):
        raise ValueError("x and u must be finite")
    if xs.size and (xs.min() < left or xs.max() > right):
        raise ValueError(
            f"a grain at x = {xs[(xs < left) | (xs > right)][0]!r} is outside the window {window!r}"
        )
    edges = np.linspace(left, right, cells + 1)
    dx = (right - left) / cells
    if xs.size == 0:
        z = np.zeros(cells)
        return Field(0.5 * (edges[:-1] + edges[1:]), z, z.copy(), dx)
    w = kernel_weights(xs, edges, width, kernel)
    density = w.sum(axis=0) / dx
    flux = (us[:, None] * w).sum(axis=0) / dx
    return Field(0.5 * (edges[:-1] + edges[1:]), density, flux, dx)


def kernel_weights(xs: Array, edges: Array, width: float, kernel: str = "gaussian") -> Array:
    """The share of each grain (rows) in each cell between ``edges`` (columns): its
    kernel's mass there, with the images beyond the two walls folded back, so that
    each row sums to 1 (``coarse_grain`` without the checks; for densities split by
    another variable, such as the velocity classes of a kinetic model).

    Parameters
    ----------
    xs : numpy.ndarray
        The grains' positions.
    edges : numpy.ndarray
        The cells' edges, the walls first and last.
    width : float
        The kernel's width.
    kernel : str
        One of :data:`KERNELS`.

    Returns
    -------
    numpy.ndarray
        Shape (grains, cells), each row summing to 1.
    """
    left, right = float(edges[0]), float(edges[-1])

    def mass(e: Array) -> Array:  # kernel mass of each grain in each cell [e_j, e_j+1]
        c = _cdf((e[None, :] - xs[:, None]) / width, kernel)
        return np.abs(np.diff(c, axis=1))

    w = mass(edges)
    w += mass(2 * left - edges)[:, :]  # images beyond the left wall, folded back
    w += mass(2 * right - edges)[:, :]
    w /= w.sum(axis=1, keepdims=True)
    return np.asarray(w, dtype=float)


def kernel_profile(xs: Array, edges: Array, width: float, kernel: str = "gaussian") -> Array:
    """``kernel_weights(xs, edges, width, kernel).sum(axis=0)`` for many grains, on equal
    cells: each grain's kernel (and its images beyond the walls) evaluated only on the
    cells within its reach, 8 widths for the Gaussian (its mass beyond is below 1e-15)
    and 1 for Lucy's (none beyond).

    Parameters
    ----------
    xs : numpy.ndarray
        The grains' positions.
    edges : numpy.ndarray
        The cells' edges, equally spaced, the walls first and last.
    width : float
        The kernel's width.
    kernel : str
        One of :data:`KERNELS`.

    Returns
    -------
    numpy.ndarray
        Shape (cells,), the grains' summed shares of each cell.
    """
    xs = np.asarray(xs, dtype=float)
    n = edges.size - 1
    left, right = float(edges[0]), float(edges[-1])
    dx = (right - left) / n
    cut = (8.0 if kernel == "gaussian" else 1.0) * width
    m = math.ceil(cut / dx) + 1
    offsets = np.arange(-m, m + 1)

    def windowed(x: Array) -> tuple[Array, Array]:
        """Each grain's mass in the cells of its window, and the cells (-1: outside)."""
        cells = np.floor((x - left) / dx).astype(np.int64)[:, None] + offsets[None, :]
        inside = (cells >= 0) & (cells < n)
        lo = left + cells * dx
        s = (lo - x[:, None]) / width
        mass = _cdf(s + dx / width, kernel) - _cdf(s, kernel)
        return np.where(inside, np.abs(mass), 0.0), np.where(inside, cells, -1)

    w, cells = windowed(xs)
    weights, where = [w], [cells]
    for wall in (left, right):
        near = np.flatnonzero(np.abs(xs - wall) <= cut + dx)
        wi, ci = windowed(2 * wall - xs[near])  # the images, folded back
        full = np.zeros_like(w)
        full_c = np.full_like(cells, -1)
        full[near], full_c[near] = wi, ci
        weights.append(full)
        where.append(full_c)
    total = weights[0].sum(axis=1)  # the sums in the order sum() took, bit for bit
    for a in weights[1:]:
        total = total + a.sum(axis=1)
    out = np.zeros(n)
    for a, c in zip(weights, where, strict=True):
        use = c >= 0
        out += np.bincount(c[use], weights=(a / total[:, None])[use], minlength=n)
    return out


class MeasuredDiagram(NamedTuple):
    """Binned (rho, q) from coarse-grained fields, and a closed diagram fitted to them.

    ``q_right`` / ``q_left`` are the mean flux in each density bin over samples
    moving right (q > 0) / left (q < 0); ``q_fit`` is the one-maximum curve
    fitted to the binned mean of abs(q) (isotonic up to the peak, down after),
    with ``q_fit = 0`` at 0 and at ``rho_max``: a table for
    ``continuum.wave.diagrams.from_table``.
    """

    rho: Array  # bin centres
    q_right: Array
    q_left: Array
    count_right: NDArray[np.int64]
    count_left: NDArray[np.int64]
    rho_fit: Array
    q_fit: Array


def measured_diagram(
    density: ArrayLike, flux: ArrayLike, rho_max: float, bins: int = 24, min_share: float = 0.002
) -> MeasuredDiagram:
    """Bin samples of (density, flux) and fit a closed, one-maximum diagram to abs(flux).

    Bins holding less than ``min_share`` of the samples (at least 10) are left
    out of the fit: a handful of samples next to rho_max would otherwise set a
    drop to zero so steep that its wave speed dominates everything.

    Examples
    --------

    Parameters
    ----------
    density : array_like
        Density samples.
    flux : array_like
        The flux at each.
    rho_max : float
        The greatest density (the diagram is 0 there).
    bins : int
        Bins of density between 0 and ``rho_max``.
    min_share : float
        The least share of the samples a bin needs to enter the fit.

    Returns
    -------
    MeasuredDiagram
        The bins, the mean flux in each of the samples moving either way, and the
        fitted diagram.

    >>> r = np.linspace(0.01, 0.99, 500)
    >>> m = measured_diagram(r, r * (1 - r), rho_max=1.0, bins=10)
    >>> round(float(m.q_fit.max()), 2), float(m.q_fit[0]), float(m.q_fit[-1])
    (0.25, 0.0, 0.0)
    """
    r = np.asarray(density, dtype=float).ravel()
    q = np.asarray(flux, dtype=float).ravel()
    if r.shape != q.shape:
        raise ValueError(f"density {r.shape} and flux {q.shape} must have the same shape")
    if not (rho_max > 0):
        raise ValueError(f"rho_max = {rho_max!r} is not allowed: must be > 0")
    edges = np.linspace(0.0, rho_max, bins + 1)
    idx = np.clip(np.digitize(r, edges) - 1, 0, bins - 1)
    right, left = q > 0, q < 0
    n_r = np.bincount(idx[right], minlength=bins)
    n_l = np.bincount(idx[left], minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        q_r = np.bincount(idx[right], weights=q[right], minlength=bins) / n_r
        q_l = np.bincount(idx[left], weights=q[left], minlength=bins) / n_l
        n_all = np.bincount(idx, minlength=bins)
        mean_abs = np.bincount(idx, weights=np.abs(q), minlength=bins) / n_all
    centres = 0.5 * (edges[:-1] + edges[1:])
    have = n_all >= max(10, min_share * r.size)
    if have.sum() < 2:
        raise ValueError("too few density bins have samples to fit a diagram")
    rc, qc, wc = centres[have], mean_abs[have], n_all[have].astype(float)
    peak = int(np.argmax(qc))
    up = isotonic_regression(qc[: peak + 1], weights=wc[: peak + 1], increasing=True).x
    down = isotonic_regression(qc[peak:], weights=wc[peak:], increasing=False).x
    fit = np.concatenate([up[:-1], [max(up[-1], down[0])], down[1:]])
    # flat runs are fine: continuum.wave.diagrams counts only strict rises and falls
    rho_fit = np.concatenate([[0.0], rc, [rho_max]])
    q_fit = np.concatenate([[0.0], fit, [0.0]])
    return MeasuredDiagram(centres, q_r, q_l, n_r, n_l, rho_fit, q_fit)


class Features(NamedTuple):
    """Positions of clusters and voids across the chute (metres)."""

    clusters: Array
    voids: Array


def velocity_roots(x: ArrayLike, u: ArrayLike) -> Features:
    """Predicted clusters and voids from a horizontal velocity field (thesis App. B).

    Grains converge where u falls through zero (a cluster forms at a root with
    du/dx < 0) and part where it rises through zero (a void, du/dx > 0).
    Roots are located by linear interpolation between grid points.

    Examples
    --------

    Parameters
    ----------
    x : array_like
        Grid points across the chute, increasing.
    u : array_like
        The horizontal velocity there.

    Returns
    -------
    Features
        The positions of the predicted clusters and voids.

    >>> x = np.linspace(0, 1, 101)
    >>> f = velocity_roots(x, np.cos(2 * np.pi * x))
    >>> np.round(f.clusters, 3).tolist(), np.round(f.voids, 3).tolist()
    ([0.25], [0.75])
    """
    xs = np.asarray(x, dtype=float)
    us = np.asarray(u, dtype=float)
    ok = np.isfinite(us)
    xs, us = xs[ok], us[ok]
    s = np.sign(us)
    k = np.flatnonzero(s[:-1] * s[1:] < 0)
    roots = xs[k] - us[k] * (xs[k + 1] - xs[k]) / (us[k + 1] - us[k])
    falling = us[k + 1] < us[k]
    return Features(roots[falling], roots[~falling])


def density_extrema(x: ArrayLike, density: ArrayLike, prominence: float) -> Features:
    """Observed clusters (density maxima) and voids (minima) of at least ``prominence``.

    Parameters
    ----------
    x : array_like
        The cells' centres.
    density : array_like
        The density there.
    prominence : float
        The least prominence of a maximum or minimum that counts.

    Returns
    -------
    Features
        The positions of the clusters and of the voids.
    """
    xs = np.asarray(x, dtype=float)
    r = np.asarray(density, dtype=float)
    hi, _ = signal.find_peaks(r, prominence=prominence)
    lo, _ = signal.find_peaks(-r, prominence=prominence)
    return Features(xs[hi], xs[lo])


def match_fraction(predicted: Array, observed: Array, tolerance: float) -> float:
    """Fraction of predicted positions with an observed one within ``tolerance`` (nan if none).

    Parameters
    ----------
    predicted : numpy.ndarray
        Predicted positions.
    observed : numpy.ndarray
        Observed positions.
    tolerance : float
        How far apart a match may be.

    Returns
    -------
    float
        The fraction, or nan without predictions.
    """
    if predicted.size == 0:
        return float("nan")
    if observed.size == 0:
        return 0.0
    d = np.min(np.abs(predicted[:, None] - observed[None, :]), axis=1)
    return float(np.mean(d <= tolerance))


def correlation(a: Array, b: Array) -> Array:
    """Pearson's correlation of each frame's two profiles (rows): how well the
    fluctuations about the mean agree, which L1 (which rewards smoothing) does not say;
    nan for a flat profile.

    Parameters
    ----------
    a, b : numpy.ndarray
        Profiles, shape (frames, cells).

    Returns
    -------
    numpy.ndarray
        Shape (frames,), the correlation of each frame's two rows.
    """
    da = a - a.mean(axis=-1, keepdims=True)
    db = b - b.mean(axis=-1, keepdims=True)
    den = np.sqrt((da * da).sum(axis=-1) * (db * db).sum(axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(np.where(den > 0, (da * db).sum(axis=-1) / den, np.nan), dtype=float)


def l1(a: Array, b: Array, dx: float, mass: float) -> Array:
    """L1 distance per frame, normalised by the mass.

    Parameters
    ----------
    a, b : numpy.ndarray
        Profiles, shape (frames, cells).
    dx : float
        The cells' width.
    mass : float
        The grains the profiles hold.

    Returns
    -------
    numpy.ndarray
        Shape (frames,), ``sum |a - b| dx / mass``.
    """
    return np.sum(np.abs(a - b), axis=-1) * dx / mass


__all__ = [
    "KERNELS",
    "Features",
    "Field",
    "MeasuredDiagram",
    "coarse_grain",
    "correlation",
    "density_extrema",
    "kernel_profile",
    "kernel_weights",
    "l1",
    "match_fraction",
    "measured_diagram",
    "velocity_roots",
]
