"""Guard (border) and Kaplan-Meier forms of the nearest-neighbour statistic."""

from __future__ import annotations

import numpy as np
import pytest

from analysis.nearest import guard_corrected, kaplan_meier, nearest_neighbour
from analysis.patterns import Window

# a chute-shaped frame: 0.3 m across, 0.06 m along the scan, 120 grains
W = Window(0.0, 0.3, 0.0, 0.06)
TRIALS = 400


def _poisson_cs(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)  # fixed seed: the numbers below depend on it only by chance
    out: dict[str, list[float]] = {"naive": [], "guard": [], "km": [], "guard_se": [], "km_se": []}
    for _ in range(TRIALS):
        p = np.column_stack([rng.uniform(0, 0.3, 120), rng.uniform(0, 0.06, 120)])
        g, k = guard_corrected(p, W), kaplan_meier(p, W)
        out["naive"].append(nearest_neighbour(p, W).c)
        out["guard"].append(g.c)
        out["km"].append(k.c)
        out["guard_se"].append(g.se)
        out["km_se"].append(k.se)
    return {k: np.array(v) for k, v in out.items()}


def test_corrected_forms_read_zero_for_a_random_feed_where_the_naive_one_does_not() -> None:
    cs = _poisson_cs(17)
    for name in ("guard", "km"):
        v = cs[name]
        # the mean of TRIALS values has standard error sd / sqrt(TRIALS); 4 of them
        assert abs(v.mean()) < 4 * v.std(ddof=1) / np.sqrt(TRIALS), name
    naive = cs["naive"]
    assert naive.mean() > 10 * naive.std(ddof=1) / np.sqrt(TRIALS)  # the edge bias (~ +0.05)


def test_standard_errors_against_the_monte_carlo_spread() -> None:
    # the Clark-Evans se assumes independent distances; measured on these windows it
    # matches the Kaplan-Meier spread and understates the guard form's by about 20%
    # (mutual nearest neighbours among the inner points): documented, and checked here
    cs = _poisson_cs(23)
    km_ratio = cs["km_se"].mean() / cs["km"].std(ddof=1)
    guard_ratio = cs["guard_se"].mean() / cs["guard"].std(ddof=1)
    # the sd of TRIALS draws is itself uncertain by about 1 / sqrt(2 TRIALS) = 3.5%
    assert 0.85 < km_ratio < 1.15
    assert 0.65 < guard_ratio < 0.95


def test_lattice_reads_one_in_every_form() -> None:
    g = (np.arange(20) + 0.5) / 20
    pts = np.column_stack([np.repeat(g, 20), np.tile(g, 20)])
    w = Window(0, 1, 0, 1)
    assert guard_corrected(pts, w).c == pytest.approx(1.0, abs=1e-12)
    assert kaplan_meier(pts, w).c == pytest.approx(1.0, abs=1e-12)


def test_guard_needs_room() -> None:
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.uniform(0, 0.3, 60), rng.uniform(0, 0.002, 60)])
    with pytest.raises(ValueError, match="too narrow"):
        guard_corrected(p, Window(0, 0.3, 0, 0.002))


def test_hard_core_patterns_never_overlap_and_c_rises_with_coverage() -> None:
    from scipy.spatial.distance import pdist

    from analysis.nulls import hard_core_pattern

    d = 0.001
    means, sds = [], []
    for cov in (0.005, 0.05, 0.2):
        n = int(cov * W.area / (np.pi * d**2 / 4))
        cs = []
        for s in range(12):
            p = hard_core_pattern(n, W, d, rng=s)
            assert p.shape == (n, 2) and pdist(p).min() >= d
            assert p[:, 0].min() >= 0 and p[:, 0].max() <= 0.3
            cs.append(kaplan_meier(p, W).c)
        means.append(np.mean(cs))
        sds.append(np.std(cs, ddof=1) / np.sqrt(len(cs)))
    # finite grains: c of a random non-overlapping feed rises with coverage
    for k in range(2):
        assert means[k + 1] - means[k] > 4 * np.hypot(sds[k], sds[k + 1])
    with pytest.raises(ValueError, match="cover"):
        hard_core_pattern(int(0.6 * W.area / (np.pi * d**2 / 4)), W, d)


def test_hard_core_null_explains_morisita_below_one_at_small_boxes() -> None:
    # 1 mm grains at the default frames' coverage in 2 mm boxes: a random non-overlapping
    # feed reads Morisita < 1 (pairs cannot share a box freely); Poisson points read 1
    from analysis.boxcount import box_counts, tiling_for
    from analysis.counts import count_stats
    from analysis.nulls import hard_core_pattern

    d, n = 0.001, 900
    grid = tiling_for(W, 0.002)
    hard, poisson = [], []
    rng = np.random.default_rng(8)
    for s in range(30):
        hard.append(count_stats(box_counts(hard_core_pattern(n, W, d, rng=s), W, grid)).morisita)
        pts = np.column_stack([rng.uniform(0, 0.3, n), rng.uniform(0, 0.06, n)])
        poisson.append(count_stats(box_counts(pts, W, grid)).morisita)
    h, p = np.array(hard), np.array(poisson)
    assert h.mean() < 1 - 4 * h.std(ddof=1) / np.sqrt(h.size)
    assert abs(p.mean() - 1) < 4 * p.std(ddof=1) / np.sqrt(p.size)
