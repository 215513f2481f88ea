"""The line-scan camera emulated: exit records to a binary raster, and its blobs.

A Sortex camera images one line across the exit at a fixed line rate and
stacks the lines into an image (x across, time along). A disk of radius r
crossing the scan line at speed v at time t_i covers, at time t, the chord
``|x - x_i| <= sqrt(r^2 - (v (t - t_i))^2)``. With the line rate set to
``v / pixel`` the pixels are square, so the raster is the exit feed as the
camera sees it: touching grains merge into one blob, as they do for the
ejector's vision system. Blob statistics (``scipy.ndimage.label``) and box
counts of blob centroids can then run on the raster, the engineers' path,
next to the point-pattern path of :mod:`analysis.linescan`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage


class Raster(NamedTuple):
    """A binary line-scan image: ``image[row, col]``, row = time, col = x."""

    image: NDArray[np.bool_]
    pixel_m: float
    line_rate_hz: float
    t0_s: float
    speed_m_s: float

    @property
    def length_m(self) -> float:
        """Along-scan extent in metres (rows times pixel)."""
        return self.image.shape[0] * self.pixel_m


def rasterise(
    x: ArrayLike,
    t: ArrayLike,
    radius_m: float,
    width_m: float,
    pixel_m: float,
    speed_m_s: float,
    t0_s: float | None = None,
    t1_s: float | None = None,
    *,
    rice: tuple[float, float, float] | None = None,
    angle: ArrayLike | None = None,
) -> Raster:
    """The raster of disks crossing the scan line at (x, t), all at ``speed_m_s``; with
    ``rice = (length, width, corner radius)`` and each grain's image ``angle``, of
    those rounded rectangles instead (``radius_m`` is then unused: a pixel is lit
    where its centre lies inside a grain's outline, i.e. within the corner radius of
    its core rectangle).

    Examples
    --------
    One 1 mm disk, 0.1 mm pixels: about pi r^2 / pixel^2 = 78.5 pixels.

    Parameters
    ----------
    x : array_like
        Where each grain crosses the scan line, across the chute (metres).
    t : array_like
        When it does (seconds).
    radius_m : float
        The disks' radius.
    width_m : float
        The scan line's length.
    pixel_m : float
        The pixel's size, across and along.
    speed_m_s : float
        The grains' speed through the scan line.
    t0_s, t1_s : float or None
        The image's first and last time; None for the records' own.
    rice : tuple of float or None
        Rice's length, width and corner radius; None draws disks.
    angle : array_like or None
        Each grain's angle in the image (with ``rice``).

    Returns
    -------
    Raster
        The binary image, its pixel size, line rate, start time and the speed.

    >>> r = rasterise([0.005], [0.01], 0.0005, 0.01, 1e-4, 4.0, 0.0, 0.02)
    >>> 70 < int(r.image.sum()) < 87
    True
    """
    xs = np.asarray(x, dtype=float).ravel()
    ts = np.asarray(t, dtype=float).ravel()
    if xs.shape != ts.shape:
        raise ValueError(f"x {xs.shape} and t {ts.shape} must have the same shape")
    for name, v in (
        ("radius_m", radius_m if rice is None else 1.0),  # unused for rice
        ("width_m", width_m),
        ("pixel_m", pixel_m),
        ("speed_m_s", speed_m_s),
    ):
        if not (v > 0 and np.isfinite(v)):
            raise ValueError(f"{name} = {v!r} is not allowed: a finite number > 0")
    if rice is not None:
        if angle is None:
            raise ValueError("a raster of rice outlines needs each grain's angle")
        return _rasterise_rice(xs, ts, rice, np.asarray(angle, dtype=float).ravel(),
                               width_m, pixel_m, speed_m_s, t0_s, t1_s)  # fmt: skip
    if pixel_m > radius_m:
        raise ValueError(
            f"pixel_m = {pixel_m!r} is not allowed: pixels must be smaller than the grain "
            f"radius ({radius_m}) to resolve grains"
        )
    img, rate, start = _blank(ts, radius_m, width_m, pixel_m, speed_m_s, t0_s, t1_s)
    rows, cols = img.shape
    col_x = (np.arange(cols) + 0.5) * pixel_m
    reach = int(np.ceil(radius_m / pixel_m)) + 1
    for xi, ti in zip(xs, ts, strict=True):
        k = (ti - start) * rate  # row (fractional) of the grain centre
        r_lo, r_hi = max(0, int(k) - reach), min(rows, int(k) + reach + 1)
        if r_lo >= r_hi:
            continue
        row_t = start + (np.arange(r_lo, r_hi) + 0.5) / rate
        half = np.sqrt(np.maximum(radius_m**2 - (speed_m_s * (row_t - ti)) ** 2, 0.0))
        c_lo = max(0, int((xi - radius_m) / pixel_m) - 1)
        c_hi = min(cols, int((xi + radius_m) / pixel_m) + 2)
        on = np.abs(col_x[None, c_lo:c_hi] - xi) <= half[:, None]
        on &= half[:, None] > 0
        img[r_lo:r_hi, c_lo:c_hi] |= on
    return Raster(img, float(pixel_m), float(rate), start, float(speed_m_s))


def _blank(
    ts: NDArray[np.float64],
    reach_m: float,
    width_m: float,
    pixel_m: float,
    speed_m_s: float,
    t0_s: float | None,
    t1_s: float | None,
) -> tuple[NDArray[np.bool_], float, float]:
    """An unlit raster over [t0, t1] (default: the exits padded by a grain's reach), its
    line rate and first line's time."""
    rate = speed_m_s / pixel_m
    start = float(ts.min() - reach_m / speed_m_s) if t0_s is None and ts.size else (t0_s or 0.0)
    stop = float(ts.max() + reach_m / speed_m_s) if t1_s is None and ts.size else (t1_s or start)
    rows = max(1, int(np.ceil((stop - start) * rate)))
    cols = max(1, int(np.ceil(width_m / pixel_m)))
    return np.zeros((rows, cols), dtype=bool), rate, start


def _rasterise_rice(
    xs: NDArray[np.float64],
    ts: NDArray[np.float64],
    rice: tuple[float, float, float],
    angle: NDArray[np.float64],
    width_m: float,
    pixel_m: float,
    speed_m_s: float,
    t0_s: float | None,
    t1_s: float | None,
) -> Raster:
    length, width, r = rice
    if not (0 <= 2 * r <= width <= length) or not np.isfinite(length):
        raise ValueError(f"rice = {rice!r} is not allowed: need 0 <= 2 r <= width <= length")
    if pixel_m > 0.5 * width:
        raise ValueError(
            f"pixel_m = {pixel_m!r} is not allowed: pixels must be smaller than half the "
            f"grain width ({0.5 * width}) to resolve grains"
        )
    if angle.shape != xs.shape or not np.all(np.isfinite(angle)):
        raise ValueError(f"angle must be {xs.size} finite numbers, one per grain")
    reach = 0.5 * float(np.hypot(length, width))
    img, rate, start = _blank(ts, reach, width_m, pixel_m, speed_m_s, t0_s, t1_s)
    rows, cols = img.shape
    a, b = 0.5 * length - r, 0.5 * width - r  # the core rectangle's half sides
    n = int(np.ceil(reach / pixel_m)) + 1
    for xi, ti, th in zip(xs, ts, angle, strict=True):
        yi = speed_m_s * (ti - start)  # the centre along the scan, metres
        ki, ci = int(yi / pixel_m), int(xi / pixel_m)
        r_lo, r_hi = max(0, ki - n), min(rows, ki + n + 1)
        c_lo, c_hi = max(0, ci - n), min(cols, ci + n + 1)
        if r_lo >= r_hi or c_lo >= c_hi:
            continue
        py = (np.arange(r_lo, r_hi) + 0.5)[:, None] * pixel_m - yi
        px = (np.arange(c_lo, c_hi) + 0.5)[None, :] * pixel_m - xi
        c, s = np.cos(th), np.sin(th)
        u, v = px * c + py * s, -px * s + py * c  # pixel centres in the grain's frame
        du, dv = np.maximum(np.abs(u) - a, 0.0), np.maximum(np.abs(v) - b, 0.0)
        img[r_lo:r_hi, c_lo:c_hi] |= du * du + dv * dv <= r * r
    return Raster(img, float(pixel_m), float(rate), start, float(speed_m_s))


class Blobs(NamedTuple):
    """Connected groups of lit pixels (8-connected), in physical units."""

    n: int
    x_m: NDArray[np.float64]
    """Centroid across the exit."""
    y_m: NDArray[np.float64]
    """Centroid along the scan, metres from the raster's first line."""
    area_m2: NDArray[np.float64]


def blobs(raster: Raster) -> Blobs:
    """Label the raster's blobs and return their centroids and areas.

    Examples
    --------

    Parameters
    ----------
    raster : Raster
        A line-scan image.

    Returns
    -------
    Blobs
        Their number, centroids (metres) and areas (square metres).

    >>> r = rasterise([0.002, 0.008], [0.01, 0.01], 0.0005, 0.01, 1e-4, 4.0, 0.0, 0.02)
    >>> blobs(r).n
    2
    """
    lab, n = ndimage.label(raster.image, structure=np.ones((3, 3), dtype=bool))
    if n == 0:
        z = np.zeros(0)
        return Blobs(0, z, z.copy(), z.copy())
    idx = np.arange(1, n + 1)
    cy, cx = (
        np.asarray(v, dtype=float)
        for v in zip(*ndimage.center_of_mass(raster.image, lab, idx), strict=True)
    )
    area = np.asarray(ndimage.sum_labels(raster.image, lab, idx), dtype=float) * raster.pixel_m**2
    return Blobs(int(n), (cx + 0.5) * raster.pixel_m, (cy + 0.5) * raster.pixel_m, area)


__all__ = [
    "Blobs",
    "Raster",
    "blobs",
    "rasterise",
]
