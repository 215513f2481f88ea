"""The emulated line-scan raster agrees with the point-pattern path on simple inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.boxcount import box_counts, tiling_for
from analysis.patterns import Window
from analysis.raster import blobs, rasterise

R, PIX, V = 0.0005, 5e-5, 4.0  # 1 mm grains, 0.05 mm pixels, 4 m/s


def test_single_disk_area_and_centre() -> None:
    r = rasterise([0.0031], [0.0102], R, 0.01, PIX, V, 0.0, 0.02)
    b = blobs(r)
    assert b.n == 1
    # a digitised disk's area is within one pixel's width times its perimeter of pi r^2
    assert abs(b.area_m2[0] - math.pi * R**2) <= 2 * math.pi * R * PIX
    assert b.x_m[0] == pytest.approx(0.0031, abs=0.5 * PIX)
    assert b.y_m[0] == pytest.approx(V * 0.0102, abs=0.5 * PIX)


def test_separated_grains_give_the_same_box_counts_on_both_paths() -> None:
    # a jittered lattice: every grain at least one radius from any box edge
    rng = np.random.default_rng(4)
    box = 0.004
    gx, gy = np.meshgrid((np.arange(25) + 0.5) * box, (np.arange(10) + 0.5) * box)
    pts = np.column_stack([gx.ravel(), gy.ravel()]) + rng.uniform(-0.001, 0.001, (250, 2))
    t = pts[:, 1] / V  # exit times that put the grains at y = v t along the scan
    r = rasterise(pts[:, 0], t, R, 0.1, PIX, V, 0.0, 0.04 / V)
    b = blobs(r)
    assert b.n == len(pts)
    window = Window(0.0, 0.1, 0.0, 0.04)
    grid = tiling_for(window, box)
    from_points = box_counts(pts, window, grid)
    from_raster = box_counts(np.column_stack([b.x_m, b.y_m]), window, grid)
    np.testing.assert_array_equal(from_points, from_raster)


def test_touching_grains_merge_into_one_blob() -> None:
    # what the camera sees and the point pattern does not: a cluster is one object
    xs, ts = np.array([0.004, 0.004 + 1.8 * R]), np.array([0.01, 0.01])
    r = rasterise(xs, ts, R, 0.01, PIX, V, 0.0, 0.02)
    b = blobs(r)
    assert b.n == 1
    # an independent count: the pixel centres inside either disk (brute force over the
    # whole image), each pixel PIX square
    rows, cols = r.image.shape
    px = (np.arange(cols) + 0.5) * PIX
    py = V * (r.t0_s + (np.arange(rows) + 0.5) / r.line_rate_hz)
    inside = np.zeros((rows, cols), dtype=bool)
    for x0, t0 in zip(xs, ts, strict=True):
        inside |= (px[None, :] - x0) ** 2 + (py[:, None] - V * t0) ** 2 <= R**2
    assert b.area_m2[0] == pytest.approx(inside.sum() * PIX**2, rel=1e-12)
    # and against the exact union of the two disks 1.8 R apart: both disks less their
    # lens (1.9% of both), within one pixel's width times the outline's length
    d = 1.8 * R
    half_angle = math.acos(d / (2 * R))
    lens = 2 * R**2 * half_angle - 0.5 * d * math.sqrt(4 * R**2 - d**2)
    perimeter = 2 * (2 * math.pi - 2 * half_angle) * R
    assert abs(b.area_m2[0] - (2 * math.pi * R**2 - lens)) <= perimeter * PIX


def test_bad_raster_input() -> None:
    with pytest.raises(ValueError, match="pixel_m"):
        rasterise([0.0], [0.0], R, 0.01, 2 * R, V)
    with pytest.raises(ValueError, match="speed_m_s"):
        rasterise([0.0], [0.0], R, 0.01, PIX, 0.0)


RICE = (6e-3, 2.5e-3, 5e-4)
RICE_AREA = 6e-3 * 2.5e-3 - (4 - math.pi) * 25e-8


def test_a_disk_as_a_degenerate_rounded_rectangle_rasterises_as_the_disk() -> None:
    rng = np.random.default_rng(4)
    x, t = rng.uniform(0.002, 0.018, 30), np.sort(rng.uniform(0.0, 0.05, 30))
    disk = rasterise(x, t, 5e-4, 0.02, 5e-5, 4.0, 0.0, 0.06)
    as_rice = rasterise(x, t, 5e-4, 0.02, 5e-5, 4.0, 0.0, 0.06, rice=(1e-3, 1e-3, 5e-4),
                        angle=rng.uniform(0, math.pi, 30))  # fmt: skip
    # the same pixels, but for centres that sit on the circle to round-off
    assert np.sum(disk.image != as_rice.image) <= 2


def test_rice_raster_area_and_blobs_follow_the_outlines() -> None:
    """One grain: lit area within (perimeter x pixel) of the rounded rectangle's area
    (only boundary pixels can be wrong). Two grains end to end along the scan, 0.05 mm
    apart: one blob at 0.1 mm pixels (the gap is under a pixel), while the disks of
    equal area at the same centres stay two; side by side 0.4 mm apart: two blobs, while
    those disks overlap into one."""
    px = 2.5e-5
    one = rasterise([0.01], [0.01], 0.0, 0.02, px, 4.0, 0.0, 0.02, rice=RICE, angle=[0.7])
    perimeter = 2 * (6e-3 - 1e-3) + 2 * (2.5e-3 - 1e-3) + 2 * math.pi * 5e-4
    assert abs(one.image.sum() * px * px - RICE_AREA) < perimeter * px
    assert blobs(one).n == 1
    r_eq = math.sqrt(RICE_AREA / math.pi)
    v = 4.0
    ends = [0.01, 0.01 + (6e-3 + 5e-5) / v]  # along the scan: y = v t
    end_to_end = rasterise([0.01, 0.01], ends, 0.0, 0.02, 1e-4, v, 0.0, 0.02, rice=RICE,
                           angle=[math.pi / 2] * 2)  # fmt: skip
    assert blobs(end_to_end).n == 1
    assert blobs(rasterise([0.01, 0.01], ends, r_eq, 0.02, 1e-4, v, 0.0, 0.02)).n == 2
    side = [0.01, 0.01 + 2.5e-3 + 4e-4]
    side_by_side = rasterise(side, [0.01, 0.01], 0.0, 0.02, 1e-4, v, 0.0, 0.02, rice=RICE,
                             angle=[math.pi / 2] * 2)  # fmt: skip
    assert blobs(side_by_side).n == 2
    assert blobs(rasterise(side, [0.01, 0.01], r_eq, 0.02, 1e-4, v, 0.0, 0.02)).n == 1


def test_bad_rice_raster_input() -> None:
    with pytest.raises(ValueError, match="angle"):
        rasterise([0.01], [0.01], 0.0, 0.02, 1e-4, 4.0, rice=RICE)
    with pytest.raises(ValueError, match="rice"):
        rasterise([0.01], [0.01], 0.0, 0.02, 1e-4, 4.0, rice=(1e-3, 2e-3, 0.0), angle=[0])
    with pytest.raises(ValueError, match="half the grain width"):
        rasterise([0.01], [0.01], 0.0, 0.02, 2e-3, 4.0, rice=RICE, angle=[0])
