"""Exit records as line-scan images, and the thesis's scores of a feed.

A line-scan camera images one line across the exit and stacks successive
lines, so an image is exit position ``x`` (across, from the left wall)
against exit time; with the scan speed ``v`` the time axis becomes a length
``y = v (t - t0)`` (REFERENCE.md section 3). The recorded span
``[t0, t1]`` is cut into D equal frames, the thesis's D trials; each frame is
one image ``[0, W] x [0, v (t1 - t0) / D]``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .boxcount import Signal, box_counts, box_sd, grid_for, signal
from .nearest import nearest_neighbour
from .patterns import Window


class Frames(NamedTuple):
    """Frame images cut from one chute's exit records."""

    points: list[NDArray[np.float64]]
    """Per frame, points of shape (n_k, 2) in frame coordinates (metres)."""
    window: Window
    """The window of every frame."""
    scan_speed_m_s: float
    t0_s: float
    t1_s: float


class FeedScore(NamedTuple):
    """The thesis's scores of one feed (one chute of one run)."""

    n: int
    """Grains scored."""
    c: float
    """Nearest-neighbour statistic (C.1), mean over frames, uncorrected."""
    c_se: float
    """Standard error of ``c`` over frames."""
    m: float
    """Box-count signal (C.5)."""
    noise: float
    """Box-count noise (C.6), 1/D."""
    frames: int
    frames_scored_c: int
    """Frames with at least two grains (``c`` needs a nearest neighbour)."""
    grid: tuple[int, int]
    box_size_m: tuple[float, float]
    scan_speed_m_s: float
    t0_s: float
    t1_s: float
    exit_width_m: float

    @property
    def signal(self) -> Signal:
        return Signal(self.m, self.noise, self.frames)

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data (the keys of ``chute score --json``)."""
        out = self._asdict()
        out["grid"] = list(self.grid)
        out["box_size_m"] = list(self.box_size_m)
        return out


def frames_from_exits(
    x: ArrayLike,
    t: ArrayLike,
    exit_width_m: float,
    frames: int,
    *,
    scan_speed_m_s: float,
    t0_s: float,
    t1_s: float,
) -> Frames:
    """Cut exit records (``x`` metres from the left wall, ``t`` seconds) into frames."""
    xa = np.asarray(x, dtype=np.float64).ravel()
    ta = np.asarray(t, dtype=np.float64).ravel()
    if xa.shape != ta.shape:
        raise ValueError(f"x and t must have one value per grain; got {xa.shape} and {ta.shape}")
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
    return Frames(pts, window, scan_speed_m_s, t0_s, t1_s)


def score_frames(fr: Frames, box_m: float) -> FeedScore:
    """Nearest-neighbour statistic and box-count signal over the frames."""
    grid = grid_for(fr.window, box_m)
    cs = [nearest_neighbour(p, fr.window).c for p in fr.points if len(p) >= 2]
    if not cs:
        raise ValueError("no frame holds two grains: too few exits to score")
    s = signal([box_sd(box_counts(p, fr.window, grid)) for p in fr.points])
    c_se = float(np.std(cs, ddof=1) / np.sqrt(len(cs))) if len(cs) > 1 else float("nan")
    return FeedScore(
        n=int(sum(len(p) for p in fr.points)),
        c=float(np.mean(cs)),
        c_se=c_se,
        m=s.m,
        noise=s.noise,
        frames=len(fr.points),
        frames_scored_c=len(cs),
        grid=(grid.nx, grid.ny),
        box_size_m=(fr.window.width / grid.nx, fr.window.height / grid.ny),
        scan_speed_m_s=fr.scan_speed_m_s,
        t0_s=fr.t0_s,
        t1_s=fr.t1_s,
        exit_width_m=fr.window.width,
    )


def score_exits(
    x: ArrayLike,
    t: ArrayLike,
    vy: ArrayLike,
    exit_width_m: float,
    *,
    frames: int,
    box_m: float,
    scan_speed_m_s: float = 0.0,
    t0_s: float | None = None,
    t1_s: float | None = None,
) -> FeedScore:
    """Score one chute's exit records.

    The scan speed defaults (``0``) to the mean exit speed ``vy``; the time
    span defaults to the first and last exit times.
    """
    ta = np.asarray(t, dtype=np.float64)
    if ta.size < 2:
        raise ValueError(f"need at least 2 exit records to score; got {ta.size}")
    v = float(scan_speed_m_s)
    if v == 0:
        v = float(np.mean(np.asarray(vy, dtype=np.float64)))
    fr = frames_from_exits(
        x,
        ta,
        exit_width_m,
        frames,
        scan_speed_m_s=v,
        t0_s=float(ta.min()) if t0_s is None else t0_s,
        t1_s=float(ta.max()) if t1_s is None else t1_s,
    )
    return score_frames(fr, box_m)
