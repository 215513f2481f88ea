"""Pictures of a run, drawn from its records.

Each ``*_figure`` function returns a :class:`~matplotlib.figure.Figure`; saving it is
the run folder's job (:func:`sandbox.store.folder.save_figure`), so nothing here writes
files. The panels they are made of draw onto a given :class:`~matplotlib.axes.Axes`
(``linescan_axes``, ``snapshot_axes``, ``score_axes``, ``ladder_axes``), for scripts
and notebooks. No backend is chosen here: the command line chooses Agg, a notebook
keeps its own.

- ``snapshot.png``: every chute side by side with its grains at one time;
- ``linescan_<chute>.png``: the Sortex-style line-scan image of the exit
  (position across against exit time, grains drawn to scale);
- ``scores.png``: the clustering scores per chute;
- ``dispersion.png``: dispersion and Morisita's index against box size.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import LogLocator
from numpy.typing import NDArray

from ..geometry import Chute
from .grains import disks, fit_title, type_colours
from .linescan import linescan_axes, linescan_figure

__all__ = [
    "LADDER_PANELS",
    "dispersion_figure",
    "ladder_axes",
    "linescan_axes",
    "linescan_figure",
    "score_axes",
    "scores_figure",
    "snapshot_axes",
    "snapshot_figure",
]


GrainKind = tuple[str, float, float | None]
"""A grain type as drawn: its name, width (a disk's diameter) and length (None: a disk)."""


def grain_sizes(
    pos: NDArray[np.float64], kinds: Sequence[GrainKind]
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None, list[str]]:
    """Each grain's width, length (None: all disks) and type name from a snapshot's
    type and size columns (``SNAPSHOT_COLUMNS``; a snapshot without them: type 0, size 1).

    >>> pos = np.array([[0, 0, 0, 1, 1.1], [0, 0, 0, 0, 0.9]])
    >>> w, l, names = grain_sizes(pos, [("small", 1e-3, None), ("large", 2e-3, None)])
    >>> w.tolist(), l, names
    ([0.0022, 0.0009000000000000001], None, ['large', 'small'])
    """
    n = len(pos)
    k = pos[:, 3].astype(np.int64) if pos.shape[1] >= 5 else np.zeros(n, np.int64)
    scale = pos[:, 4] if pos.shape[1] >= 5 else np.ones(n)
    if k.size and (k.min() < 0 or k.max() >= len(kinds)):
        raise ValueError(f"snapshot grain types {sorted(set(k.tolist()))} beyond {len(kinds)}")
    widths = np.array([w for _, w, _ in kinds])[k] * scale
    if all(length is None for _, _, length in kinds):
        return widths, None, [kinds[i][0] for i in k]
    lengths = np.array([w if length is None else length for _, w, length in kinds])[k] * scale
    return widths, lengths, [kinds[i][0] for i in k]


def snapshot_figure(
    chutes: Sequence[Chute],
    snaps: dict[str, dict[float, NDArray[np.float64]]],
    diameter_m: float,
    length_m: float | None = None,
    kinds: Sequence[GrainKind] | None = None,
) -> tuple[Figure, float] | None:
    """All chutes at the snapshot time when the grains spread furthest, and that time
    (None without snapshots). With ``kinds`` (the grain types), each grain is drawn at
    its own size, and a mixture's types each in a colour of their own.

    Parameters
    ----------
    chutes : sequence of Chute
        The chutes, one panel each.
    snaps : dict
        Per chute, its snapshots: time to an array of rows ``x, y, angle``.
    diameter_m : float
        The grains' diameter (rice: their width).
    length_m : float or None
        Rice's length; None draws disks.
    kinds : sequence of GrainKind or None
        The grain types, to draw each at its own size and colour.

    Returns
    -------
    tuple of (matplotlib.figure.Figure, float) or None
        The figure and the snapshot time it shows; None without snapshots.
    """
    times = sorted({t for s in snaps.values() for t in s})
    if not times:
        return None

    def extent(t: float) -> tuple[float, int]:
        ys = [s[t][:, 1] for s in snaps.values() if t in s and len(s[t])]
        return (float(max(y.max() - y.min() for y in ys)) if ys else 0.0, sum(len(y) for y in ys))

    t_best = max(times, key=extent)  # the time the flow spreads furthest down the chutes
    span = max(
        max(w[:, 0].max() for w in c.walls()) - min(w[:, 0].min() for w in c.walls())
        for c in chutes
    )
    fig, axes = plt.subplots(
        1, len(chutes), figsize=(2.6 * len(chutes) + 0.6, 6.8), sharey=True, squeeze=False
    )
    inches = 2.6 * len(chutes) + 0.6
    fig.suptitle(
        fit_title(f"Grains on the chutes at t = {t_best:g} s (red dashes: exit line)", inches),
        fontsize=10,
    )
    for ax, chute in zip(axes[0], chutes, strict=True):
        _chute_frame(ax, chute, span)
        pos = snaps.get(chute.name, {}).get(t_best)
        ax.set_title(f"{chute.name}\n{0 if pos is None else len(pos)} grains", fontsize=10)
    axes[0][0].set_ylim(max(c.length_m for c in chutes) + 0.03, -0.03)
    axes[0][0].set_ylabel("y down the chute (m)")
    fig.tight_layout()
    enlarged = False
    kinds = list(kinds) if kinds else [("grain", diameter_m, length_m)]
    drawn = {c.name: snaps.get(c.name, {}).get(t_best) for c in chutes}
    every = [p for p in drawn.values() if p is not None and len(p)]
    names = [n for p in every for n in grain_sizes(p, kinds)[2]]
    colours = iter(type_colours(fig, names)) if len(kinds) > 1 and names else None
    for ax, chute in zip(axes[0], chutes, strict=True):
        pos = drawn[chute.name]
        if pos is not None and len(pos):
            d, long, _ = grain_sizes(pos, kinds)
            colour: Any = "tab:brown"
            if colours is not None:
                colour = np.array([next(colours) for _ in range(len(pos))], dtype=object)
            enlarged |= disks(ax, pos[:, 0], pos[:, 1], d, color=colour, length=long,
                              angles=pos[:, 2])  # fmt: skip
    if enlarged:  # said in the title: a footnote would sit on the last x label
        fig.suptitle(
            fit_title(
                f"Grains on the chutes at t = {t_best:g} s (red dashes: exit line); "
                "grains drawn enlarged to stay visible",
                inches,
            ),
            fontsize=10,
        )
        fig.tight_layout()
    return fig, t_best


def _chute_frame(ax: Any, chute: Chute, span: float) -> None:
    """A chute's walls and exit line, ``span`` metres across, at true aspect."""
    left, right = chute.walls()
    for wall in (left, right):
        ax.plot(wall[:, 0], wall[:, 1], color="k", lw=1.2)
    ax.axhline(chute.exit_y, color="tab:red", lw=0.8, ls="--")
    ax.set_aspect("equal")
    mid = 0.5 * (
        min(left[:, 0].min(), right[:, 0].min()) + max(left[:, 0].max(), right[:, 0].max())
    )
    ax.set_xlim(mid - 0.5 * span - 0.01, mid + 0.5 * span + 0.01)
    ax.set_xlabel("x across (m)")


def snapshot_axes(
    ax: Any,
    chute: Chute,
    positions: NDArray[np.float64],
    diameter_m: float,
    length_m: float | None = None,
) -> Any:
    """One chute with its grains: ``positions`` of shape (n, 3), x, y, angle (a row of
    ``snapshots.npz``). Rice (``length_m``) is drawn as ellipses at each grain's angle.
    Returns ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    chute : Chute
        The chute, whose walls are drawn.
    positions : numpy.ndarray
        The grains, shape (n, 3): x, y in metres and the angle in radians.
    diameter_m : float
        The grains' diameter (rice: their width).
    length_m : float or None
        Rice's length; None draws disks.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    walls = chute.walls()
    _chute_frame(ax, chute, max(w[:, 0].max() for w in walls) - min(w[:, 0].min() for w in walls))
    ax.set_ylim(chute.length_m + 0.03, -0.03)
    ax.set_ylabel("y down the chute (m)")
    ax.set_title(f"{chute.name}: {len(positions)} grains", fontsize=10)
    if len(positions):
        disks(ax, positions[:, 0], positions[:, 1], diameter_m, length=length_m,
               angles=positions[:, 2])  # fmt: skip
    return ax


def score_axes(
    ax: Any, scores: dict[str, dict[str, Any]], key: str = "yield_loss", error: str | None = None
) -> Any:
    """A bar per chute of one score (``scores`` as in ``summary.json``), with ``error``
    (default: ``<key>_se`` where the scores have it) as error bars, on the scale and
    with the label of ``scores.png`` where it draws that score (the yield loss in
    percent). Returns ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    scores : dict
        Per chute, its scores as in ``summary.json``.
    key : str
        Which score.
    error : str or None
        Which key holds the error bars; None for ``<key>_se``.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    names = list(scores)
    missing = [n for n in names if key not in (scores[n] or {})]
    if missing:
        raise ValueError(f"key = {key!r} is not allowed: not a score of chute {missing[0]!r}")
    pos = np.arange(len(names))
    panel = next((p for p in SCORE_PANELS if p[0] == key), None)
    scale, label = (panel[1], panel[2]) if panel else (1.0, key)
    error = error or (f"{key}_se" if all(f"{key}_se" in scores[n] for n in names) else None)
    values = [scale * scores[n][key] for n in names]
    yerr = [scale * scores[n][error] for n in names] if error else None
    ax.bar(pos, values, yerr=yerr, capsize=4)
    ax.set_xticks(pos, names)
    ax.set_ylabel(label)
    return ax


SCORE_PANELS = (
    ("yield_loss", 100.0, "yield loss (%)", "good grains lost with the defects"),
    ("collateral_index", 1.0, "collateral index (1: random)", "hits per defect / a random feed's"),
    ("c_donnelly", 1.0, "nearest-neighbour c (0: random)", "edge-corrected (Donnelly)"),
    ("dispersion", 1.0, "index of dispersion (1: random)", "box counts: variance / mean"),
)
"""The panels of ``scores.png``: score, display scale, axis label, title."""


def _standard_error(score: dict[str, Any], key: str) -> float:
    """A score's standard error: its own ``_se``, or for the index of dispersion its
    spread over frames / sqrt(frames); 0 where there is none (the yield loss)."""
    if f"{key}_se" in score:
        return float(score[f"{key}_se"])
    if key == "dispersion":
        return float(score["dispersion_noise"]) / math.sqrt(score["frames"])
    return 0.0


def scores_figure(scores: dict[str, dict[str, Any]]) -> Figure:
    """The scores an engineer acts on, a bar per chute: the yield lost to collateral
    ejection, the collateral index, and two clustering measures that a random feed
    reads as 0 and 1 (error bars: standard errors where the scores have them).

    Parameters
    ----------
    scores : dict
        Per chute, its scores as in ``summary.json``.

    Returns
    -------
    matplotlib.figure.Figure
        The figure of ``scores.png``.
    """
    names = list(scores)
    pos = np.arange(len(names))
    fig, axes = plt.subplots(1, len(SCORE_PANELS), figsize=(3.4 * len(SCORE_PANELS), 3.8))
    for ax, (key, scale, label, title) in zip(axes, SCORE_PANELS, strict=True):
        values = [scale * float(scores[n][key]) for n in names]
        err = [scale * _standard_error(scores[n], key) for n in names]
        ax.bar(pos, values, yerr=err, capsize=4, color="tab:blue")
        random_value = {"collateral_index": 1.0, "c_donnelly": 0.0, "dispersion": 1.0}.get(key)
        if random_value is not None:
            ax.axhline(random_value, color="k", lw=0.8, ls="--")
        ax.set_xticks(pos, names, rotation=20)
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=8)
    fig.suptitle("Scores per chute (dashes: a random feed)", fontsize=10)
    fig.tight_layout()
    return fig


P_FLOOR = 1e-20
"""Chi-square p-values below this are drawn on it (they reach 1e-200 and underflow to 0
for strongly clustered feeds; all of them mean clustered)."""


LADDER_PANELS = {
    "dispersion": ("index of dispersion (variance / mean)", 1.0),
    "morisita": ("Morisita's index", 1.0),
    "morisita_std": ("standardised Morisita (Smith-Gill)", 0.0),
    "chi2_p": ("chi-square p-value (small: clustered)", None),
}
"""The count statistics against box size: axis label and the value of a random feed."""


def ladder_axes(
    ax: Any, ladders: dict[str, list[Any]], statistic: str = "dispersion", legend: bool = True
) -> Any:
    """One count statistic against box size, a line per chute (error bars: standard
    errors over frames), with a legend of the chutes unless ``legend`` is False;
    ``ladders`` as :func:`sandbox.app.scoring.run_ladders` gives them. Returns ``ax``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    ladders : dict
        Per chute, its rungs.
    statistic : str
        Which statistic of a rung: a key of :data:`LADDER_PANELS`.
    legend : bool
        Draw a legend of the chutes.

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    if statistic not in LADDER_PANELS:
        raise ValueError(f"statistic = {statistic!r} is not allowed: one of {list(LADDER_PANELS)}")
    what, random_value = LADDER_PANELS[statistic]
    floored = False
    for name, rungs in ladders.items():
        b = 1e3 * np.array([r.box_m for r in rungs])
        values = np.array([getattr(r, statistic) for r in rungs], dtype=float)
        if statistic == "chi2_p":  # p underflows to 0 for strong clustering: draw a floor
            low = values < P_FLOOR
            floored |= bool(low.any())
            values = np.maximum(values, P_FLOOR)
            line = ax.plot(b, values, marker="o", ms=3, label=name)[0]
            ax.plot(b[low], values[low], "v", ms=7, color=line.get_color())
            continue
        se = [getattr(r, f"{statistic}_se") for r in rungs]
        ax.errorbar(b, values, yerr=se, marker="o", ms=3, capsize=2, label=name)
    ticks = sorted({float(1e3 * r.box_m) for rungs in ladders.values() for r in rungs})
    if random_value is not None:
        ax.axhline(random_value, color="k", lw=0.8, ls="--")
    if statistic == "morisita_std":
        for v in (-0.5, 0.5):
            ax.axhline(v, color="k", lw=0.6, ls=":")
    if statistic == "chi2_p":
        ax.set_yscale("log")
        ax.set_ylim(P_FLOOR / 10, 3.0)
        ax.yaxis.set_major_locator(LogLocator(base=10, numticks=6))
        ax.axhline(0.05, color="k", lw=0.6, ls=":")
        if floored:
            ax.text(0.97, 0.55, f"\u25bc: p below {P_FLOOR:g}\n(underflows), drawn at it",
                    transform=ax.transAxes, fontsize=8, ha="right")  # fmt: skip
    ax.set_xscale("log")
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_xlabel("box size (mm)")
    ax.set_ylabel(what)
    ax.set_title(what.split(" (")[0], fontsize=9)
    if legend and ladders:
        ax.legend(fontsize=8)
    return ax


def dispersion_figure(ladders: dict[str, list[Any]]) -> Figure:
    """Index of dispersion, Morisita's index (plain and standardised) and the chi-square
    p-value against box size, per chute (error bars: standard errors over frames).

    Parameters
    ----------
    ladders : dict
        Per chute, its rungs (:func:`sandbox.app.scoring.run_ladders`).

    Returns
    -------
    matplotlib.figure.Figure
        Four panels, one per statistic.
    """
    fig, axes = plt.subplots(2, 2, figsize=(9.5, 7.0))
    for i, (ax, statistic) in enumerate(zip(axes.flat, LADDER_PANELS, strict=True)):
        ladder_axes(ax, ladders, statistic, legend=i == 0)
    fig.suptitle(
        "Box counts against box size. A random feed reads 1 on the index of dispersion and "
        "Morisita's index (dashes)\nand within \u00b10.5 on the standardised Morisita (dots); "
        "above is clustered; below, at grain-sized boxes, grains cannot overlap",
        fontsize=9,
    )
    fig.tight_layout()
    return fig
