"""The pieces of the kinetic comparison: the initial data, the collision fraction and
the walls at the batch's depth, each against what it must be."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.kinetic import VelocityClasses
from sandbox.compare.kinetic import (
    ballistic,
    batch_frame,
    class_grids,
    collision_fraction,
    initial_classes,
    xi_profile,
)
from sandbox.geometry import StraightChute, TaperedChute


def grains(n: int = 200, seed: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "x": rng.uniform(0.01, 0.29, n),
        "y": 0.1 + rng.normal(0, 0.002, n),
        "vx": rng.normal(0, 0.04, n),
        "vy": 1.0 + rng.normal(0, 0.03, n),
    }


def test_initial_data_keeps_the_batchs_grains_momentum_and_profile() -> None:
    g = grains()
    chute = StraightChute(name="s", width_m=0.3, length_m=1.0)
    classes = VelocityClasses.spanning(32, 0.2)
    r0 = initial_classes(g, chute, classes, 150, 0.002)
    dxi = 1 / 150
    assert r0.sum() * dxi == pytest.approx(g["x"].size, rel=1e-12)
    assert (r0 @ classes.u).sum() * dxi == pytest.approx(g["vx"].sum(), rel=1e-10)
    # summed over the classes it is the simulated profile itself
    np.testing.assert_allclose(r0.sum(axis=1), xi_profile(g, chute, 150, 0.002), rtol=1e-12)


def test_collision_fraction_is_the_chance_of_depths_within_a_diameter() -> None:
    g = grains()
    p = collision_fraction(g, 0.002, 0.04)
    s = 0.1
    y = g["y"] + s * g["vy"]
    assert p(0.04 + s) == pytest.approx(min(1.0, 0.002 / (math.sqrt(math.pi) * np.std(y))))
    assert p(0.04) == pytest.approx(0.002 / (math.sqrt(math.pi) * np.std(g["y"])))
    line = {**g, "y": np.full_like(g["y"], 0.1), "vy": np.ones_like(g["vy"])}
    assert collision_fraction(line, 0.002, 0.0)(0.3) == 1.0  # one depth: every meeting
    assert p(0.04 + 0.4) < p(0.04 + 0.2) < p(0.04 + 0.1)


def test_walls_at_the_batchs_depth() -> None:
    straight = StraightChute(name="s", width_m=0.3, length_m=1.0)
    frame = batch_frame(straight, 0.1, 1.0, 5.0, 0.04, 0.5)
    assert frame(0.3) == pytest.approx((0.0, 0.3, 0.0, 0.0), abs=1e-9)
    taper = TaperedChute(name="t", width_m=0.3, outlet_width_m=0.2, length_m=1.0,
                         taper_start_m=0.3, taper_end_m=0.5)  # fmt: skip
    frame = batch_frame(taper, 0.2, 1.0, 0.0, 0.0, 0.5)  # at y = 0.2 + t
    left, width, dl, dw = frame(0.2)  # y = 0.4: half way down the taper
    assert width == pytest.approx(0.25, abs=1e-6)
    assert dw == pytest.approx(-0.1 / 0.2 * 1.0, rel=1e-3)  # dw/dy times dy/dt
    assert dl == pytest.approx(0.05 / 0.2, rel=1e-3)


def test_free_flight_between_fixed_elastic_walls_is_the_mirror_image() -> None:
    g = {"x": np.array([0.05, 0.25]), "vx": np.array([-0.1, 0.2])}
    frame = batch_frame(StraightChute(name="s", width_m=0.3, length_m=1.0), 0.1, 0.0, 0.0, 0, 1)
    xs = ballistic(g, frame, 1.0, np.array([0.0, 1.0]))
    # 0.05 - 0.1: bounces at 0, ends at 0.05; 0.25 + 0.2: bounces at 0.3, ends at 0.15
    np.testing.assert_allclose(xs[-1], [0.05, 0.15], atol=1e-12)


def test_the_classes_widen_before_the_walls_push_faster_than_they_reach() -> None:
    straight = StraightChute(name="s", width_m=0.3, length_m=1.0)
    assert class_grids(batch_frame(straight, 0.1, 1.0, 5.0, 0.04, 0.5), 0.04, 0.5, 0.2, 0.4) == [
        (0.04, 0.2)
    ]
    taper = TaperedChute(name="t", width_m=0.3, outlet_width_m=0.2, length_m=1.0,
                         taper_start_m=0.3, taper_end_m=0.5)  # fmt: skip
    frame = batch_frame(taper, 0.2, 1.0, 0.0, 0.0, 0.5)  # at y = 0.2 + t: taper from t = 0.1
    grids = class_grids(frame, 0.0, 0.5, 0.1, 0.4)
    assert len(grids) == 2 and grids[0] == (0.0, 0.1)
    start, span = grids[1]
    # each wall moves in at 0.25 m/s (slope 0.25 at 1 m/s) from t = 0.1: the switch comes
    # before, within the frame's 0.5 ms tabulation, and the span holds the fastest rebound
    assert 0.098 <= start < 0.1
    _, _, dl, dw = frame(start)
    assert max(dl, -(dl + dw)) * 1.4 + 0.04 <= 0.1  # the narrow classes still hold there
    assert span == pytest.approx(1.05 * (1.4 * 0.25 + 0.4 * 0.1), rel=1e-3)
    # walls running apart (a widening chute) push nobody: the classes stay
    frame_apart = lambda t: (-0.3 * t, 0.3 + 0.6 * t, -0.3, 0.6)  # noqa: E731
    assert class_grids(frame_apart, 0.0, 0.5, 0.1, 0.4) == [(0.0, 0.1)]
