"""Rice scored by its outlines: hard-core null of rounded rectangles, collateral hits and
their random-feed null, touching groups; each against a closed form or an independent path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from analysis import shapes
from analysis.ejection import EjectorArray, collateral
from analysis.linescan import Frames, Outline
from analysis.nearest import kaplan_meier
from analysis.nulls import hard_core_grains, hard_core_null, hard_core_pattern
from analysis.patterns import Window
from analysis.scores import score_frames

RICE = Outline(6e-3, 2.5e-3, 5e-4)


def _rice(x: np.ndarray, y: np.ndarray, angle: np.ndarray | float) -> shapes.PlacedOutlines:
    return RICE.placed_outlines(np.column_stack([x, y]), angle)


def test_hard_core_rice_never_overlaps_and_keeps_each_grains_angle() -> None:
    rng = np.random.default_rng(3)
    n = 200
    t = _rice(np.zeros(n), np.zeros(n), rng.uniform(-0.4, 0.4, n))
    g = hard_core_grains(t, Window(0, 0.1, 0, 0.08), rng=4)
    i, j = np.triu_indices(n, 1)
    assert shapes.surface_gaps(g, i, j).min() >= 0
    np.testing.assert_array_equal(g.angle, t.angle)
    assert g.x.min() >= 0 and g.x.max() <= 0.1 and g.y.min() >= 0 and g.y.max() <= 0.08


def test_hard_core_grains_of_disks_are_the_hard_core_disk_process() -> None:
    """Equal disks placed by the rounded-rectangle code (disks as degenerate rounded
    rectangles) and by the disk code are the same random sequential adsorption: their
    Kaplan-Meier c agrees within 3 standard errors of the difference over 40 patterns."""
    w = Window(0, 0.05, 0, 0.05)
    n, d = 250, 2e-3
    disk = Outline.disk(d / 2).placed_outlines(np.zeros((n, 2)), 0.0)
    a = [kaplan_meier(hard_core_pattern(n, w, d, rng=s), w).c for s in range(40)]
    b = []
    for s in range(40):
        g = hard_core_grains(disk, w, rng=100 + s)
        b.append(kaplan_meier(np.column_stack([g.x, g.y]), w).c)
    se = math.hypot(np.std(a, ddof=1), np.std(b, ddof=1)) / math.sqrt(40)
    assert abs(np.mean(a) - np.mean(b)) < 3 * se
    assert np.mean(b) > 0.2  # and both are far from the Poisson value 0


def test_outline_null_of_disks_matches_the_exact_dilated_area() -> None:
    """The Monte Carlo null of the outline path, run on disks, against the disk path's
    exact closed form (clipped at the window's edges): within 3 of its standard errors."""
    rng = np.random.default_rng(5)
    w = Window(0, 0.05, 0, 0.4)
    pts = rng.uniform((0, 0), (0.05, 0.4), (600, 2))
    e = EjectorArray(valve_pitch_m=0.004, valves_per_defect=2, jitter_s=0.0)
    exact = collateral(pts, w, 1e-3, e, 4.0, rng=1)
    mc = collateral(
        pts,
        w,
        1e-3,
        e,
        4.0,
        rng=1,
        outlines=Outline.disk(1e-3).placed_outlines(pts, 0.0),
        null_trials=20,
    )
    assert mc.null_se > 0
    assert abs(mc.null_mean_hits - exact.null_mean_hits) < 3 * mc.null_se
    assert mc.mean_hits == exact.mean_hits  # disks hit by outline are disks hit by distance


def test_outline_null_of_rice_matches_the_minkowski_area() -> None:
    """Footprints far from the window's edges: the chance a uniformly placed grain K meets
    an a x b footprint is A(K) + a w_y(K) + b w_x(K) + a b over the window area."""
    rng = np.random.default_rng(6)
    w = Window(0, 0.2, 0, 0.6)
    n = 800
    pts = rng.uniform((0.06, 0.06), (0.14, 0.54), (n, 2))  # footprints well inside
    ang = rng.uniform(0, math.pi, n)
    e = EjectorArray(valve_pitch_m=0.005, valves_per_defect=1, open_time_s=0.002, jitter_s=0.0)
    col = collateral(pts, w, 0.0, e, 4.0, rng=2, outlines=_rice(pts[:, 0], pts[:, 1], ang))
    a, b = col.footprint_m
    L, W, r = RICE
    c, s = np.abs(np.cos(ang)), np.abs(np.sin(ang))
    wx = (L - 2 * r) * c + (W - 2 * r) * s + 2 * r
    wy = (L - 2 * r) * s + (W - 2 * r) * c + 2 * r
    area_k = L * W - (4 - math.pi) * r * r
    # each footprint meets every other grain's shape: average over the grains' angles
    expected = (n - 1) / w.area * (area_k + a * wy.mean() + b * wx.mean() + a * b)
    assert abs(col.null_mean_hits - expected) < 3 * col.null_se
    assert col.null_se < 0.03 * expected


def test_a_rice_grain_poking_into_the_jet_is_hit_where_its_equal_area_disk_is_not() -> None:
    """A grain along the feed whose centre is 2.5 mm past the footprint's end reaches
    0.5 mm into it; the disk of equal area (radius 2.17 mm) stays 0.33 mm short, and the
    same grain lying across does not reach either."""
    w = Window(0, 0.02, 0, 0.1)
    e = EjectorArray(valve_pitch_m=0.02, open_time_s=1e-3, jitter_s=0.0)  # footprint 4 mm along
    pts = np.array([[0.01, 0.05], [0.01, 0.05 + 2e-3 + 2.5e-3]])
    along = collateral(pts, w, 0.0, e, 4.0, outlines=_rice(pts[:, 0], pts[:, 1], math.pi / 2))
    across = collateral(pts, w, 0.0, e, 4.0, outlines=_rice(pts[:, 0], pts[:, 1], 0.0))
    r_eq = math.sqrt((6e-3 * 2.5e-3 - (4 - math.pi) * 25e-8) / math.pi)
    disk = collateral(pts, w, r_eq, e, 4.0)
    assert along.mean_hits == 1.0  # each blows out the other
    assert across.mean_hits == 0.0 and disk.mean_hits == 0.0


def test_poisson_rice_feed_has_collateral_index_one() -> None:
    """Rice at uniform random places (overlaps allowed: the Poisson feed the null is):
    over 20 feeds the mean index is 1 within 3 standard errors of their spread."""
    e = EjectorArray()
    w = Window(0, 0.1, 0, 1.0)
    idx = []
    for s in range(20):
        rng = np.random.default_rng(10 + s)
        pts = rng.uniform((0, 0), (0.1, 1.0), (1500, 2))
        g = _rice(pts[:, 0], pts[:, 1], rng.uniform(0, math.pi, 1500))
        idx.append(collateral(pts, w, 0.0, e, 4.0, rng=s, outlines=g).ratio_to_random)
    assert abs(np.mean(idx) - 1) < 3 * np.std(idx, ddof=1) / math.sqrt(len(idx))


def test_hits_standard_error_matches_the_spread_over_feeds() -> None:
    """The batch-means SE of the hits per defect against the hits' real spread over 100
    Poisson feeds: their ratio is 1 within 25% (3.5 standard errors of a standard
    deviation from 100 values). The naive sd / sqrt(n) reads about 1.5 times small."""
    e = EjectorArray()
    w = Window(0, 0.1, 0, 1.0)
    hits, se = [], []
    for s in range(100):
        pts = np.random.default_rng(s).uniform((0, 0), (0.1, 1.0), (1500, 2))
        c = collateral(pts, w, 1.5e-3, e, 4.0, rng=s)
        hits.append(c.mean_hits)
        se.append(c.hits_se)
    assert np.std(hits, ddof=1) / np.mean(se) == pytest.approx(1.0, abs=0.25)


def _frames(points: np.ndarray, angles: np.ndarray, window: Window, k: int) -> Frames:
    """k frames stacked along y from one pattern, as frames_from_exits cuts them."""
    h = window.height / k
    idx = np.minimum((points[:, 1] // h).astype(int), k - 1)
    pts = [points[idx == i] - [0.0, i * h] for i in range(k)]
    return Frames(
        pts, Window(0, window.width, 0, h), 4.0, 0.0, window.height / 4.0,
        [angles[idx == i] for i in range(k)],
    )  # fmt: skip


@pytest.mark.slow  # a long validation run: CI's validation step runs it
def test_random_hard_core_rice_reads_as_its_null_and_not_as_equal_area_disks() -> None:
    """Rice placed at random without overlaps (angles about the chute axis): over 16
    patterns the mean of c_km minus its rounded-rectangle null is 0 within the 99.9%
    Student-t bound, while the null of disks of equal area reads the same patterns as
    clustered (below it), as the scores did before outlines. (A separate run of 52
    patterns gave -0.0015 +- 0.0045 for the rice null.)"""
    w = Window(0, 0.1, 0, 0.12)
    r_eq = math.sqrt((6e-3 * 2.5e-3 - (4 - math.pi) * 25e-8) / math.pi)
    km = lambda p, w: kaplan_meier(p, w).c  # noqa: E731
    rice, disk = [], []
    for s in range(16):
        rng = np.random.default_rng(20 + s)
        n = 220  # coverage 27%
        g = hard_core_grains(
            _rice(np.zeros(n), np.zeros(n), rng.normal(math.pi / 2, 0.3, n)), w, rng
        )
        pts = np.column_stack([g.x, g.y])
        a = hard_core_null(pts, w, g, km, trials=4, rng=s)
        b = hard_core_null(pts, w, 2 * r_eq, km, trials=4, rng=s)
        rice.append(a.observed - a.null_mean)
        disk.append(b.observed - b.null_mean)
    bound = lambda v: stats.t.ppf(0.9995, len(v) - 1) * stats.sem(v)  # noqa: E731
    assert abs(np.mean(rice)) < bound(rice)
    assert np.mean(disk) < -bound(disk)


def test_score_frames_uses_the_outlines_for_rice() -> None:
    rng = np.random.default_rng(8)
    n = 300
    w = Window(0, 0.1, 0, 0.2)
    g = hard_core_grains(_rice(np.zeros(n), np.zeros(n), rng.normal(math.pi / 2, 0.3, n)), w, 9)
    fr = _frames(np.column_stack([g.x, g.y]), g.angle, w, 2)
    as_rice = score_frames(fr, 0.01, 0.0021, EjectorArray(), outline=RICE)
    as_disks = score_frames(fr, 0.01, 0.0021, EjectorArray())
    assert (as_rice.outlines, as_disks.outlines) == ("rounded rectangle", "disk")
    assert as_rice.c_km == as_disks.c_km  # the centres' statistic is the same
    assert as_rice.c_km_null != as_disks.c_km_null  # against a different null
    assert as_rice.collateral_index_se > 0 and as_disks.collateral_index_se == 0


def test_touching_groups_are_counted_from_outlines() -> None:
    """Pairs of disks 0.05 mm apart and singles 5 mm from anything: with the 0.1 mm
    threshold each pair is one group of 2; with 0.01 mm nothing touches."""
    r = 5e-4
    pairs = [(0.01 + 0.02 * k, 0.01 + 0.02 * j) for k in range(4) for j in range(10)]
    pts = []
    for i, (x, y) in enumerate(pairs):
        pts.append((x, y))
        if i % 2 == 0:  # every other site a pair along x
            pts.append((x + 2 * r + 5e-5, y))
    p = np.array(pts)
    w = Window(0, 0.08, 0, 0.2)
    fr = _frames(p, np.zeros(len(p)), w, 2)
    near = score_frames(fr, 0.01, r, EjectorArray())
    assert near.cluster_sizes == (0, 20, 20)
    assert near.touching_fraction == pytest.approx(40 / 60)
    assert near.touching_mean_size == pytest.approx((20 * 1 + 40 * 2) / 60)
    far = score_frames(fr, 0.01, r, EjectorArray(), touch_gap_m=1e-5)
    assert far.cluster_sizes == (0, 60) and far.touching_fraction == 0.0


def test_outline_scoring_needs_angles_and_a_sane_gap() -> None:
    w = Window(0, 0.1, 0, 0.1)
    pts = np.random.default_rng(0).uniform(0, 0.1, (50, 2))
    fr = Frames([pts], w, 4.0, 0.0, 0.025)
    with pytest.raises(ValueError, match="angle"):
        score_frames(fr, 0.01, 1e-3, EjectorArray(), outline=RICE)
    with pytest.raises(ValueError, match="touch gap"):
        score_frames(fr, 0.01, 1e-3, EjectorArray(), touch_gap_m=-1.0)


def test_box_counts_against_the_hard_core_null() -> None:
    """Box counts of random non-overlapping disks (30% coverage, 4 mm boxes) read as
    their hard-core null (mean z over 10 feeds 0 within the 99.9% t bound; ID below 1),
    and Poisson points at the same density as clustered against it (z > 0)."""
    w = Window(0, 0.1, 0, 0.2)
    d, n = 2e-3, 1900
    hard, poisson, null_id = [], [], []
    for s in range(10):
        pts = hard_core_pattern(n, w, d, rng=s)
        sc = score_frames(_frames(pts, np.zeros(n), w, 4), 0.004, d / 2, EjectorArray(), rng=s)
        hard.append(sc.dispersion_z)
        null_id.append(sc.dispersion_null)
        rnd = np.random.default_rng(50 + s).uniform((0, 0), (0.1, 0.2), (n, 2))
        poisson.append(
            score_frames(_frames(rnd, np.zeros(n), w, 4), 0.004, d / 2, EjectorArray()).dispersion_z
        )
    assert abs(np.mean(hard)) < stats.t.ppf(0.9995, 9) * stats.sem(hard)
    assert np.mean(null_id) < 0.8
    assert np.mean(poisson) > stats.t.ppf(0.9995, 9) * stats.sem(poisson)
