"""Exit records as line-scan images, and the thesis's scores of a feed.

A line-scan camera images one line across the exit and stacks successive
lines, so an image is exit position ``x`` (across, from the left wall)
against exit time; with the scan speed ``v`` the time axis becomes a length
``y = v (t - t0)`` (REFERENCE.md section 3). The recorded span
``[t0, t1]`` is cut into D equal frames, the thesis's D trials; each frame is
one image ``[0, W] x [0, v (t1 - t0) / D]``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from .boxcount import Grid, Signal, box_counts, box_sd, grid_for, signal
from .counts import count_stats
from .ejection import EjectorArray, collateral
from .nearest import donnelly, guard_corrected, kaplan_meier, nearest_neighbour
from .nulls import NullSummary, hard_core_nulls
from .patterns import Window
from .shapes import Grains, cluster_size_counts, grains, touching_clusters

#: Hard-core null patterns drawn per frame for ``c_km_null``.
NULL_TRIALS = 10

#: Default gap (metres) below which two grains count as touching: about a line-scan
#: camera's pixel, so touching grains are the ones the camera sees as one blob.
TOUCH_GAP_M = 1e-4


class Outline(NamedTuple):
    """A grain's outline in the image: a rounded rectangle ``length_m`` x ``width_m``
    with corners of ``corner_radius_m`` (a disk: both ``2 r``, corners ``r``)."""

    length_m: float
    width_m: float
    corner_radius_m: float

    @classmethod
    def disk(cls, radius_m: float) -> Outline:
        return cls(2.0 * radius_m, 2.0 * radius_m, radius_m)

    def grains(self, points: NDArray[np.float64], angle: ArrayLike) -> Grains:
        """These outlines centred on ``points`` at ``angle`` (radians from the x axis)."""
        return grains(
            points[:, 0],
            points[:, 1],
            angle,
            length=self.length_m,
            width=self.width_m,
            radius=self.corner_radius_m,
        )


Outlines = Outline | tuple[Outline, ...]
"""One outline for every grain, or one per grain type (with each grain's type)."""


def _outlines_of(
    outline: Outlines, points: NDArray[np.float64], angle: ArrayLike, kind: ArrayLike | None
) -> Grains:
    """The grains at ``points``: one outline, or each grain its type's."""
    if isinstance(outline, Outline):
        return outline.grains(points, angle)
    if kind is None:
        raise ValueError("scoring a mixture of grain types needs each grain's type")
    k = np.asarray(kind, dtype=np.int64)
    if k.size and (k.min() < 0 or k.max() >= len(outline)):
        raise ValueError(
            f"grain types {sorted(set(k.tolist()))} outside the {len(outline)} outlines"
        )
    table = np.array(outline, dtype=np.float64).reshape(-1, 3)
    return grains(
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
    kinds: list[NDArray[np.int64]] | None = None
    """Per frame, each grain's type (an index into the outlines scored with), if mixed."""


class FeedScore(NamedTuple):
    """The scores of one feed (one chute of one run): the thesis's and the corrected ones."""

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
    collateral_index: float
    """``collateral_hits`` over its value for a random feed of equal density (1 random)."""
    collateral_index_se: float
    """Standard error of ``collateral_index`` from its null alone (0: exact null, disks)."""
    touching_fraction: float
    """Grains in a touching group of two or more (outline gaps below ``touch_gap_m``)."""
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
        """Plain JSON-ready data (the keys of ``chute score --json``)."""
        out = self._asdict()
        out["grid"] = list(self.grid)
        out["box_size_m"] = list(self.box_size_m)
        out["cluster_sizes"] = list(self.cluster_sizes)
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
    angle: ArrayLike | None = None,
    kind: ArrayLike | None = None,
) -> Frames:
    """Cut exit records (``x`` metres from the left wall, ``t`` seconds, and
    optionally each grain's ``angle`` in the image and type index ``kind``) into frames."""
    xa = np.asarray(x, dtype=np.float64).ravel()
    ta = np.asarray(t, dtype=np.float64).ravel()
    if xa.shape != ta.shape:
        raise ValueError(f"x and t must have one value per grain; got {xa.shape} and {ta.shape}")
    aa = None if angle is None else np.asarray(angle, dtype=np.float64).ravel()
    if aa is not None and (aa.shape != xa.shape or not np.all(np.isfinite(aa))):
        raise ValueError(f"angle must be {xa.size} finite numbers, one per grain")
    ka = None if kind is None else np.asarray(kind).ravel()
    if ka is not None and (ka.shape != xa.shape or not np.issubdtype(ka.dtype, np.integer)):
        raise ValueError(f"kind must be {xa.size} whole numbers, one per grain")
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
    kinds = None if ka is None else [ka[inside][k == i].astype(np.int64) for i in range(frames)]
    return Frames(pts, window, scan_speed_m_s, t0_s, t1_s, angles, kinds)


def _km(points: NDArray[np.float64], window: Window, grid: Grid) -> float:
    return _or_nan(kaplan_meier, points, window)


def _count(key: str) -> Callable[..., float]:
    def f(points: NDArray[np.float64], window: Window, grid: Grid) -> float:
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


def _mean_se(values: list[float]) -> tuple[float, float]:
    if not values:
        return float("nan"), float("nan")
    se = float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else math.nan
    return float(np.mean(values)), se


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

    Grains are disks of ``radius_m`` unless ``outline`` is given (then the frames
    must carry angles): the hard-core null, the collateral hits and the touching
    groups then use each grain's rounded rectangle (a tuple of outlines: one per
    grain type, with the frames' ``kinds``). ``rng`` draws the ejector
    timing errors and the nulls (seeded by default: a score is a pure function
    of the records).
    """
    if outline is not None and fr.angles is None:
        raise ValueError("scoring with grain outlines needs each grain's angle")
    if not (touch_gap_m >= 0 and math.isfinite(touch_gap_m)):
        raise ValueError(f"touch gap {touch_gap_m!r} m is not allowed: a finite number >= 0")
    grid = grid_for(fr.window, box_m)
    cs = [nearest_neighbour(p, fr.window).c for p in fr.points if len(p) >= 2]
    if not cs:
        raise ValueError("no frame holds two grains: too few exits to score")
    cd = [donnelly(p, fr.window).c for p in fr.points if len(p) >= 7]
    cg = [_or_nan(guard_corrected, p, fr.window) for p in fr.points if len(p) >= 7]
    # c_km, ID and Morisita against their hard-core null in one pass (hard_core_nulls
    # measures the frame too). A child stream: the null draws leave the ejector
    # timing draws below unchanged.
    gen = np.random.default_rng(rng).spawn(1)[0]
    nulls: dict[str, list[NullSummary]] = {k: [] for k in _NULL_STATS}
    for k, p in enumerate(fr.points):
        if len(p) >= 7:
            h = hard_core_nulls(
                p,
                fr.window,
                2 * radius_m
                if outline is None or fr.angles is None
                else _outlines_of(outline, p, fr.angles[k], fr.kinds[k] if fr.kinds else None),
                {key: functools.partial(f, grid=grid) for key, f in _NULL_STATS.items()},
                NULL_TRIALS,
                gen,
            )
            for key in _NULL_STATS:
                nulls[key].append(h[key])
    against = {key: _against_null(v) for key, v in nulls.items()}
    ck = [h.observed for h in nulls["c_km"]]
    grids = [box_counts(p, fr.window, grid) for p in fr.points]
    s = signal([box_sd(g) for g in grids])
    cstats = [count_stats(g) for g in grids if g.sum() >= 2]
    disp = signal([c.dispersion for c in cstats])
    dof = sum(c.boxes - 1 for c in cstats)
    chi2_p = float(stats.chi2.sf(sum(c.chi2 for c in cstats), dof))
    length = fr.window.height * len(fr.points)
    whole = Window(0.0, fr.window.width, 0.0, length)
    offsets = fr.window.height * np.arange(len(fr.points))
    pts = np.concatenate([p + [0.0, o] for p, o in zip(fr.points, offsets, strict=True)])
    # the last exit sits on the last frame's top edge, which k h + h can put 1 ulp past n h
    np.minimum(pts[:, 1], length, out=pts[:, 1])
    shapes = (
        Outline.disk(radius_m).grains(pts, 0.0)
        if outline is None or fr.angles is None
        else _outlines_of(
            outline, pts, np.concatenate(fr.angles), np.concatenate(fr.kinds) if fr.kinds else None
        )
    )
    col = collateral(
        pts,
        whole,
        radius_m,
        ejector,
        fr.scan_speed_m_s,
        rng,
        outlines=None if outline is None else shapes,
    )
    sizes = cluster_size_counts(touching_clusters(shapes, touch_gap_m))
    in_groups = np.arange(sizes.size) * sizes  # grains in groups of each size
    c_mean, c_se = _mean_se(cs)
    cd_mean, cd_se = _mean_se(cd)
    cg_mean, cg_se = _mean_se([v for v in cg if np.isfinite(v)])
    ck_mean, ck_se = _mean_se([v for v in ck if np.isfinite(v)])
    return FeedScore(
        n=int(sum(len(p) for p in fr.points)),
        c=c_mean,
        c_se=c_se,
        m=s.m,
        noise=s.noise,
        c_donnelly=cd_mean,
        c_donnelly_se=cd_se,
        c_guard=cg_mean,
        c_guard_se=cg_se,
        c_km=ck_mean,
        c_km_se=ck_se,
        c_km_null=against["c_km"].null_mean,
        c_km_null_sd=against["c_km"].null_sd,
        c_km_z=(ck_mean - against["c_km"].null_mean) / against["c_km"].null_sd
        if against["c_km"].null_sd > 0
        else math.nan,
        dispersion_null=against["dispersion"].null_mean,
        dispersion_null_sd=against["dispersion"].null_sd,
        dispersion_z=against["dispersion"].z,
        morisita_null=against["morisita"].null_mean,
        morisita_null_sd=against["morisita"].null_sd,
        morisita_z=against["morisita"].z,
        dispersion=disp.m,
        dispersion_noise=disp.noise,
        morisita=float(np.mean([c.morisita for c in cstats])),
        chi2_p=chi2_p,
        collateral_hits=col.mean_hits,
        collateral_hits_se=col.hits_se,
        p_no_collateral=col.p_no_collateral,
        yield_loss=col.yield_loss,
        collateral_index=col.ratio_to_random,
        collateral_index_se=col.ratio_to_random * col.null_se / col.null_mean_hits
        if col.null_mean_hits > 0
        else math.nan,
        touching_fraction=float(in_groups[2:].sum() / in_groups.sum()),
        touching_mean_size=float((np.arange(sizes.size) * in_groups).sum() / in_groups.sum()),
        cluster_sizes=tuple(int(v) for v in sizes),
        touch_gap_m=float(touch_gap_m),
        outlines="disk"
        if outline is None
        else "rounded rectangle"
        if isinstance(outline, Outline)
        else "per grain type",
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
    radius_m: float,
    ejector: EjectorArray | None = None,
    scan_speed_m_s: float = 0.0,
    t0_s: float | None = None,
    t1_s: float | None = None,
    angle: ArrayLike | None = None,
    outline: Outlines | None = None,
    touch_gap_m: float = TOUCH_GAP_M,
    kind: ArrayLike | None = None,
) -> FeedScore:
    """Score one chute's exit records.

    The scan speed defaults (``0``) to the mean exit speed ``vy``; the time
    span defaults to the first and last exit times; grains are disks of
    ``radius_m`` for the collateral, null and touching figures unless an
    ``outline`` and each grain's image ``angle`` are given (and, for one outline
    per grain type, each grain's type index ``kind``).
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
        kind=kind,
    )
    return score_frames(
        fr, box_m, radius_m, ejector or EjectorArray(), outline=outline, touch_gap_m=touch_gap_m
    )


class LadderRung(NamedTuple):
    """Count statistics at one box size, mean and standard error over frames."""

    box_m: float
    dispersion: float
    dispersion_se: float
    morisita: float
    morisita_se: float
    morisita_std: float
    """Smith-Gill standardised Morisita index, mean over frames (0 random, > 0.5
    clustered, < -0.5 regular at 95%)."""
    morisita_std_se: float
    chi2_p: float
    """Upper-tail p-value of the frames' chi-square statistics pooled (small: clustered)."""


def dispersion_ladder(fr: Frames, box_sizes: ArrayLike) -> list[LadderRung]:
    """Index of dispersion, Morisita's index (plain and standardised) and the pooled
    chi-square p-value over a ladder of box sizes.

    ID and Morisita are 1 for a random feed at every box size; a rise with box size shows
    clusters of about that size. Box sizes larger than a frame are skipped.
    """
    out = []
    for b in np.asarray(box_sizes, dtype=np.float64).ravel():
        if b > fr.window.width or b > fr.window.height:
            continue
        grid = grid_for(fr.window, float(b))
        if grid.nx * grid.ny < 2:
            continue
        st = [
            count_stats(c)
            for c in (box_counts(p, fr.window, grid) for p in fr.points)
            if c.sum() >= 2
        ]
        d_mean, d_se = _mean_se([s.dispersion for s in st])
        m_mean, m_se = _mean_se([s.morisita for s in st])
        ms_mean, ms_se = _mean_se([s.morisita_std for s in st])
        p = float(stats.chi2.sf(sum(s.chi2 for s in st), sum(s.boxes - 1 for s in st)))
        out.append(LadderRung(float(b), d_mean, d_se, m_mean, m_se, ms_mean, ms_se, p))
    return out
