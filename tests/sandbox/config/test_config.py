"""Configuration: round trip through TOML, and clear errors on bad input."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from sandbox import config as cfgmod
from sandbox.config import ExperimentConfig, FeedConfig, PhysicsConfig
from sandbox.errors import ConfigError


def test_default_round_trips_through_toml(tmp_path) -> None:
    cfg = ExperimentConfig()
    path = tmp_path / "c.toml"
    path.write_text(cfgmod.to_toml(cfg))
    assert cfgmod.load(path) == cfg


def test_integers_are_accepted_for_floats(tmp_path) -> None:
    data = cfgmod.to_dict(ExperimentConfig())
    data["physics"]["incline_deg"] = 45
    cfg = cfgmod.from_dict(data)
    assert cfg.physics.incline_deg == 45.0 and isinstance(cfg.physics.incline_deg, float)


@pytest.mark.parametrize(
    ("mutate", "words"),
    [
        (
            lambda d: d["physics"].update(restitution_grain_wall=1.5),
            ["physics.restitution_grain_wall", "1.5", "<= 1"],
        ),
        (lambda d: d["physics"].update(dt_s=-1.0), ["physics.dt_s", "-1.0", ">= 0", "adapts"]),
        (lambda d: d["physics"].update(restitution=0.4), ["physics.restitution", "allowed keys"]),
        (lambda d: d.update(sead=3), ["sead", "top-level"]),
        (lambda d: d["grains"].update(diameter_m=0.0), ["grains.diameter_m", "0.0", ">= 1e-05"]),
        (lambda d: d["grains"].update(shape="cube"), ["grains.shape", "'cube'", "'disk'"]),
        (lambda d: d["chutes"][0].update(kind="spiral"), ["chutes[0].kind", "'spiral'", "'bent'"]),
        (lambda d: d["chutes"][0].update(width_m=-0.3), ["width_m", "-0.3", "> 0"]),
        (lambda d: d["chutes"][1].update(top_width_m=0.5), ["top_width_m", "0.5"]),
        (lambda d: d["chutes"][2].update(taper_end_m=2.0), ["taper_start_m", "length_m"]),
        (lambda d: d["chutes"][1].update(name="straight"), ["chutes.name", "unique"]),
        (lambda d: d["feed"].update(spacing_m=5e-4), ["feed.spacing_m", "diameter"]),
        (lambda d: d["feed"].update(delay_s=1e-3), ["feed.delay_s", "clear"]),
        (lambda d: d["feed"].update(batches=0), ["feed.batches", "0", ">= 1"]),
        (lambda d: d["score"].update(frames=1), ["score.frames", ">= 2"]),
        (lambda d: d.update(seed=-4), ["seed", "-4"]),
    ],
)
def test_bad_values_name_key_value_and_range(mutate, words) -> None:
    data = cfgmod.to_dict(ExperimentConfig())
    mutate(data)
    with pytest.raises(ConfigError) as err:
        cfgmod.from_dict(data)
    for w in words:
        assert w in str(err.value), str(err.value)


def test_dt_above_tunnelling_bound_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"physics\.dt_s.*at most") as err:
        dataclasses.replace(ExperimentConfig(), physics=PhysicsConfig(dt_s=2e-4))
    assert "m/s" in str(err.value)


def test_load_reports_missing_and_broken_files(tmp_path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        cfgmod.load(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[physics\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        cfgmod.load(bad)


def test_resolved_toml_lists_every_default() -> None:
    data = tomllib.loads(cfgmod.to_toml(ExperimentConfig()))
    assert set(data["feed"]) == {f.name for f in dataclasses.fields(FeedConfig)}
    assert [c["kind"] for c in data["chutes"]] == ["straight", "widening", "tapered", "bent"]


def test_feed_count_spreads_the_grains_over_the_inlet_at_equal_throughput() -> None:
    from sandbox.config.feedline import line_x
    from sandbox.geometry import ChannelledChute, StraightChute

    xs = line_x(StraightChute(name="s", width_m=0.1), FeedConfig(count=7, spacing_m=0.004))
    np.testing.assert_allclose(xs, (np.arange(7) + 0.5) * 0.1 / 7, rtol=0, atol=1e-15)
    lanes = ChannelledChute(name="c", width_m=0.1, channels=4)
    xs = line_x(lanes, FeedConfig(count=10, spacing_m=0.004))
    assert xs.size == 10 and np.all(np.diff(xs) >= 0.004 - 1e-12)
    per_lane = np.histogram(xs, bins=[lo for lo, _ in lanes.lanes(0.002)] + [0.1])[0]
    assert sorted(per_lane.tolist()) == [2, 2, 3, 3]  # shares by width, the rest spread


def test_equal_throughput_feeds_every_chute_the_shortest_line() -> None:
    cfg = ExperimentConfig()  # the thesis's four chutes: the widening inlet holds 75
    assert cfg.line_count == 75 and cfg.feed.count == 0  # derived, not rewritten
    from sandbox.config.feedline import feed_rate_grains_s

    rates = {feed_rate_grains_s(cfg.feed, cfg.mixture, c, cfg.line_count) for c in cfg.chutes}
    assert rates == {75 / cfg.feed.delay_s}
    off = dataclasses.replace(cfg, feed=FeedConfig(equal_throughput=False))
    assert off.line_count == 0


def test_feed_count_places_that_many_grains_in_the_middle() -> None:
    from sandbox.config.feedline import line_x, spawn_x
    from sandbox.geometry import StraightChute

    chute = StraightChute(name="s", width_m=0.1)
    feed = FeedConfig(count=7, spacing_m=0.004, equal_throughput=False)
    xs = line_x(chute, feed)
    full = spawn_x(chute, 0.004, feed.spawn_y_m)
    assert xs.size == 7
    assert set(xs) <= set(full)
    assert np.allclose(np.diff(xs), 0.004)
    assert abs(xs.mean() - 0.05) <= 0.002  # centred to within half a spacing


def test_more_grains_than_fit_on_the_feed_line_is_refused() -> None:
    from sandbox.geometry import StraightChute

    chute = StraightChute(name="s", width_m=0.1)
    with pytest.raises(ConfigError, match=r"feed\.count = 26 .*at most 25: more grains than fit"):
        dataclasses.replace(
            ExperimentConfig(), feed=FeedConfig(count=26, spacing_m=0.004), chutes=(chute,)
        )


def test_restitution_near_one_warns_and_still_runs() -> None:
    with pytest.warns(UserWarning, match=r"physics\.restitution_grain_wall = 0\.97 is above 0\.95"):
        PhysicsConfig(restitution_grain_wall=0.97)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        PhysicsConfig(restitution_grain_grain=0.95)  # the bound itself is quiet
