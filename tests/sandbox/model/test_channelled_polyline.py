"""Channelled chutes (ridges) and user polyline chutes: geometry checks and real runs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sandbox import config as cfgmod
from sandbox.config.feedline import spawn_x
from sandbox.errors import ConfigError
from sandbox.geometry import ChannelledChute, PolylineChute
from sandbox.model.run import simulate_chute
from tests.sandbox.helpers import small_config


def test_channelled_feed_line_keeps_clear_of_every_ridge() -> None:
    chute = ChannelledChute(name="ch", width_m=0.1, channels=5, length_m=0.3)
    xs = spawn_x(chute, 0.002, 0.002)
    ridges = np.array([r[0, 0] for r in chute.ridges()])
    assert ridges.size == 4
    assert np.min(np.abs(xs[:, None] - ridges[None, :])) >= 0.0005  # a radius
    assert len(chute.lanes(0.1)) == 5


def test_polyline_walls_that_cross_or_do_not_span_the_chute_are_refused() -> None:
    with pytest.raises(ConfigError, match="cross at y = 0.5"):
        PolylineChute(
            name="x",
            length_m=1.0,
            left=((0.0, 0.0), (0.2, 0.5), (0.0, 1.0)),
            right=((0.1, 0.0), (0.1, 1.0)),
        )
    with pytest.raises(ConfigError, match="from y = 0"):
        PolylineChute(name="x", length_m=1.0, left=((0.0, 0.1), (0.0, 1.0)))
    with pytest.raises(ConfigError, match="increase strictly"):
        PolylineChute(name="x", length_m=1.0, left=((0.0, 0.0), (0.0, 0.5), (0.1, 0.5), (0.0, 1.0)))


def test_a_gap_narrower_than_a_grain_is_refused() -> None:
    narrow = PolylineChute(
        name="pinch",
        length_m=0.3,
        left=((0.0, 0.0), (0.0495, 0.15), (0.0, 0.3)),
        right=((0.1, 0.0), (0.0503, 0.15), (0.1, 0.3)),
    )
    with pytest.raises(ConfigError, match="narrowest gap"):
        dataclasses.replace(small_config(), chutes=(narrow,))


@pytest.mark.parametrize(
    "chute",
    [
        ChannelledChute(name="channels", width_m=0.05, channels=5, length_m=0.3),
        PolylineChute(
            name="funnel",
            length_m=0.3,
            left=((0.0, 0.0), (0.01, 0.15), (0.01, 0.3)),
            right=((0.06, 0.0), (0.05, 0.15), (0.05, 0.3)),
        ),
    ],
    ids=["channelled", "polyline"],
)
def test_runs_conserve_grains_and_round_trip_through_toml(chute, tmp_path) -> None:  # type: ignore[no-untyped-def]
    cfg = dataclasses.replace(small_config(), chutes=(chute,))
    res = simulate_chute(cfg, chute, np.random.default_rng(1))
    assert res.entered == res.exited + res.remaining + res.escaped
    assert res.escaped == 0 and res.exited == res.entered
    path = tmp_path / "c.toml"
    path.write_text(cfgmod.to_toml(cfg))
    assert cfgmod.load(path) == cfg


def test_a_grain_through_a_ridge_counts_as_escaped() -> None:
    """Beside the ridges a grain may change lane only through one (tunnelling); above
    their top it may move between lanes freely."""
    from sandbox.model.run import crossed_ridge

    chute = ChannelledChute(name="c", width_m=0.03, channels=3, ridge_start_m=0.2)
    ridges = chute.ridges()  # at x = 0.01 and 0.02, from y = 0.2
    lanes: dict[int, int] = {}
    ids = np.array([1, 2, 3], dtype=np.uintp)
    first = np.array([[0.005, 0.3], [0.015, 0.1], [0.025, 0.5]])
    second = np.array([[0.012, 0.31], [0.005, 0.12], [0.026, 0.51]])
    pad = np.zeros((3, 4))
    assert not crossed_ridge(lanes, ids, np.hstack([first, pad]), ridges).any()
    crossed = crossed_ridge(lanes, ids, np.hstack([second, pad]), ridges)
    # grain 1 went from lane 0 to lane 1 beside the ridges; grain 2 moved above them;
    # grain 3 stayed in its lane
    assert crossed.tolist() == [True, False, False]
