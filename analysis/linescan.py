"""Exit records as line-scan images: the frames the scores of :mod:`analysis.scores`
are computed on, and the outlines of the grains in them.

A line-scan camera images one line across the exit and stacks successive
lines, so an image is exit position ``x`` (across, from the left wall)
against exit time; with the scan speed ``v`` the time axis becomes a length
``y = v (t - t0)`` (docs/theory.md §3.6). The recorded span
``[t0, t1]`` is cut into D equal frames, the thesis's D trials; each frame is
one image ``[0, W] x [0, v (t1 - t0) / D]``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .patterns import Window
from .shapes import PlacedOutlines, placed_outlines


class Outline(NamedTuple):
    """A grain's outline in the image: a rounded rectangle ``length_m`` x ``width_m``
    with corners of ``corner_radius_m`` (a disk: both ``2 r``, corners ``r``)."""

    length_m: float
    width_m: float
    corner_radius_m: float

    @classmethod
    def disk(cls, radius_m: float) -> Outline:
        """A disk's outline: a rounded rectangle all corner.

        Parameters
        ----------
        radius_m : float
            The disk's radius.

        Returns
        -------
        Outline
            Length and width ``2 radius_m``, corner radius ``radius_m``.
        """
        return cls(2.0 * radius_m, 2.0 * radius_m, radius_m)

    def placed_outlines(self, points: NDArray[np.float64], angle: ArrayLike) -> PlacedOutlines:
        """These outlines centred on ``points`` at ``angle`` (radians from the x axis).

        Parameters
        ----------
        points : numpy.ndarray
            Centres, shape (n, 2).
        angle : array_like
            The angles.

        Returns
        -------
        PlacedOutlines
            The outlines.
        """
        return placed_outlines(
            points[:, 0],
            points[:, 1],
            angle,
            length=self.length_m,
            width=self.width_m,
            radius=self.corner_radius_m,
        )


Outlines = Outline | tuple[Outline, ...]


"""One outline for every grain, or one per grain type (with each grain's type)."""


def outlines_of(
    outline: Outlines, points: NDArray[np.float64], angle: ArrayLike, type_index: ArrayLike | None
) -> PlacedOutlines:
    """The grains at ``points``: one outline, or each grain its type's.

    Parameters
    ----------
    outline : Outline or tuple of Outline
        One outline for every grain, or one per grain type.
    points : numpy.ndarray
        The grains' centres, shape (n, 2).
    angle : array_like
        Their angles, radians.
    type_index : array_like or None
        Each grain's type, indexing ``outline`` (a tuple); None with one outline.

    Returns
    -------
    PlacedOutlines
        The outlines at the grains.
    """
    if isinstance(outline, Outline):
        return outline.placed_outlines(points, angle)
    if type_index is None:
        raise ValueError("scoring a mixture of grain types needs each grain's type")
    k = np.asarray(type_index, dtype=np.int64)
    if k.size and (k.min() < 0 or k.max() >= len(outline)):
        raise ValueError(
            f"grain types {sorted(set(k.tolist()))} outside the {len(outline)} outlines"
        )
    table = np.array(outline, dtype=np.float64).reshape(-1, 3)
    return placed_outlines(
        points[:, 0], points[:, 1], angle, length=table[k, 0], width=table[k, 1], radius=table[k, 2]
    )


class Frames(NamedTuple):
    """Frame images cut from one chute's exit records."""

    points: list[NDArray[np.float64]]
    """Per frame, points of shape (n_k, 2) in frame coordinates (metres)."""
    window: Window
    """The window of every frame."""
    scan_speed_m_s: float
    t0_s: float
    t1_s: float
    angles: list[NDArray[np.float64]] | None = None
    """Per frame, each grain's angle in the image (radians from the x axis), if known."""
    type_indices: list[NDArray[np.int64]] | None = None
    """Per frame, each grain's type (an index into the outlines scored with), if mixed."""


def frames_from_exits(
    x: ArrayLike,
    t: ArrayLike,
    exit_width_m: float,
    frames: int,
    *,
    scan_speed_m_s: float,
    t0_s: float,
    t1_s: float,
    angle: ArrayLike | None = None,
    type_index: ArrayLike | None = None,
) -> Frames:
    """Cut exit records (``x`` metres from the left wall, ``t`` seconds, and
    optionally each grain's ``angle`` in the image and ``type_index``) into frames.

    Parameters
    ----------
    x, t : array_like
        Each grain's exit position across (m, from the left wall) and exit time (s).
    exit_width_m : float
        The exit's width: the image's.
    frames : int
        How many equal frames to cut the span into.
    scan_speed_m_s : float
        The camera's line rate as a speed: ``y = v t``.
    t0_s, t1_s : float
        The span of exit times imaged.
    angle, type_index : array_like, optional
        Each grain's angle in the image (rad) and grain type, carried into the frames.

    Returns
    -------
    Frames
        The frames' point patterns and their window.

    Raises
    ------
    ValueError
        For records that do not match in length, or a span or speed not allowed.
    """
    xa = np.asarray(x, dtype=np.float64).ravel()
    ta = np.asarray(t, dtype=np.float64).ravel()
    if xa.shape != ta.shape:
        raise ValueError(f"x and t must have one value per grain; got {xa.shape} and {ta.shape}")
    aa = None if angle is None else np.asarray(angle, dtype=np.float64).ravel()
    if aa is not None and (aa.shape != xa.shape or not np.all(np.isfinite(aa))):
        raise ValueError(f"angle must be {xa.size} finite numbers, one per grain")
    ka = None if type_index is None else np.asarray(type_index).ravel()
    if ka is not None and (ka.shape != xa.shape or not np.issubdtype(ka.dtype, np.integer)):
        raise ValueError(f"type_index must be {xa.size} whole numbers, one per grain")
    if not (np.isfinite(t0_s) and np.isfinite(t1_s) and t1_s > t0_s):
        raise ValueError(f"time span [{t0_s}, {t1_s}] must be finite with t1 > t0")
    if not scan_speed_m_s > 0:
        raise ValueError(f"scan speed {scan_speed_m_s!r} m/s must be > 0")
    if not (isinstance(frames, int) and frames >= 1):
        raise ValueError(f"frames = {frames!r} must be a whole number >= 1")
    if not np.all(np.isfinite(xa)) or not np.all(np.isfinite(ta)):
        raise ValueError("exit records contain NaN or infinite x or t")
    inside = (ta >= t0_s) & (ta <= t1_s)
    xa, ta = xa[inside], ta[inside]
    duration = (t1_s - t0_s) / frames
    k = np.minimum(((ta - t0_s) / duration).astype(np.int64), frames - 1)
    y = scan_speed_m_s * (ta - t0_s - k * duration)
    window = Window(0.0, float(exit_width_m), 0.0, scan_speed_m_s * duration)
    y = np.clip(y, 0.0, window.y1)  # round-off at frame edges
    pts = [np.column_stack([xa[k == i], y[k == i]]) for i in range(frames)]
    angles = None if aa is None else [aa[inside][k == i] for i in range(frames)]
    types = None if ka is None else [ka[inside][k == i].astype(np.int64) for i in range(frames)]
    return Frames(pts, window, scan_speed_m_s, t0_s, t1_s, angles, types)


def mean_se(values: list[float]) -> tuple[float, float]:
    """The mean of per-frame values and its standard error (nan with one value).

    Parameters
    ----------
    values : list of float
        One value per frame.

    Returns
    -------
    tuple of (float, float)
        The mean and its standard error.

    Examples
    --------
    >>> mean_se([1.0, 2.0, 3.0])
    (2.0, 0.5773502691896258)
    """
    if not values:
        return float("nan"), float("nan")
    se = float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else math.nan
    return float(np.mean(values)), se


__all__ = [
    "Frames",
    "Outline",
    "frames_from_exits",
    "mean_se",
    "outlines_of",
]
