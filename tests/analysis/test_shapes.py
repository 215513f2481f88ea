"""Elongated grains: gaps between outlines, nearest by surface, touching clusters, jet hits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import shapes

RICE = {"length": 6e-3, "width": 2.5e-3, "radius": 5e-4}


def _outline(g: shapes.PlacedOutlines, k: int, n: int = 2000) -> np.ndarray:
    """Points on grain k's outline (brute force): its corner arcs (each core corner plus
    r in every direction it supports) and its sides (each core edge pushed out by r)."""
    core = shapes.cores(g)[k]
    r = g.radius[k]
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    u = np.column_stack([np.cos(t), np.sin(t)])
    corner = core[np.argmax(u @ core.T, axis=1)]  # the support point in each direction
    arcs = corner + r * u
    sides = []
    for i in range(4):
        a, b = core[i], core[(i + 1) % 4]
        edge = b - a
        if np.hypot(*edge) == 0:
            continue
        normal = np.array([edge[1], -edge[0]]) / np.hypot(*edge)  # outward: corners are CCW
        sides.append(a + np.linspace(0, 1, n // 4)[:, None] * edge + r * normal)
    return np.concatenate([arcs, *sides])


def test_three_grains_nearest_by_surface_is_not_nearest_by_centre() -> None:
    """A and B end to end and touching (centres 6 mm apart); C beside A (centres 3 mm
    apart, outlines 0.5 mm apart). By centre C is A's nearest; by surface B is."""
    g = shapes.placed_outlines([0.0, 6e-3, 0.0], [0.0, 0.0, 3e-3], 0.0, **RICE)
    gaps = shapes.surface_gaps(g, [0, 0], [1, 2])
    assert gaps == pytest.approx([0.0, 0.5e-3], abs=1e-12)
    who, gap = shapes.nearest_by_surface(g, 1e-3)
    assert who[0] == 1 and gap[0] == pytest.approx(0.0, abs=1e-12)
    centre = np.hypot(g.x - g.x[0], g.y - g.y[0])
    assert np.argsort(centre)[1] == 2  # by centre, C


def test_disk_gaps_are_centre_distance_minus_diameter() -> None:
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0, 0.01, (2, 40))
    g = shapes.placed_outlines(x, y, 0.0, length=1e-3, width=1e-3, radius=5e-4)
    i, j = np.triu_indices(40, 1)
    exact = np.hypot(x[i] - x[j], y[i] - y[j]) - 1e-3
    got = shapes.surface_gaps(g, i, j)
    apart = exact > 0
    np.testing.assert_allclose(got[apart], exact[apart], atol=1e-15)
    assert np.all(got[~apart] <= 0)


def test_rice_gaps_match_brute_force_outlines() -> None:
    rng = np.random.default_rng(2)
    for _ in range(12):
        x, y = rng.uniform(0, 8e-3, 2), rng.uniform(0, 8e-3, 2)
        g = shapes.placed_outlines(x, y, rng.uniform(0, math.pi, 2), **RICE)
        gap = shapes.surface_gaps(g, [0], [1])[0]
        a, b = _outline(g, 0), _outline(g, 1)
        brute = np.min(np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1)))
        if gap > 1e-4:  # apart: the outline sampling resolves the gap to ~1e-5 m
            assert gap == pytest.approx(brute, abs=2e-5)
        else:
            assert brute < 1e-4 + 2e-5


def test_touching_clusters_and_their_size_distribution() -> None:
    # a chain of three end-to-end grains, a pair side by side, and a lone grain
    x = [0.0, 6e-3, 12e-3, 0.0, 0.0, 0.05]
    y = [0.0, 0.0, 0.0, 0.02, 0.0225, 0.05]
    g = shapes.placed_outlines(x, y, 0.0, **RICE)
    labels = shapes.touching_clusters(g, gap_m=1e-4)
    assert len(set(labels[:3])) == 1 and len(set(labels[3:5])) == 1
    assert len(set(labels)) == 3
    counts = shapes.cluster_size_counts(labels)
    assert counts.tolist() == [0, 1, 1, 1]  # one cluster each of sizes 1, 2 and 3


def test_jet_hits_are_counted_by_outline_not_centroid() -> None:
    """A footprint [0, 1 mm] x [0, 1 mm]: grain A's centre is 2.8 mm right of it, but its
    tip (3 mm out along x) reaches 0.2 mm in; grain B's centre is up and right of the
    corner, and its outline stays 1.15 mm above the footprint: no hit."""
    g = shapes.placed_outlines([3.8e-3, 3.4e-3], [0.5e-3, 3.4e-3], [0.0, 0.0], **RICE)
    hits = shapes.outline_hits(g, 0.0, 1e-3, 0.0, 1e-3)
    assert hits.tolist() == [True, False]
    centres_inside = (g.x <= 1e-3) & (g.y <= 1e-3)
    assert not centres_inside.any()


def test_bad_grains_are_refused() -> None:
    with pytest.raises(ValueError, match="grains need"):
        shapes.placed_outlines([0.0], [0.0], length=1e-3, width=2e-3, radius=1e-4)
    with pytest.raises(ValueError, match="grains.y"):
        shapes.placed_outlines([0.0, 1.0], [np.nan, 0.0], length=1e-3, width=1e-3, radius=5e-4)
