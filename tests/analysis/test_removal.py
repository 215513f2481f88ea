"""Removal efficiency (the defect's own outline covered by its footprint) against a
closed form, brute-force area sampling and brute-force sampling of the timing error."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, stats

from analysis.ejection import EjectorArray, collateral
from analysis.patterns import Window
from analysis.removal import clipped_area, covered_fraction, disk_rect_area, outline_polygons
from analysis.shapes import PlacedOutlines, placed_outlines


def _inside_rounded_rect(px: np.ndarray, py: np.ndarray, g: PlacedOutlines, k: int) -> np.ndarray:
    """Brute force, an independent path: is each point within ``radius`` of grain k's
    core rectangle (in the grain's own frame)?"""
    c, s = math.cos(g.angle[k]), math.sin(g.angle[k])
    u = (px - g.x[k]) * c + (py - g.y[k]) * s
    v = -(px - g.x[k]) * s + (py - g.y[k]) * c
    a = 0.5 * g.length[k] - g.radius[k]
    b = 0.5 * g.width[k] - g.radius[k]
    du = np.maximum(np.abs(u) - a, 0.0)
    dv = np.maximum(np.abs(v) - b, 0.0)
    return du * du + dv * dv <= g.radius[k] ** 2


def test_disk_areas_in_rectangles_against_sampling() -> None:
    rng = np.random.default_rng(3)
    n, r, m = 40, 1.0, 200_000
    centres = rng.uniform(-1, 1, (n, 2))
    lo = rng.uniform(-2.5, 0.5, (n, 2))
    rects = np.column_stack([lo[:, 0], lo[:, 0] + rng.uniform(0.1, 3, n),
                             lo[:, 1], lo[:, 1] + rng.uniform(0.1, 3, n)])  # fmt: skip
    exact = disk_rect_area(centres, r, rects)
    for k in range(n):
        rho, th = np.sqrt(rng.uniform(0, 1, m)) * r, rng.uniform(0, 2 * np.pi, m)
        x, y = centres[k, 0] + rho * np.cos(th), centres[k, 1] + rho * np.sin(th)
        share = np.mean(
            (rects[k, 0] <= x) & (x <= rects[k, 1]) & (rects[k, 2] <= y) & (y <= rects[k, 3])
        )
        se = math.sqrt(max(share * (1 - share), 1 / m) / m)
        assert abs(exact[k] / math.pi - share) < 5 * se + 1e-12, k


def test_rounded_rectangle_areas_in_rectangles_against_sampling() -> None:
    rng = np.random.default_rng(5)
    n, m = 25, 200_000
    g = placed_outlines(rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(0, np.pi, n),
                        length=rng.uniform(1.5, 3, n), width=rng.uniform(0.5, 1.2, n),
                        radius=rng.uniform(0.05, 0.25, n))  # fmt: skip
    rects = np.column_stack([rng.uniform(-2, 0, n), rng.uniform(0, 2, n),
                             rng.uniform(-2, 0, n), rng.uniform(0, 2, n)])  # fmt: skip
    poly = outline_polygons(g)
    frac = covered_fraction(rects, np.column_stack([g.x, g.y]), 0.0, g)
    for k in range(n):
        x = rng.uniform(g.x[k] - 2, g.x[k] + 2, m)
        y = rng.uniform(g.y[k] - 2, g.y[k] + 2, m)
        inside = _inside_rounded_rect(x, y, g, k)
        hit = (
            inside
            & (rects[k, 0] <= x)
            & (x <= rects[k, 1])
            & (rects[k, 2] <= y)
            & (y <= rects[k, 3])
        )
        share = hit.sum() / inside.sum()
        se = math.sqrt(max(share * (1 - share), 1 / m) / inside.sum())
        # the polygon is inscribed: its area is short of the outline's by under 1e-3
        assert abs(frac[k] - share) < 5 * se + 2e-3, k
    whole = clipped_area(poly, np.tile([-9.0, 9.0, -9.0, 9.0], (n, 1)))
    true = (g.length - 2 * g.radius) * (g.width - 2 * g.radius) + 2 * g.radius * (
        g.length + g.width - 4 * g.radius) + np.pi * g.radius**2  # fmt: skip
    assert np.all((whole <= true) & (whole > true * (1 - 1e-3)))


@pytest.mark.parametrize("rice", [False, True])
def test_every_defect_is_removed_when_the_footprint_holds_the_whole_grain(rice: bool) -> None:
    """No timing error and a footprint larger than the grain (three valves about it,
    open longer than the grain takes to pass): every defect removed, exactly."""
    rng = np.random.default_rng(1)
    n = 300
    pts = np.column_stack([rng.uniform(0.0, 0.1, n), rng.uniform(0, 2.0, n)])
    e = EjectorArray(valve_pitch_m=0.005, valves_per_defect=3, open_time_s=0.002, jitter_s=0.0)
    outlines = None
    if rice:
        outlines = placed_outlines(pts[:, 0], pts[:, 1], rng.uniform(0, np.pi, n),
                                   length=0.0065, width=0.0022, radius=0.0011)  # fmt: skip
    col = collateral(pts, Window(0, 0.1, 0, 2.0), 5e-4, e, 4.0, rng, outlines=outlines)
    assert col.removal_efficiency == 1.0 and col.removal_se == 0.0


def _band_fraction(s: float, h: float, r: float) -> float:
    """Share of a disk of radius r inside the band |y - s| <= h (closed form)."""

    def below(t: float) -> float:  # share of the disk with y <= t
        t = min(max(t, -r), r)
        return 0.5 + (t * math.sqrt(r * r - t * t) + r * r * math.asin(t / r)) / (math.pi * r * r)

    return below(s + h) - below(s - h)


@pytest.mark.parametrize("threshold", [0.5, 0.8])
def test_removal_under_timing_error_against_its_closed_form(threshold: float) -> None:
    """Disks well inside one valve, a footprint along of 2 h, a normal timing error of
    standard deviation sigma: a defect is removed when the shift s has
    band_fraction(s) >= threshold, i.e. |s| <= s*, with probability 2 Phi(s*/sigma) - 1."""
    v, r, h_s, jit = 4.0, 5e-4, 2.5e-4, 2e-4
    h = 0.5 * v * h_s
    sigma = v * jit
    s_star = optimize.brentq(lambda s: _band_fraction(s, h, r) - threshold, 0.0, h + r)
    expected = 2 * stats.norm.cdf(s_star / sigma) - 1
    n = 6000
    rng = np.random.default_rng(11)
    x = 0.0025 + 0.01 * rng.integers(0, 10, n)  # valve centres: fully covered across
    pts = np.column_stack([x, np.sort(rng.uniform(0, 600.0, n))])
    e = EjectorArray(valve_pitch_m=0.005, open_time_s=h_s, jitter_s=jit,
                     removal_threshold=threshold)  # fmt: skip
    col = collateral(pts, Window(0, 0.1, 0, 600.0), r, e, v, rng)
    se = math.sqrt(expected * (1 - expected) / n)
    assert 0.05 < expected < 0.95
    assert abs(col.removal_efficiency - expected) < 4 * se
    assert col.removal_se == pytest.approx(se, rel=0.5)  # the batch-means SE reads it


def test_removal_of_rice_under_timing_error_against_brute_force() -> None:
    """A few rice grains at random angles, across two valves: the removal probability
    of each, brute force (its own jitter draws and the outline sampled on points),
    against the estimator averaged over many draws of the timing error."""
    rng = np.random.default_rng(7)
    n, v = 6, 4.0
    g = placed_outlines(rng.uniform(0.003, 0.017, n), 0.02 + 0.05 * np.arange(n),
                        rng.uniform(0, np.pi, n), length=0.0065, width=0.0022,
                        radius=0.0011)  # fmt: skip
    pts = np.column_stack([g.x, g.y])
    e = EjectorArray(valve_pitch_m=0.004, valves_per_defect=2, open_time_s=0.001,
                     jitter_s=4e-4)  # fmt: skip
    w = Window(0, 0.02, 0, 0.3)
    draws = 400
    mean = np.mean([collateral(pts, w, 0.0, e, v, s, outlines=g, null_trials=2).removal_efficiency
                    for s in range(draws)])  # fmt: skip
    # brute force: the same footprint rule (valves about the centre), shifts drawn here
    brute = []
    m = 40_000
    for k in range(n):
        px = rng.uniform(g.x[k] - 0.004, g.x[k] + 0.004, m)
        py = rng.uniform(g.y[k] - 0.004, g.y[k] + 0.004, m)
        inside = _inside_rounded_rect(px, py, g, k)
        px, py = px[inside], py[inside]
        start = min(max(round(g.x[k] / e.valve_pitch_m - 1.0), 0), 5 - 2)
        x0, x1 = start * e.valve_pitch_m, (start + 2) * e.valve_pitch_m
        shifts = v * rng.normal(0, e.jitter_s, 2000)
        half = 0.5 * v * e.open_time_s
        across = (x0 <= px) & (px <= x1)
        removed = [np.mean(across & (np.abs(py - g.y[k] - s) <= half)) >= 0.5 for s in shifts]
        brute.append(np.mean(removed))
    p = np.array(brute)
    se_brute = math.sqrt(np.sum(p * (1 - p) / 2000)) / n
    se_est = math.sqrt(np.sum(p * (1 - p)) / n**2 / draws)
    assert 0.2 < p.mean() < 0.95, p
    # + 0.01: the brute force's covered share, from ~8000 points a grain, is itself off
    # by ~0.005, which moves the threshold's shift a little
    assert abs(mean - p.mean()) < 4 * math.hypot(se_brute, se_est) + 0.01, (mean, p)
