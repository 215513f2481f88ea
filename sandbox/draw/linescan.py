"""The line-scan exit image (``linescan_<chute>.png``): position across the exit
against exit time, as the sorter's camera sees the feed, grains drawn to scale, and a
zoom where the grains are densest, marked on the whole view."""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator
from numpy.typing import NDArray

from .grains import disks, fit_title, type_colours


def linescan_axes(
    ax: Any,
    chute: str,
    x: NDArray[np.float64],
    t: NDArray[np.float64],
    score: dict[str, Any],
    diameter_m: float,
    length_m: float | None = None,
    angles: NDArray[np.float64] | None = None,
) -> Any:
    """The line-scan exit image on ``ax``: ``x`` across against ``v (t - t0)``, with
    the frame boundaries of ``score`` (a chute's scores, as in ``summary.json``).
    Returns ``ax``."""
    v, t0, _, _ = _scan(score)
    _linescan_axes(ax, chute, score)
    turn = angles if angles is not None else np.zeros(x.size)
    disks(ax, x, v * (t - t0), diameter_m, color="k", length=length_m, angles=turn)
    fit_x_ticks(ax)
    return ax


TICK_LABEL_IN = 0.5
"""The room a tick label of the exit's width takes (inches): "0.125" at 10 pt and a gap."""


def fit_x_ticks(ax: Any) -> None:
    """As many x ticks as the Axes' drawn width has room for labels (an image drawn to
    scale on a small Axes can be a fraction of an inch wide), at least the two ends."""
    ax.apply_aspect()
    width_in = ax.get_window_extent().width / ax.figure.dpi
    ax.xaxis.set_major_locator(MaxNLocator(nbins=max(1, int(width_in / TICK_LABEL_IN))))


def linescan_figure(
    chute: str,
    x: NDArray[np.float64],
    t: NDArray[np.float64],
    score: dict[str, Any],
    diameter_m: float,
    length_m: float | None = None,
    angles: NDArray[np.float64] | None = None,
    mixture: tuple[NDArray[np.float64], NDArray[np.float64], list[str]] | None = None,
) -> Figure:
    """The line-scan exit image: x across against y = scan speed x (t - t0).

    Left: the whole recorded span with the frame boundaries; right: the middle frame
    at true scale, where single grains show, across the part of the exit where its
    grains are densest (marked on the left).
    ``mixture``: each grain's width and length and its type's name, for grains of
    several types (each type drawn in its own colour).
    """
    v, t0 = score["scan_speed_m_s"], score["t0_s"]
    y = v * (t - t0)
    _, _, length, _ = _scan(score)
    # as tall as the scan needs: the left panel is about 3 inches wide, drawn to scale
    tall = float(np.clip(3.0 * length / score["exit_width_m"] + 1.6, 4.2, 8.5))
    fig, (ax, az) = plt.subplots(1, 2, figsize=(9.5, tall), width_ratios=(1, 1.6))
    _linescan_axes(ax, chute, score)
    # the zoom window as wide against its height as its panel is, so that it fills it
    # (the panel less its labels and title, in inches)
    shape = (9.5 * 1.6 / 2.6 - 1.0) / max(tall - 1.4, 1.0)
    sel, (k, x0, zx, y0, y1) = _zoom_axes(az, x, y, score, diameter_m, shape)
    ax.add_patch(Rectangle((x0, y0), zx, y1 - y0, fill=False, edgecolor="tab:red", lw=1.0, ls="--"))
    fig.tight_layout()
    fit_x_ticks(ax)
    fit_x_ticks(az)
    turn = angles if angles is not None else np.zeros(x.size)
    d: float | NDArray[np.float64] = diameter_m
    long: float | NDArray[np.float64] | None = length_m
    colour: Any = "k"
    if mixture is not None:
        d, long, types = mixture
        colour = type_colours(fig, types)
    sub = (lambda a: a[sel]) if mixture is not None else (lambda a: a)
    enlarged = disks(ax, x, y, d, color=colour, length=long, angles=turn)
    zoom_enlarged = disks(
        az, x[sel], y[sel], sub(d), color=sub(colour), length=sub(long), angles=turn[sel]
    )
    size = (
        f"{1e3 * diameter_m:g} mm"
        if length_m is None
        else f"{1e3 * length_m:g} x {1e3 * diameter_m:g} mm"
    )
    zoom_title = (
        f"about frame {k + 1} of {score['frames']}, x {x0:.3g} to {x0 + zx:.3g} m "
        "(red on the left), "
        f"grains {'enlarged' if zoom_enlarged else 'to scale'} ({size})"
    )
    az.set_title(fit_title(zoom_title, 4.0), fontsize=9)  # the zoom panel can be narrow
    if enlarged:
        fig.text(0.01, 0.005, "left: grains drawn enlarged to stay visible", fontsize=8)
    return fig


def _scan(score: dict[str, Any]) -> tuple[float, float, float, int]:
    """Scan speed, start time, scan length of the whole span, and frames of a score."""
    v, t0, t1 = score["scan_speed_m_s"], score["t0_s"], score["t1_s"]
    return v, t0, v * (t1 - t0), score["frames"]


def _linescan_axes(ax: Any, chute: str, score: dict[str, Any]) -> None:
    """The whole recorded span: frame boundaries, scan length and exit time."""
    v, t0, length, frames = _scan(score)
    ax.set_xlim(0, score["exit_width_m"])
    ax.set_ylim(length, 0)
    ax.set_aspect("equal")
    for k in range(1, frames):
        ax.axhline(k * length / frames, color="tab:blue", lw=0.4, alpha=0.5)
    ax.set_xlabel("x across the exit, from the left wall (m)")
    ax.set_ylabel(f"scan length  v (t - t0)  (m),  v = {v:.3g} m/s")
    sec = ax.secondary_yaxis("right", functions=(lambda s: t0 + s / v, lambda s: (s - t0) * v))
    sec.set_ylabel("exit time t (s)")
    ax.set_title(
        f"{chute}: line-scan exit image\n{score['n']} grains, {frames} frames (blue lines)",
        fontsize=9,
    )


ZOOM_GRAINS = 60
"""About how many grains the line-scan zoom shows on average."""


def _zoom_axes(
    az: Any,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    score: dict[str, Any],
    diameter_m: float,
    shape: float = 1.5,
) -> tuple[NDArray[np.bool_], tuple[int, float, float, float, float]]:
    """The zoom about the middle frame, at the across-exit window where the grains are
    densest (a feed that leaves part of the exit empty is zoomed where it is), ``shape``
    times as wide as tall and large enough to hold some ``ZOOM_GRAINS`` grains; returns
    the grains in it, the middle frame's index, the window's left edge and width, and
    its top and bottom."""
    _, _, length, frames = _scan(score)
    width = score["exit_width_m"]
    k = frames // 2
    # a window that holds about ZOOM_GRAINS grains on average, at least the middle
    # frame's height, at most the exit's width and the scan's length; on that frame
    per_area = max(x.size, 1) / (width * length)
    tall = float(np.clip(math.sqrt(ZOOM_GRAINS / (shape * per_area)), length / frames, length))
    zx = min(width, shape * tall)
    tall = min(zx / shape, length)
    mid = (k + 0.5) * length / frames
    y0 = float(np.clip(mid - 0.5 * tall, 0.0, length - tall))
    y1 = y0 + tall
    in_frame = x[(y >= y0) & (y <= y1)]
    starts = np.linspace(0.0, width - zx, 61)
    counts = [np.count_nonzero((in_frame >= a) & (in_frame <= a + zx)) for a in starts]
    x0 = float(starts[int(np.argmax(counts))])
    az.set_xlim(x0, x0 + zx)
    az.set_ylim(y1, y0)
    az.set_aspect("equal")
    sel = (y >= y0 - diameter_m) & (y <= y1 + diameter_m)
    sel &= (x >= x0 - diameter_m) & (x <= x0 + zx + diameter_m)
    az.set_xlabel("x across the exit (m)")
    az.set_ylabel("v (t - t0) (m)")
    return sel, (k, x0, zx, y0, y1)
