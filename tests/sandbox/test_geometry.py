"""Chute geometries: walls, widths and the feed line."""

from __future__ import annotations

import numpy as np
import pytest

from sandbox.config.feedline import spawn_x
from sandbox.errors import ConfigError
from sandbox.geometry import BentChute, StraightChute, TaperedChute, WideningChute
from sandbox.model.world import split_polyline


def test_thesis_chutes_widths() -> None:
    assert StraightChute().exit_width_m == pytest.approx(0.3)
    w = WideningChute()
    assert w.inlet_width_m == pytest.approx(0.15) and w.exit_width_m == pytest.approx(0.3)
    t = TaperedChute()
    assert t.inlet_width_m == pytest.approx(0.3) and t.exit_width_m == pytest.approx(0.2)
    b = BentChute()
    assert b.min_width_m() == pytest.approx(0.3)
    assert b.exit[0] == pytest.approx(b.inlet[0] - b.shift_m)


def test_feed_line_counts_and_centres() -> None:
    # thesis ch. 3: 150 grains 2 mm apart across a 0.3 m chute; half as many
    # fit on the widening chute's narrow inlet
    xs = spawn_x(StraightChute(), 0.002, 0.002)
    assert xs.size == 150
    np.testing.assert_allclose(np.diff(xs), 0.002)
    assert xs.mean() == pytest.approx(0.15)
    assert spawn_x(WideningChute(), 0.002, 0.002).size == 75


def test_split_polyline_keeps_vertices_and_bounds_pieces() -> None:
    pts = np.array([[0.0, 0.0], [0.0, 0.3], [0.1, 0.5]])
    out = split_polyline(pts, 0.02)
    assert np.all(np.hypot(*np.diff(out, axis=0).T) <= 0.02 + 1e-12)
    for p in pts:
        assert np.min(np.hypot(*(out - p).T)) < 1e-15


def test_crossing_walls_are_refused() -> None:
    with pytest.raises(ConfigError, match="outlet_width_m"):
        TaperedChute(outlet_width_m=0.4)
    with pytest.raises(ConfigError, match="shift_m"):
        BentChute(shift_m=0.0)
