"""The scores of one feed: the thesis's (App. C) and the corrected ones, from the
line-scan frames of :mod:`analysis.linescan` (docs/theory.md §4): the nearest-neighbour
statistic and its edge corrections, box counts and their dispersion, each against the
hard-core null, the collateral ejection of an ejector array, and touching groups."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from .boxcount import BoxTiling, Signal, box_counts, box_sd, signal, tiling_for
from .counts import count_stats
from .ejection import EjectorArray, collateral
from .linescan import Frames, Outline, Outlines, frames_from_exits, mean_se, outlines_of
from .nearest import donnelly, guard_corrected, kaplan_meier, nearest_neighbour
from .nulls import NullSummary, hard_core_nulls
from .patterns import Window
from .shapes import PlacedOutlines, cluster_size_counts, touching_clusters

#: Hard-core null patterns drawn per frame for ``c_km_null``.
NULL_TRIALS = 10


#: Default gap (metres) below which two grains count as touching: about a line-scan
#: camera's pixel, so touching grains are the ones the camera sees as one blob.
TOUCH_GAP_M = 1e-4


class FeedScore(NamedTuple):
    """The scores of one feed (one chute of one run): the thesis's and the corrected ones."""

    n: int
    """PlacedOutlines scored."""
    c: float
    """Nearest-neighbour statistic (C.1), mean over frames, uncorrected."""
    c_se: float
    """Standard error of ``c`` over frames."""
    m: float
    """Box-count signal (C.5)."""
    noise: float
    """Box-count noise (C.6), 1/D."""
    c_donnelly: float
    """Edge-corrected nearest-neighbour statistic r / E[r] - 1 (Donnelly), mean over frames."""
    c_donnelly_se: float
    c_guard: float
    """Border (guard area) form of c, mean over frames (nan where a frame is too narrow)."""
    c_guard_se: float
    c_km: float
    """Kaplan-Meier form of c, mean over frames."""
    c_km_se: float
    c_km_null: float
    """``c_km`` expected of random non-overlapping grains at the same coverage (hard-core null)."""
    c_km_null_sd: float
    """Spread of that null's frame mean."""
    c_km_z: float
    """(c_km - c_km_null) / c_km_null_sd: 0 for a random feed of real grains, < 0 clustered."""
    dispersion_null: float
    """The index of dispersion of the hard-core null (below 1: grains do not overlap)."""
    dispersion_null_sd: float
    dispersion_z: float
    """(ID - null) / null sd over the frames with a null: 0 random, > 0 clustered."""
    morisita_null: float
    morisita_null_sd: float
    morisita_z: float
    dispersion: float
    """Index of dispersion of the box counts, mean over frames (1 random)."""
    dispersion_noise: float
    """Spread of the per-frame index of dispersion, 1/D like (C.6)."""
    morisita: float
    """Morisita's index, mean over frames (1 random)."""
    chi2_p: float
    """Upper-tail p-value of the frames' chi-square statistics pooled (small: clustered)."""
    collateral_hits: float
    """Good grains hit per defect by the air jets."""
    collateral_hits_se: float
    p_no_collateral: float
    yield_loss: float
    """Good grains ejected / good grains at the ejector's defect fraction."""
    removal_efficiency: float
    """Defects removed / defects: the footprint covers at least the ejector's
    ``removal_threshold`` of the defect's outline (the other side of ``yield_loss``)."""
    removal_efficiency_se: float
    collateral_index: float
    """``collateral_hits`` over its value for a random feed of equal density (1 random)."""
    collateral_index_se: float
    """Standard error of ``collateral_index`` from its null alone (0: exact null, disks)."""
    touching_fraction: float
    """PlacedOutlines in a touching group of two or more (outline gaps below ``touch_gap_m``)."""
    touching_mean_size: float
    """Size of the touching group a grain belongs to, mean over grains (1: none touch)."""
    cluster_sizes: tuple[int, ...]
    """``cluster_sizes[s]``: how many touching groups have ``s`` grains."""
    touch_gap_m: float
    outlines: str
    """What the outline measures saw: ``disk`` or ``rounded rectangle``."""
    frames: int
    frames_scored_c: int
    """Frames with enough grains for ``c`` (2; 7 for ``c_donnelly``)."""
    grid: tuple[int, int]
    box_size_m: tuple[float, float]
    scan_speed_m_s: float
    t0_s: float
    t1_s: float
    exit_width_m: float

    @property
    def signal(self) -> Signal:
        return Signal(self.m, self.noise, self.frames)

    @property
    def dispersion_signal(self) -> Signal:
        return Signal(self.dispersion, self.dispersion_noise, self.frames)

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data (the keys of ``chute score --json``).

        Returns
        -------
        dict
            Score name to value.
        """
        out = self._asdict()
        out["grid"] = list(self.grid)
        out["box_size_m"] = list(self.box_size_m)
        out["cluster_sizes"] = list(self.cluster_sizes)
        return out


def _km(points: NDArray[np.float64], window: Window, grid: BoxTiling) -> float:
    return _or_nan(kaplan_meier, points, window)


def _count(key: str) -> Callable[..., float]:
    def f(points: NDArray[np.float64], window: Window, grid: BoxTiling) -> float:
        c = box_counts(points, window, grid)
        return float(getattr(count_stats(c), key)) if c.sum() >= 2 else math.nan

    return f


_NULL_STATS: dict[str, Callable[..., float]] = {
    "c_km": _km,
    "dispersion": _count("dispersion"),
    "morisita": _count("morisita"),
}


"""The statistics read against the hard-core null, per frame."""


def _against_null(per_frame: list[NullSummary]) -> NullSummary:
    """Frame means of a statistic and of its null; the null's spread is the standard
    deviation of a mean of that many null frames."""
    obs = [h.observed for h in per_frame]
    means = [h.null_mean for h in per_frame]
    var = [h.null_sd**2 for h in per_frame]
    ok = np.isfinite(obs) & np.isfinite(means) & np.isfinite(var)
    if not ok.any():
        return NullSummary(math.nan, math.nan, math.nan, math.nan, NULL_TRIALS)
    o = float(np.mean(np.asarray(obs)[ok]))
    m = float(np.mean(np.asarray(means)[ok]))
    sd = float(np.sqrt(np.mean(np.asarray(var)[ok]) / ok.sum()))
    return NullSummary(o, m, sd, (o - m) / sd if sd > 0 else math.nan, NULL_TRIALS)


def _or_nan(
    f: Callable[[NDArray[np.float64], Window], Any], points: NDArray[np.float64], window: Window
) -> float:
    """An edge-corrected c, or nan where the frame cannot support it (too narrow)."""
    try:
        return float(f(points, window).c)
    except ValueError:
        return float("nan")


def score_frames(
    fr: Frames,
    box_m: float,
    radius_m: float,
    ejector: EjectorArray,
    rng: np.random.Generator | int | None = 0,
    outline: Outlines | None = None,
    touch_gap_m: float = TOUCH_GAP_M,
) -> FeedScore:
    """All scores over the frames; the collateral figures over the whole span.

    PlacedOutlines are disks of ``radius_m`` unless ``outline`` is given (then the frames
    must carry angles): the hard-core null, the collateral hits and the touching
    groups then use each grain's rounded rectangle (a tuple of outlines: one per
    grain type, with the frames' ``type_indices``). ``rng`` draws the ejector
    timing errors and the nulls (seeded by default: a score is a pure function
    of the records).

    Parameters
    ----------
    fr : Frames
        The line-scan frames (:func:`~analysis.frames_from_exits`).
    box_m : float
        The box size (m).
    radius_m : float
        The grains' radius (disks).
    ejector : EjectorArray
        The air jets.
    rng : Generator or int or None
        The ejector's timing errors and the nulls' draws (seeded by default).
    outline : Outlines, optional
        The grains' outline, or one per grain type.
    touch_gap_m : float
        Outline gaps below this count as touching.

    Returns
    -------
    FeedScore
        Every score of the feed.
    """
    if outline is not None and fr.angles is None:
        raise ValueError("scoring with grain outlines needs each grain's angle")
    if not (touch_gap_m >= 0 and math.isfinite(touch_gap_m)):
        raise ValueError(f"touch gap {touch_gap_m!r} m is not allowed: a finite number >= 0")
    grid = tiling_for(fr.window, box_m)
    nn = _nearest_scores(fr)
    # A child stream: the null draws leave the ejector timing draws below unchanged.
    null = _null_scores(fr, grid, radius_m, outline, np.random.default_rng(rng).spawn(1)[0])
    counts = _count_scores(fr, grid)
    pts, whole, shapes = _whole_span(fr, radius_m, outline)
    col = collateral(
        pts,
        whole,
        radius_m,
        ejector,
        fr.scan_speed_m_s,
        rng,
        outlines=None if outline is None else shapes,
    )
    touch = _touching(shapes, touch_gap_m)
    ck = null["c_km"]
    return FeedScore(
        n=int(sum(len(p) for p in fr.points)),
        c=nn.c[0],
        c_se=nn.c[1],
        m=counts.signal.m,
        noise=counts.signal.noise,
        c_donnelly=nn.donnelly[0],
        c_donnelly_se=nn.donnelly[1],
        c_guard=nn.guard[0],
        c_guard_se=nn.guard[1],
        c_km=nn.km[0],
        c_km_se=nn.km[1],
        c_km_null=ck.null_mean,
        c_km_null_sd=ck.null_sd,
        c_km_z=(nn.km[0] - ck.null_mean) / ck.null_sd if ck.null_sd > 0 else math.nan,
        dispersion_null=null["dispersion"].null_mean,
        dispersion_null_sd=null["dispersion"].null_sd,
        dispersion_z=null["dispersion"].z,
        morisita_null=null["morisita"].null_mean,
        morisita_null_sd=null["morisita"].null_sd,
        morisita_z=null["morisita"].z,
        dispersion=counts.dispersion.m,
        dispersion_noise=counts.dispersion.noise,
        morisita=counts.morisita,
        chi2_p=counts.chi2_p,
        collateral_hits=col.mean_hits,
        collateral_hits_se=col.hits_se,
        p_no_collateral=col.p_no_collateral,
        yield_loss=col.yield_loss,
        removal_efficiency=col.removal_efficiency,
        removal_efficiency_se=col.removal_se,
        collateral_index=col.ratio_to_random,
        collateral_index_se=col.ratio_to_random * col.null_se / col.null_mean_hits
        if col.null_mean_hits > 0
        else math.nan,
        touching_fraction=touch.fraction,
        touching_mean_size=touch.mean_size,
        cluster_sizes=touch.sizes,
        touch_gap_m=float(touch_gap_m),
        outlines=_outline_words(outline),
        frames=len(fr.points),
        frames_scored_c=nn.frames,
        grid=(grid.nx, grid.ny),
        box_size_m=(fr.window.width / grid.nx, fr.window.height / grid.ny),
        scan_speed_m_s=fr.scan_speed_m_s,
        t0_s=fr.t0_s,
        t1_s=fr.t1_s,
        exit_width_m=fr.window.width,
    )


class _Nearest(NamedTuple):
    """Means and standard errors over frames of c and its edge-corrected forms."""

    c: tuple[float, float]
    donnelly: tuple[float, float]
    guard: tuple[float, float]
    km: tuple[float, float]
    frames: int  # frames scored for c (two grains or more)


def _nearest_scores(fr: Frames) -> _Nearest:
    """c (C.1) over the frames with two grains, the corrected forms over those with
    seven (fewer cannot support an edge correction)."""
    cs = [nearest_neighbour(p, fr.window).c for p in fr.points if len(p) >= 2]
    if not cs:
        raise ValueError("no frame holds two grains: too few exits to score")
    cd = [donnelly(p, fr.window).c for p in fr.points if len(p) >= 7]
    cg = [_or_nan(guard_corrected, p, fr.window) for p in fr.points if len(p) >= 7]
    ck = [_or_nan(kaplan_meier, p, fr.window) for p in fr.points if len(p) >= 7]
    return _Nearest(
        mean_se(cs),
        mean_se(cd),
        mean_se([v for v in cg if np.isfinite(v)]),
        mean_se([v for v in ck if np.isfinite(v)]),
        len(cs),
    )


def _null_scores(
    fr: Frames,
    grid: BoxTiling,
    radius_m: float,
    outline: Outlines | None,
    gen: np.random.Generator,
) -> dict[str, NullSummary]:
    """c_km, ID and Morisita of every frame of seven grains or more against their
    hard-core null, in one pass (``hard_core_nulls`` measures the frame too)."""
    nulls: dict[str, list[NullSummary]] = {k: [] for k in _NULL_STATS}
    for k, p in enumerate(fr.points):
        if len(p) < 7:
            continue
        shape = (
            2 * radius_m
            if outline is None or fr.angles is None
            else outlines_of(
                outline, p, fr.angles[k], fr.type_indices[k] if fr.type_indices else None
            )
        )
        h = hard_core_nulls(
            p,
            fr.window,
            shape,
            {key: functools.partial(f, grid=grid) for key, f in _NULL_STATS.items()},
            NULL_TRIALS,
            gen,
        )
        for key in _NULL_STATS:
            nulls[key].append(h[key])
    return {key: _against_null(v) for key, v in nulls.items()}


class _Counts(NamedTuple):
    """The box-count figures over the frames."""

    signal: Signal  # (C.4)-(C.6): the standard deviation of counts
    dispersion: Signal  # the index of dispersion, mean and noise over frames
    morisita: float
    chi2_p: float  # the frames' chi-square statistics pooled


def _count_scores(fr: Frames, grid: BoxTiling) -> _Counts:
    grids = [box_counts(p, fr.window, grid) for p in fr.points]
    cstats = [count_stats(g) for g in grids if g.sum() >= 2]
    dof = sum(c.boxes - 1 for c in cstats)
    return _Counts(
        signal([box_sd(g) for g in grids]),
        signal([c.dispersion for c in cstats]),
        float(np.mean([c.morisita for c in cstats])),
        float(stats.chi2.sf(sum(c.chi2 for c in cstats), dof)),
    )


def _whole_span(
    fr: Frames, radius_m: float, outline: Outlines | None
) -> tuple[NDArray[np.float64], Window, PlacedOutlines]:
    """The frames stacked back into one image of the whole span: the points, the
    window and the grains' outlines."""
    length = fr.window.height * len(fr.points)
    whole = Window(0.0, fr.window.width, 0.0, length)
    offsets = fr.window.height * np.arange(len(fr.points))
    pts = np.concatenate([p + [0.0, o] for p, o in zip(fr.points, offsets, strict=True)])
    # the last exit sits on the last frame's top edge, which k h + h can put 1 ulp past n h
    np.minimum(pts[:, 1], length, out=pts[:, 1])
    if outline is None or fr.angles is None:
        return pts, whole, Outline.disk(radius_m).placed_outlines(pts, 0.0)
    types = np.concatenate(fr.type_indices) if fr.type_indices else None
    return pts, whole, outlines_of(outline, pts, np.concatenate(fr.angles), types)


class _Touching(NamedTuple):
    fraction: float  # grains in touching groups of two or more
    mean_size: float  # the mean size of a grain's group
    sizes: tuple[int, ...]  # groups of each size


def _touching(shapes: PlacedOutlines, gap_m: float) -> _Touching:
    sizes = cluster_size_counts(touching_clusters(shapes, gap_m))
    in_groups = np.arange(sizes.size) * sizes  # grains in groups of each size
    return _Touching(
        float(in_groups[2:].sum() / in_groups.sum()),
        float((np.arange(sizes.size) * in_groups).sum() / in_groups.sum()),
        tuple(int(v) for v in sizes),
    )


def _outline_words(outline: Outlines | None) -> str:
    if outline is None:
        return "disk"
    return "rounded rectangle" if isinstance(outline, Outline) else "per grain type"


def score_exits(
    x: ArrayLike,
    t: ArrayLike,
    vy: ArrayLike,
    exit_width_m: float,
    *,
    frames: int,
    box_m: float,
    radius_m: float,
    ejector: EjectorArray | None = None,
    scan_speed_m_s: float = 0.0,
    t0_s: float | None = None,
    t1_s: float | None = None,
    angle: ArrayLike | None = None,
    outline: Outlines | None = None,
    touch_gap_m: float = TOUCH_GAP_M,
    type_index: ArrayLike | None = None,
) -> FeedScore:
    """Score one chute's exit records.

    The scan speed defaults (``0``) to the mean exit speed ``vy``; the time
    span defaults to the first and last exit times; grains are disks of
    ``radius_m`` for the collateral, null and touching figures unless an
    ``outline`` and each grain's image ``angle`` are given (and, for one outline
    per grain type, each grain's ``type_index``).

    Parameters
    ----------
    x, t, vy : array_like
        Each grain's exit position across (m), exit time (s) and speed down the chute
        (m/s).
    exit_width_m : float
        The exit's width.
    frames : int
        Line-scan frames to cut the span into.
    box_m : float
        The box size of the box counts (m).
    radius_m : float
        The grains' radius (disks).
    ejector : EjectorArray, optional
        The air jets; the defaults when None.
    scan_speed_m_s : float
        The camera's scan speed; 0 for the mean exit speed.
    t0_s, t1_s : float, optional
        The span of exit times; the first and last when None.
    angle : array_like, optional
        Each grain's angle in the image (rad), with ``outline``.
    outline : Outlines, optional
        The grains' outline (rounded rectangles), or one per grain type.
    touch_gap_m : float
        Outline gaps below this count as touching.
    type_index : array_like, optional
        Each grain's type, with one outline per type.

    Returns
    -------
    FeedScore
        Every score of the feed.

    Raises
    ------
    ValueError
        For records or settings that cannot be scored, with the reason.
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
        angle=angle,
        type_index=type_index,
    )
    return score_frames(
        fr, box_m, radius_m, ejector or EjectorArray(), outline=outline, touch_gap_m=touch_gap_m
    )


__all__ = [
    "FeedScore",
    "score_exits",
    "score_frames",
]
