"""The capacity chart: yield loss and collateral index against throughput, a line per
chute with its replicates' 95% CI, and each chute's capacity at the target marked
with its interval (:mod:`analysis.capacity`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from analysis.capacity import CURVE_METRICS, Curve, leaders

__all__ = ["capacity_axes", "capacity_figure", "headline"]


def headline(found: Sequence[Curve], unit: str) -> str:
    """The chart title's winner, as the ranking has it: the highest capacity, or every
    chute whose capacity is above the rates tried (they cannot be told apart there);
    "" where every capacity is below the ladder.

    Parameters
    ----------
    found : sequence of Curve
        Per chute, its ladder of rungs and its capacity.
    unit : str
        The throughput's unit.

    Returns
    -------
    str
        The winner in words, or ``""``.
    """
    first = leaders(found)
    if not first:
        return ""
    if len(first) == 1:
        return f"; highest: {first[0].chute}, {first[0].capacity.text(unit)}"
    names = ", ".join(c.chute for c in first[:-1]) + f" and {first[-1].chute}"
    top = first[0].capacity.highest
    return f"; highest: {names}, above the highest rate tried (> {top:.4g} {unit})"


def capacity_axes(
    ax: Any, found: Sequence[Curve], metric: str, target: float | None, unit: str
) -> Any:
    """One score against throughput on ``ax``: a line per chute through the rung means,
    the 95% CI as a band (never below 0: neither score can be); with ``target`` (yield
    loss only), the target line and each capacity with its interval on it.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    found : sequence of Curve
        Per chute, its ladder of rungs and its capacity (:mod:`analysis.capacity`).
    metric : str
        Which score: a key of :data:`analysis.capacity.CURVE_METRICS`.
    target : float or None
        The yield-loss target; None draws no target line.
    unit : str
        The throughput's unit on the x axis (``"t/h"`` or ``"t/h per m"``).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    title, scale = next((t, s) for k, t, s in CURVE_METRICS if k == metric)
    colours = [f"C{i}" for i in range(len(found))]
    for colour, c in zip(colours, found, strict=True):
        rs = c.rungs[metric]
        x = np.array([r.rate for r in rs])
        m = np.array([r.mean for r in rs]) * scale
        lo = np.clip(np.array([r.lo for r in rs]) * scale, 0.0, None)
        hi = np.array([r.hi for r in rs]) * scale
        ax.plot(x, m, marker="o", ms=4, color=colour, label=c.chute)
        if np.isfinite(lo).all() and np.isfinite(hi).all():
            ax.fill_between(x, lo, hi, color=colour, alpha=0.18, lw=0)
        cap = c.capacity
        if target is not None and cap.rate is not None:
            left = cap.rate - (cap.lo if cap.lo is not None else cap.lowest)
            right = (cap.hi if cap.hi is not None else cap.highest) - cap.rate
            err = [[left], [right]] if cap.has_ci else None
            ax.errorbar(
                [cap.rate],
                [target * scale],
                xerr=err,
                fmt="D",
                ms=7,
                color=colour,
                mec="k",
                capsize=4,
                zorder=5,
            )
    if target is not None:
        ax.axhline(target * scale, color="k", ls="--", lw=0.9)
        ax.annotate(
            f"target {target * scale:g}%",
            (0.01, target * scale),
            xycoords=("axes fraction", "data"),
            textcoords="offset points",
            xytext=(2, 3),
            fontsize=8,
        )
    if metric == "collateral_index":
        ax.axhline(1.0, color="0.4", lw=0.8, ls=":")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel(f"throughput ({unit})")
    ax.set_ylabel(title)
    ax.grid(alpha=0.3)
    return ax


def capacity_figure(found: Sequence[Curve], target: float, unit: str) -> Figure:
    """The capacity chart of ``chute capacity`` and of the report.

    Parameters
    ----------
    found : sequence of Curve
        Per chute, its ladder of rungs and its capacity (:mod:`analysis.capacity`).
    target : float
        The yield-loss target.
    unit : str
        The throughput's unit on the x axis.

    Returns
    -------
    matplotlib.figure.Figure
        The chart, its title naming the winner.
    """
    fig = Figure(figsize=(10.0, 4.0))
    axes = fig.subplots(1, 2)
    capacity_axes(axes[0], found, "yield_loss", target, unit)
    capacity_axes(axes[1], found, "collateral_index", None, unit)
    axes[0].legend(fontsize=8, title="chute (diamond: capacity, 95% CI)", title_fontsize=7)
    reps = sorted({r.replicates for c in found for r in c.rungs["yield_loss"]})
    n = f"{reps[0]}" if len(reps) == 1 else f"{reps[0]}-{reps[-1]}"
    lead = headline(found, unit)
    fig.suptitle(
        f"Capacity at {100 * target:g}% yield loss{lead}\n"
        f"replicate means over {n} seeds, bands: 95% CI",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
