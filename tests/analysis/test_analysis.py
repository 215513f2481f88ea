"""Clustering measures against closed forms, brute force and scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import (
    Signal,
    Window,
    box_counts,
    box_sd,
    discriminant,
    frames_from_exits,
    nearest_neighbour,
    signal,
    tiling_for,
)


def _lattice(nx: int, ny: int, a: float) -> np.ndarray:
    gx = (np.arange(nx) + 0.5) * a
    gy = (np.arange(ny) + 0.5) * a
    return np.column_stack([np.repeat(gx, ny), np.tile(gy, nx)])


def test_square_lattice_c_is_one() -> None:
    a = 0.01
    pts = _lattice(30, 20, a)
    r = nearest_neighbour(pts, Window(0, 30 * a, 0, 20 * a))
    assert abs(r.c - 1.0) < 1e-12
    assert r.c == pytest.approx(2 * math.sqrt(r.intensity) * r.mean_distance - 1, abs=1e-15)


def test_hexagonal_lattice_c() -> None:
    a, nx, ny = 1.0, 20, 24  # ny even: the window tiles the lattice exactly
    h = a * math.sqrt(3) / 2
    pts = np.array(
        [((i + 0.25 + 0.5 * (j % 2)) * a, (j + 0.5) * h) for i in range(nx) for j in range(ny)]
    )
    r = nearest_neighbour(pts, Window(0, nx * a, 0, ny * h))
    assert abs(r.c - (2 * math.sqrt(2 / math.sqrt(3)) - 1)) < 1e-12
    assert abs(r.c - 1.149140) < 1e-6


def test_poisson_naive_c_matches_donnelly_edge_bias() -> None:
    """Naive c of a Poisson pattern is biased up by the edges; Donnelly (1978)
    gives E[r] = 0.5 sqrt(A/n) + (0.0514 + 0.041/sqrt(n)) P/n. The mean over
    trials must agree within 3 standard errors of that mean."""
    rng = np.random.default_rng(12345)  # fixed seed; the bound holds for any
    w = Window(0, 0.3, 0, 0.066)
    n, trials = 120, 400
    cs = [
        nearest_neighbour(
            np.column_stack([rng.uniform(0, w.width, n), rng.uniform(0, w.height, n)]), w
        ).c
        for _ in range(trials)
    ]
    lam = n / w.area
    perimeter = 2 * (w.width + w.height)
    er = 0.5 * math.sqrt(w.area / n) + (0.0514 + 0.041 / math.sqrt(n)) * perimeter / n
    expected = 2 * math.sqrt(lam) * er - 1
    se = np.std(cs, ddof=1) / math.sqrt(trials)
    assert abs(np.mean(cs) - expected) < 3 * se
    assert expected > 3 * se  # the naive bias is real at this size (what issue 4 corrects)


def test_box_counts_match_brute_force() -> None:
    rng = np.random.default_rng(7)
    w = Window(0, 0.3, 0, 0.1)
    pts = np.column_stack([rng.uniform(0, 0.3, 500), rng.uniform(0, 0.1, 500)])
    grid = tiling_for(w, 0.01)
    assert tuple(grid) == (30, 10)
    counts = box_counts(pts, w, grid)
    brute = np.zeros((grid.ny, grid.nx), dtype=int)
    for x, y in pts:
        brute[
            min(int(y / (0.1 / grid.ny)), grid.ny - 1), min(int(x / (0.3 / grid.nx)), grid.nx - 1)
        ] += 1
    np.testing.assert_array_equal(counts, brute)
    assert counts.sum() == 500
    assert box_sd(counts) == pytest.approx(np.std(counts, ddof=1))


def test_regular_grid_aligned_with_boxes_has_s_zero() -> None:
    pts = _lattice(30, 10, 0.01)
    w = Window(0, 0.3, 0, 0.1)
    assert box_sd(box_counts(pts, w, tiling_for(w, 0.01))) == 0.0


def test_signal_noise_and_discriminant() -> None:
    s = [1.0, 2.0, 4.0]
    sig = signal(s)
    assert sig.m == pytest.approx(7 / 3)
    assert sig.noise == pytest.approx(math.sqrt(sum((v - 7 / 3) ** 2 for v in s) / 3))
    assert signal(s, ddof=1).noise == pytest.approx(np.std(s, ddof=1))
    a, b = Signal(1.0, 0.1, 20), Signal(2.0, 0.15, 20)
    assert discriminant(a, b) == pytest.approx(-4.0)
    assert discriminant(b, a) == pytest.approx(4.0)


def test_lattice_more_uniform_than_clusters_by_d() -> None:
    rng = np.random.default_rng(3)
    w = Window(0, 0.3, 0, 0.1)
    grid = tiling_for(w, 0.01)
    uniform, clustered = [], []
    for _ in range(20):
        jitter = rng.uniform(-0.002, 0.002, (300, 2))
        uniform.append(
            box_sd(box_counts(np.clip(_lattice(30, 10, 0.01) + jitter, 0, [0.3, 0.1]), w, grid))
        )
        centres = np.column_stack([rng.uniform(0.01, 0.29, 30), rng.uniform(0.01, 0.09, 30)])
        pts = np.repeat(centres, 10, axis=0) + rng.normal(0, 0.002, (300, 2))
        clustered.append(box_sd(box_counts(np.clip(pts, 0, [0.3, 0.1]), w, grid)))
    assert discriminant(signal(uniform), signal(clustered)) < -5


def test_frames_partition_the_records() -> None:
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.5, 0.8, 1000))
    x = rng.uniform(0, 0.3, 1000)
    fr = frames_from_exits(x, t, 0.3, 20, scan_speed_m_s=4.0, t0_s=t[0], t1_s=t[-1])
    assert sum(len(p) for p in fr.points) == 1000
    assert fr.window.height == pytest.approx(4.0 * (t[-1] - t[0]) / 20)
    for p in fr.points:
        assert np.all((p[:, 1] >= 0) & (p[:, 1] <= fr.window.height))


@pytest.mark.parametrize(
    ("points", "window", "match"),
    [
        ([[0.1, 0.1]], Window(0, 1, 0, 1), "at least 2 points"),
        ([[0.1, 0.1], [2.0, 0.5]], Window(0, 1, 0, 1), "outside the window"),
        ([[0.1, 0.1], [0.2, 0.2]], Window(0, 0, 0, 1), "x1 > x0"),
        ([[0.1, np.nan], [0.2, 0.2]], Window(0, 1, 0, 1), "NaN"),
        ([0.1, 0.2, 0.3], Window(0, 1, 0, 1), r"shape \(n, 2\)"),
    ],
)
def test_bad_input_is_refused(points, window, match) -> None:
    with pytest.raises(ValueError, match=match):
        nearest_neighbour(points, window)


def test_box_larger_than_window_is_refused() -> None:
    with pytest.raises(ValueError, match="larger than the window"):
        tiling_for(Window(0, 0.3, 0, 0.01), 0.05)
